"""Forced contacts: encounters that no motion of the robot avoids.

A link moved by one joint only (the first joint of a chain on the fixed base: Panda's
link 1, Baxter's upper shoulders) can take only the poses of that joint's range (within
its position limits). If a box passing along its path meets such a link at some instant
*in every one of those poses*, the contact happens whatever the controller does: it is
forced. :class:`ForcedContacts`
finds them, so that a sweep can tell the contacts a controller could have avoided from
those nobody could (``family.forced_link`` in the approach and obstacle families).

The test, for a box of fixed orientation moving on a straight segment: at instants
``step_m`` apart along the segment, is the signed coal distance between the box and the
link below ``-margin`` at every angle of a grid of ``step_deg`` over the joint's range?
The distance changes by at most ``r delta`` when the joint turns by ``delta`` (``r``
bounds every point of the link's geometry's distance from the joint axis), so with
``margin = r step/2`` a negative distance on the whole grid proves it negative at every
angle in between: a *forced* answer is exact; instants between the samples are not
looked at, so some forced contacts may be missed (the count is a lower bound).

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

#: Spacing of the tested instants along the path [m] and of the joint-angle grid [deg].
STEP_M = 0.005
STEP_DEG = 1.0


class _RootLink:
    """One link moved by one revolute joint: its geometries' placements on the angle grid."""

    def __init__(self, name: str, geoms: list, placements: list[list[pin.SE3]],
                 centre: np.ndarray, reach: float, margin: float):
        self.name = name
        self.geoms = geoms  # coal geometries
        self.placements = placements  # per grid angle, per geometry
        self.centre = centre  # a point on the joint axis [m, world]
        self.reach = reach  # bound of the geometry's distance from ``centre`` [m]
        self.margin = margin  # [m]
        # the angles in the order they are tried at the first instant: spread over the
        # range first (most instants are avoidable and a far angle shows it at once)
        K = len(placements)
        spread = list(range(0, K, max(1, K // 16)))
        taken = set(spread)
        self.first_order = spread + [k for k in range(K) if k not in taken]


class ForcedContacts:
    """The root links of ``robot`` (a :class:`~kssf_qp.robot.RobotModel`): links whose
    geometry only a revolute joint on the fixed base moves. ``q0`` fixes the other joints
    (they do not move these links). ``step_deg``, ``step_m``: see the module docstring."""

    def __init__(self, robot, q0, step_deg: float = STEP_DEG, step_m: float = STEP_M):
        model, gm = robot.pin_model, robot.collision_model
        data, gd = model.createData(), pin.GeometryData(gm)
        hulls = robot.collision_hulls
        q0 = np.asarray(q0, dtype=float)
        self.step_m = float(step_m)
        self.links: list[_RootLink] = []
        dq = np.radians(step_deg)
        for j in range(1, model.njoints):
            joint = model.joints[j]
            if model.parents[j] != 0 or joint.nq != 1 or not joint.shortname().startswith(
                    "JointModelR"):
                continue
            ids = [i for i, go in enumerate(gm.geometryObjects) if go.parentJoint == j]
            geoms = []
            for i in ids:
                g = gm.geometryObjects[i].geometry
                if hulls[i] is not None:
                    geoms.append((i, hulls[i]))
                elif not isinstance(g, coal.BVHModelBase):
                    geoms.append((i, g))
            if not geoms:
                continue
            qi = joint.idx_q
            lo, hi = float(model.lowerPositionLimit[qi]), float(model.upperPositionLimit[qi])
            if not (np.isfinite(lo) and np.isfinite(hi)) or hi - lo > 2 * np.pi:
                lo, hi = -np.pi, np.pi
            grid = np.append(np.arange(lo, hi, dq), hi)
            placements = []
            for a in grid:
                q = q0.copy()
                q[qi] = a
                pin.updateGeometryPlacements(model, data, gm, gd, q)
                placements.append([pin.SE3(gd.oMg[i]) for i, _ in geoms])
            centre = np.array(data.oMi[j].translation, dtype=float)
            reach = 0.0
            for (_, g), M in zip(geoms, placements[0], strict=True):
                g.computeLocalAABB()
                c = M.act(np.array(g.aabb_center, dtype=float))
                reach = max(reach, float(np.linalg.norm(c - centre)) + float(g.aabb_radius))
            name = model.frames[gm.geometryObjects[geoms[0][0]].parentFrame].name
            self.links.append(_RootLink(name, [g for _, g in geoms], placements, centre,
                                        reach, reach * dq / 2.0))
        self._req, self._res = coal.DistanceRequest(), coal.DistanceResult()

    def _distance(self, link: _RootLink, k: int, box, M: pin.SE3) -> float:
        d = np.inf
        for g, Mg in zip(link.geoms, link.placements[k], strict=True):
            self._res.clear()
            d = min(d, coal.distance(g, Mg, box, M, self._req, self._res))
        return d

    def forced_link(self, size, R: np.ndarray, start: np.ndarray, end: np.ndarray) -> str | None:
        """The root link that a box of ``size`` (3,) [m] and orientation ``R`` moving from
        ``start`` to ``end`` (world [m]) meets at some instant in every pose its joint can
        give it (the first such link found), or None if none is shown forced."""
        hit = self.forced_instant(size, R, start, end)
        return None if hit is None else hit[0]

    def forced_instant(self, size, R: np.ndarray, start: np.ndarray,
                       end: np.ndarray) -> tuple[str, np.ndarray] | None:
        """:meth:`forced_link` with the box's position [m] at the forced instant."""
        size = np.asarray(size, dtype=float)
        box = make_geometry(("box", size))
        half = 0.5 * float(np.linalg.norm(size))
        start, end = np.asarray(start, dtype=float), np.asarray(end, dtype=float)
        n = max(2, int(np.ceil(np.linalg.norm(end - start) / self.step_m)) + 1)
        Rm = np.asarray(R, dtype=float)
        for link in self.links:
            order = list(link.first_order)
            for s in np.linspace(0.0, 1.0, n):
                p = start + s * (end - start)
                if np.linalg.norm(p - link.centre) > link.reach + half:
                    continue  # the box is out of reach of every pose
                M = pin.SE3(Rm, p)
                free = next((k for k in order
                             if self._distance(link, k, box, M) >= -link.margin), None)
                if free is None:
                    return link.name, p
                # the angle that was free here is likely free at the next instant too
                order.remove(free)
                order.insert(0, free)
        return None
