"""The frozen robot of a scenario family: its collision model placed at the initial posture.

A family draws encounters against this geometry (coal, the same URDF collision model the
ground truth measures): it aims at points on the moving links' collision geometry and
rejects draws that would not hit the frozen robot, that pass through the fixed base
(pedestal, torso, head: geometry on no controlled joint), start in contact or go below the
floor. Links are grouped per controlled joint (a joint's body and everything fixed to it,
e.g. Panda's link 7 with hand and fingers) and named by the group's first geometry frame.
"""

from __future__ import annotations

from typing import NamedTuple

import coal
import numpy as np
import pinocchio as pin

from kssf_qp.controllers.limits._distance_rows import witness_row_np
from kssf_qp.robot.collision import make_geometry
from kssf_qp.sweep.forced import ForcedContacts


class _Geom(NamedTuple):
    link: str
    geometry: coal.CollisionGeometry
    M: pin.SE3
    centre: np.ndarray   # bounding-sphere centre, world [m]
    radius: float        # bounding-sphere radius [m]


class FrozenRobot:
    """``robot`` (a :class:`~kssf_qp.robot.RobotModel`) frozen at ``q0``.

    ``links``: the moving link groups' names; ``floor_z`` [m]: the lowest point of the
    fixed base (the robot stands there; 0 without base geometry).
    """

    def __init__(self, robot, q0):
        model, gm = robot.pin_model, robot.collision_model
        data, gd = model.createData(), pin.GeometryData(gm)
        pin.updateGeometryPlacements(model, data, gm, gd, np.asarray(q0, dtype=float))
        group_name: dict[int, str] = {}
        self.moving: list[_Geom] = []
        self.base: list[_Geom] = []
        low = []
        for i, go in enumerate(gm.geometryObjects):
            M = pin.SE3(gd.oMg[i])
            g = go.geometry
            g.computeLocalAABB()
            centre = M.act(np.array(g.aabb_center, dtype=float))
            frame = model.frames[go.parentFrame].name
            if go.parentJoint == 0:
                self.base.append(_Geom(frame, g, M, centre, float(g.aabb_radius)))
                low.append(centre[2] - float(g.aabb_radius))
                continue
            link = group_name.setdefault(go.parentJoint, frame)
            self.moving.append(_Geom(link, g, M, centre, float(g.aabb_radius)))
        self.links: tuple[str, ...] = tuple(dict.fromkeys(g.link for g in self.moving))
        self.floor_z = float(min(low)) if low else 0.0
        self._req, self._res = coal.DistanceRequest(), coal.DistanceResult()
        # for escape_speed: the joint Jacobians at q0 and each link group's joint
        pin.computeJointJacobians(model, data, np.asarray(q0, dtype=float))
        self._model, self._data = model, data
        self._joint_of = {name: j for j, name in group_name.items()}
        self._qdot_max = np.asarray(robot.qdot_max, dtype=float)
        self._forced = ForcedContacts(robot, q0)

    def forced_link(self, size, R: np.ndarray, start, end, t_start: float, t_end: float,
                    accel_fraction: float) -> str | None:
        """The link that a box of ``size`` and orientation ``R`` moving from ``start`` to
        ``end`` between ``t_start`` and ``t_end`` meets in every pose its joints can reach
        by then, whatever the controller does, or None
        (:meth:`~kssf_qp.sweep.forced.ForcedContacts.forced_link`)."""
        return self._forced.forced_link(size, R, start, end, t_start, t_end, accel_fraction)

    def forced_link_on(self, sizes, poses_at, t_start: float, t_end: float,
                       v_peak: float) -> str | None:
        """:meth:`forced_link` for boxes on any path: ``poses_at(t)`` their world poses
        (:meth:`~kssf_qp.sweep.forced.ForcedContacts.forced_on`)."""
        hit = self._forced.forced_on(sizes, poses_at, t_start, t_end, v_peak)
        return None if hit is None else hit[0]

    # ------------------------------------------------------------------ capability
    def escape_speed(self, link: str, point, direction) -> float:
        """The fastest [m/s] that ``point`` (world [m], rigid with ``link``) can move along
        the line of ``direction`` (world, any length) at the frozen posture with every
        joint inside its speed limit: ``max sum_j c_j qdot_j`` over ``|qdot_j| <=
        qdot_max_j`` is ``sum_j |c_j| qdot_max_j`` with ``c = u^T J_p`` (``u`` the unit
        direction, ``J_p = J_v - skew(p - o) J_omega`` the point's translational Jacobian
        from the LOCAL_WORLD_ALIGNED Jacobian of the link's joint at ``o``). Position
        limits are not counted. A box flying along ``u`` at a higher peak speed cannot be
        outrun along its path by that point (it may still be dodged sideways)."""
        u = np.asarray(direction, dtype=float)
        j = self._joint_of[link]
        J = pin.getJointJacobian(self._model, self._data, j, pin.LOCAL_WORLD_ALIGNED)
        c = witness_row_np(J, self._data.oMi[j].translation, point, u / np.linalg.norm(u))
        return float(np.abs(c) @ self._qdot_max)

    # ------------------------------------------------------------------ aiming
    def surface_point(self, link: str, rng: np.random.Generator) -> np.ndarray:
        """A random point [m] on the collision surface of ``link`` (world frame): a
        geometry of the link drawn by its bounding sphere's area, then a point on it."""
        geoms = [g for g in self.moving if g.link == link]
        w = np.array([g.radius**2 for g in geoms])
        g = geoms[int(rng.choice(len(geoms), p=w / w.sum()))]
        return g.M.act(_local_surface_point(g.geometry, rng))

    # ------------------------------------------------------------------ checks
    def below(self, geometry, T: np.ndarray, threshold: float, part: str = "moving") -> bool:
        """True if the coal distance [m] of ``geometry`` (a coal geometry or ``("box",
        size)``) at world pose ``T`` to the ``part`` ("moving", "base" or "all") of the
        frozen robot is below ``threshold`` somewhere (bounding spheres skip far pairs)."""
        geom = make_geometry(geometry)
        geom.computeLocalAABB()
        M = pin.SE3(np.asarray(T[:3, :3], dtype=float), np.asarray(T[:3, 3], dtype=float))
        c = M.act(np.array(geom.aabb_center, dtype=float))
        r = float(geom.aabb_radius)
        items = {"moving": self.moving, "base": self.base,
                 "all": self.moving + self.base}[part]
        for g in items:
            if np.linalg.norm(g.centre - c) - g.radius - r >= threshold:
                continue
            self._res.clear()
            if coal.distance(g.geometry, g.M, geom, M, self._req, self._res) < threshold:
                return True
        return False


