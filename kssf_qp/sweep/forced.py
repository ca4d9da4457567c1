"""Forced contacts: encounters that no motion of the robot within its limits avoids.

Some links are moved by the first one or two revolute joints of a chain on the fixed
base only: Panda's links 1 and 2, Baxter's upper and lower shoulders. Such links can
take only the poses of those joints, and by time ``t`` only those its joints can reach
from the initial posture ``q0`` within their position limits and speed limits
``qdot_max``: every angle in ``[q0 - qdot_max t, q0 + qdot_max t]`` clipped to the
limits. If a box passing along its path meets the first joint's link at some instant in
every pose reachable by then, or meets the first or the second joint's link in every
pose of the two joints reachable by then (a pose is blocked when either link overlaps
the box), the contact happens whatever the controller does (any controller that keeps
the joint limits: the robot starts at ``q0`` and is commanded in velocity): it is
forced. :class:`ForcedContacts` finds them, so that a sweep can tell the contacts a
controller could have avoided from those nobody could (``family.forced_link`` in the
approach, obstacle and reach families: the first joint's link, or both links joined by
``+``).

The test, for boxes moving on known paths (a box of fixed orientation on a straight
segment on its rest-to-rest trapezoid, or the person's boxes): at instants at most
``step_m`` of travel apart, is the smallest signed coal distance between the boxes and
the links below ``-margin`` at every point of a grid of ``step_deg`` that covers the
reachable joint angles? Each reachable angle lies within half a step of a grid angle
tested, and the distance changes by at most ``r_1 |da_1| + r_2 |da_2|`` when the joints
turn by ``da`` (``r_k`` bounds the distance from joint k's origin of every point that
joint moves), so with ``margin = (r_1 + r_2) step / 2`` a negative distance on the grid
proves it negative at every reachable pose: a *forced* answer is exact. Instants between
the samples are not looked at, and links that three or more joints move are not tested,
so some forced contacts are missed (the count is a lower bound). The speed limits make
this stronger than "in every pose the joints allow": a fast box is met before the joints
can have turned far.

Only geometry that the ground truth measures with a signed distance is used: convex
meshes as their hulls (as with ``convex_meshes``, the sweeps' ground truth) and coal's
primitives; a non-convex mesh is left out (a link of only such geometry is never
reported). Joints without finite limits are sampled over a full turn.
"""

from __future__ import annotations

import coal
import numpy as np
import pinocchio as pin

from kssf_qp.robot.collision import make_geometry
from kssf_qp.world.motion import Waypoints

#: Largest travel of the box between tested instants [m] and the joint-angle grid [deg].
STEP_M = 0.005
STEP_DEG = 1.0


def _revolute(model, j: int) -> bool:
    joint = model.joints[j]
    return joint.nq == 1 and joint.shortname().startswith("JointModelR")


class _Group:
    """The geometry moved by the joints ``qidx`` (one or two, base first; with two, the
    links of both): per joint its angle grid and the joint's local placement at each grid
    angle."""

    def __init__(self, name: str, qidx: list[int], vmax: list[float], grids: list[np.ndarray],
                 local: list[list[pin.SE3]], geoms: list, offsets: list[pin.SE3],
                 depth: list[int], centre: np.ndarray, radii: list[float], dq: float):
        self.name = name
        self.qidx = qidx  # the joints' indices in q
        self.vmax = vmax  # per joint: its speed limit [rad/s]
        # per joint: the angles [rad] from its lower to its upper limit, step <= ``dq``
        self.grids = grids
        self.local = local  # per joint, per grid angle: parent -> joint placement
        self.geoms = geoms  # coal geometries
        self.offsets = offsets  # per geometry: its placement in its joint's frame
        self.depth = depth  # per geometry: the index of its joint in ``qidx``
        self.centre = centre  # the first joint's origin [m, world]
        # per joint: bound of the geometry's distance from that joint's origin [m], any pose
        self.radii = radii
        self.reach = radii[0]  # from ``centre``
        self.margin = sum(radii) * dq / 2.0  # [m]: the Lipschitz bound over half a step
        self.last_free: tuple[int, ...] | None = None

    def placements(self, ks: tuple[int, ...]) -> list[pin.SE3]:
        M = [self.local[0][ks[0]]]
        for j in range(1, len(ks)):
            M.append(M[-1] * self.local[j][ks[j]])
        return [M[k] * off for k, off in zip(self.depth, self.offsets, strict=True)]

    def window(self, j: int, lo: float, hi: float) -> tuple[int, int]:
        """Grid indices ``(first, last)`` of every grid angle in ``[lo, hi]`` and the
        nearest one beyond each end (clipped to the grid)."""
        g = self.grids[j]
        return (max(int(np.searchsorted(g, lo, side="right")) - 1, 0),
                min(int(np.searchsorted(g, hi, side="left")), len(g) - 1))


class ForcedContacts:
    """The links of ``robot`` (a :class:`~kssf_qp.robot.RobotModel`) moved by the first one
    or two revolute joints of a chain on the fixed base, from the initial posture ``q0``
    with the joint speed limits ``robot.qdot_max``. ``step_deg``, ``step_m``: see the
    module docstring."""

    def __init__(self, robot, q0, step_deg: float = STEP_DEG, step_m: float = STEP_M):
        model, gm = robot.pin_model, robot.collision_model
        data = model.createData()
        hulls = robot.collision_hulls
        self.q0 = q0 = np.asarray(q0, dtype=float)
        qdot_max = np.asarray(robot.qdot_max, dtype=float)
        self.step_m = float(step_m)
        self.dq = dq = np.radians(step_deg)
        pin.forwardKinematics(model, data, q0)
        grids: dict[int, np.ndarray] = {}
        local: dict[int, list[pin.SE3]] = {}

        def joint_grid(j: int) -> None:
            qi = model.joints[j].idx_q
            lo, hi = float(model.lowerPositionLimit[qi]), float(model.upperPositionLimit[qi])
            if not (np.isfinite(lo) and np.isfinite(hi)) or hi - lo > 2 * np.pi:
                lo, hi = -np.pi, np.pi
            grid = np.append(np.arange(lo, hi, dq), hi)
            d = model.createData()
            placements = []
            for a in grid:
                q = q0.copy()
                q[qi] = a
                pin.forwardKinematics(model, d, q)
                placements.append(pin.SE3(d.liMi[j]))
            grids[j], local[j] = grid, placements

        self.groups: list[_Group] = []
        joints = [j for j in range(1, model.njoints) if _revolute(model, j)]
        roots = [j for j in joints if model.parents[j] == 0]
        chains = [[j] for j in roots] + [[model.parents[j], j] for j in joints
                                         if model.parents[j] in roots]
        def usable(j: int) -> list:
            out = []
            for i, go in enumerate(gm.geometryObjects):
                if go.parentJoint != j:
                    continue
                if hulls[i] is not None:
                    out.append((i, hulls[i]))
                elif not isinstance(go.geometry, coal.BVHModelBase):
                    out.append((i, go.geometry))
            return out

        def radius(geoms) -> float:  # distance bound from the geometries' joint's origin
            r = 0.0
            for i, g in geoms:
                g.computeLocalAABB()
                c = gm.geometryObjects[i].placement.act(np.array(g.aabb_center, dtype=float))
                r = max(r, float(np.linalg.norm(c)) + float(g.aabb_radius))
            return r

        for chain in chains:
            last = usable(chain[-1])
            if not last:
                continue
            # two joints: the links of both (a pose is blocked if either overlaps the box)
            first = usable(chain[0]) if len(chain) == 2 else []
            for j in chain:
                if j not in grids:
                    joint_grid(j)
            qidx = [model.joints[j].idx_q for j in chain]
            centre = np.array(data.oMi[chain[0]].translation, dtype=float)
            # radii[k]: bound of the distance from joint k's origin of what joint k moves
            # (the first joint's: the second's geometry adds the distance between origins)
            r_last = radius(last)
            if len(chain) == 1:
                radii = [r_last]
            else:
                gap = float(np.linalg.norm(data.oMi[chain[1]].translation - centre))
                radii = [max(gap + r_last, radius(first)), r_last]
            names = [model.frames[gm.geometryObjects[gs[0][0]].parentFrame].name
                     for gs in (first, last) if gs]
            geoms = first + last
            self.groups.append(_Group(
                "+".join(names), qidx, [float(qdot_max[qi]) for qi in qidx],
                [grids[j] for j in chain], [local[j] for j in chain], [g for _, g in geoms],
                [gm.geometryObjects[i].placement for i, _ in geoms],
                [0] * len(first) + [len(chain) - 1] * len(last), centre, radii, dq))
        self._req, self._res = coal.DistanceRequest(), coal.DistanceResult()

    def _distance(self, group: _Group, ks: tuple[int, ...], near) -> float:
        """Smallest signed distance of the link at grid pose ``ks`` to the boxes ``near``
        ((coal box, SE3) pairs)."""
        d = np.inf
        for g, Mg in zip(group.geoms, group.placements(ks), strict=True):
            for box, M in near:
                self._res.clear()
                d = min(d, coal.distance(g, Mg, box, M, self._req, self._res))
        return d

    def _windows(self, group: _Group, t: float) -> list[tuple[int, int]]:
        """Per joint of ``group``: the grid indices that cover the angles it can reach by
        ``t`` (each within half a step of one of them)."""
        out = []
        for j, qi in enumerate(group.qidx):
            g, turn = group.grids[j], group.vmax[j] * t
            out.append(group.window(j, max(g[0], self.q0[qi] - turn) - self.dq / 2,
                                    min(g[-1], self.q0[qi] + turn) + self.dq / 2))
        return out

    def forced_link(self, size, R: np.ndarray, start, end, t_start: float, t_end: float,
                    accel_fraction: float) -> str | None:
        """The link that a box of ``size`` (3,) [m] and orientation ``R`` meets at some
        instant in every pose its joints can reach by then, moving from ``start`` to
        ``end`` (world [m]) between ``t_start`` and ``t_end`` [s] on a rest-to-rest
        trapezoid (acceleration phases ``accel_fraction`` of the duration; the robot at
        ``q0`` at time 0), or None if none is shown forced."""
        hit = self.forced_instant(size, R, start, end, t_start, t_end, accel_fraction)
        return None if hit is None else hit[0]

    def forced_instant(self, size, R: np.ndarray, start, end, t_start: float, t_end: float,
                       accel_fraction: float) -> tuple[str, float, np.ndarray] | None:
        """:meth:`forced_link` with the instant [s] and the box's position [m] then."""
        Rm = np.asarray(R, dtype=float)
        poses = []
        for p in (start, end):
            T = np.eye(4)
            T[:3, :3], T[:3, 3] = Rm, np.asarray(p, dtype=float)
            poses.append(T)
        motion = Waypoints(poses, [t_start, t_end], accel_fraction)
        length = float(np.linalg.norm(poses[1][:3, 3] - poses[0][:3, 3]))
        v_peak = length / ((t_end - t_start) * (1.0 - accel_fraction))
        hit = self.forced_on([size], lambda t: [motion.sample(t).T_wl], t_start, t_end, v_peak)
        return None if hit is None else (hit[0], hit[1], hit[2][0][:3, 3])

    def forced_on(self, sizes, poses_at, t_start: float, t_end: float,
                  v_peak: float) -> tuple[str, float, list[np.ndarray]] | None:
        """The general form: boxes of ``sizes`` (B,3) [m] whose world poses at time ``t``
        are ``poses_at(t)`` (B (4,4)), moving between ``t_start`` and ``t_end`` no faster
        than ``v_peak`` [m/s] (which sets the instants, ``step_m`` of travel apart). Forced
        when at some instant every reachable pose of a link overlaps one of the boxes by
        more than the margin. Returns (link, instant [s], the boxes' poses then) or None."""
        boxes = [make_geometry(("box", np.asarray(sz, dtype=float))) for sz in sizes]
        halves = [0.5 * float(np.linalg.norm(sz)) for sz in sizes]
        n = max(2, int(np.ceil((t_end - t_start) * v_peak / self.step_m)) + 1)
        times = np.linspace(t_start, t_end, n)
        for group in self.groups:
            group.last_free = None
            for t in times:
                Ts = poses_at(float(t))
                near = [(box, pin.SE3(T[:3, :3], T[:3, 3])) for box, half, T in
                        zip(boxes, halves, Ts, strict=True)
                        if np.linalg.norm(T[:3, 3] - group.centre) <= group.reach + half]
                if not near:
                    continue  # every box is out of reach of every pose
                if self._all_overlap(group, near, self._windows(group, t)):
                    return group.name, float(t), [np.asarray(T) for T in Ts]
        return None

    def _all_overlap(self, group: _Group, near, windows) -> bool:
        """True if one of the boxes ``near`` overlaps the links by more than the margin at
        every grid pose in ``windows``; otherwise remembers the free pose found. The last
        free pose is tried first (the next instant is often free there too), then the
        windows are bisected (:meth:`_blocked`)."""
        first = group.last_free
        if first is not None and all(lo <= k <= hi for k, (lo, hi) in
                                     zip(first, windows, strict=True)):
            if self._distance(group, first, near) >= -group.margin:
                return False
        return self._blocked(group, near, list(windows))

    def _blocked(self, group: _Group, near, cells: list[tuple[int, int]]) -> bool:
        """True if every grid cell of the index ranges ``cells`` (per joint) is proved in
        contact. The distance at the centre pose, below ``-sum_k r_k e_k`` (``e_k`` the
        angular reach of the range's cells from the centre, half a grid step beyond its
        end poses), proves the whole range in contact at once (the same Lipschitz bound as
        the margin, which is its value for a single cell); a distance not below
        ``-margin`` there leaves that pose unproved (free); otherwise the range is split in
        two along the joint that moves the links most. Equal to testing every grid pose
        against the margin, with far fewer distances where the overlap is deep."""
        ks = tuple((lo + hi) // 2 for lo, hi in cells)
        d = self._distance(group, ks, near)
        reach = 0.0
        for j, (lo, hi) in enumerate(cells):
            g = group.grids[j]
            reach += group.radii[j] * (max(g[ks[j]] - g[lo], g[hi] - g[ks[j]]) + self.dq / 2)
        if d < -reach:
            return True
        if d >= -group.margin:  # the centre pose's own cell is not proved: free
            group.last_free = ks
            return False
        j = max((j for j, (lo, hi) in enumerate(cells) if hi > lo),
                key=lambda j: group.radii[j] * (group.grids[j][cells[j][1]]
                                                - group.grids[j][cells[j][0]]))
        lo, hi = cells[j]
        left, right = list(cells), list(cells)
        left[j], right[j] = (lo, ks[j]), (ks[j] + 1, hi)
        return self._blocked(group, near, left) and self._blocked(group, near, right)