def _local_surface_point(g: coal.CollisionGeometry, rng: np.random.Generator) -> np.ndarray:
    """A random point on a coal geometry's surface in its own frame (meshes: a vertex)."""
    if isinstance(g, coal.Box):
        h = np.array(g.halfSide, dtype=float)
        areas = np.array([h[1] * h[2], h[0] * h[2], h[0] * h[1]])
        axis = int(rng.choice(3, p=areas / areas.sum()))
        p = rng.uniform(-h, h)
        p[axis] = h[axis] * rng.choice((-1.0, 1.0))
        return p
    if isinstance(g, coal.Sphere):
        u = rng.normal(size=3)
        return g.radius * u / np.linalg.norm(u)
    if isinstance(g, coal.Cylinder | coal.Capsule):
        r, hl = float(g.radius), float(g.halfLength)
        side, cap = 2 * np.pi * r * 2 * hl, np.pi * r * r
        phi = rng.uniform(0, 2 * np.pi)
        if rng.uniform() < side / (side + 2 * cap):
            return np.array([r * np.cos(phi), r * np.sin(phi), rng.uniform(-hl, hl)])
        rho = r * np.sqrt(rng.uniform())
        z = hl * rng.choice((-1.0, 1.0))
        if isinstance(g, coal.Capsule):   # a point on the hemisphere
            u = rng.normal(size=3)
            u /= np.linalg.norm(u)
            u[2] = abs(u[2]) * np.sign(z)
            return np.array([0.0, 0.0, z]) + r * u
        return np.array([rho * np.cos(phi), rho * np.sin(phi), z])
    if hasattr(g, "vertices"):
        V = np.asarray(g.vertices(), dtype=float)
        return V[int(rng.integers(len(V)))]
    return np.array(g.aabb_center, dtype=float)


def random_rotation(rng: np.random.Generator) -> np.ndarray:
    """A rotation matrix drawn uniformly (a normalised 4-D Gaussian as quaternion)."""
    q = rng.normal(size=4)
    q /= np.linalg.norm(q)
    return pin.Quaternion(q[0], q[1], q[2], q[3]).matrix()


def box_corners_min_z(size: np.ndarray, T: np.ndarray) -> float:
    """The lowest z [m] of a box of ``size`` centred at pose ``T``."""
    return float(T[2, 3] - 0.5 * np.abs(T[2, :3]) @ np.asarray(size, dtype=float))
