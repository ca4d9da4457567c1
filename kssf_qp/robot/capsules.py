"""Capsules that contain the robot's moving collision geometry, for distance constraints.

A capsule is a segment ``[p0, p1]`` and a radius ``r``: the points within ``r`` of the
segment. :func:`fit_capsules` covers the URDF *collision* geometry (``robot.collision_model``)
of every moving arm joint with one capsule, or two where one is loose, expressed in that
joint's frame (Pinocchio's ``oMi``, where the Jacobians live; a URDF link frame coincides
with its joint frame). Geometry fixed to the world (pedestal, torso, head) gets none: it
cannot move away, so a constraint on it would only make the QP infeasible. The hand and
gripper, rigid with the last wrist joint, are covered with that joint's geometry.

Containment is exact, not approximate: every point of the collision geometry lies within
the radius of its joint's capsule(s). The radius is the maximum over the geometry's
*extreme points* of their distance to the segment, and the distance to a segment is a
convex function, so its maximum over a convex piece (triangle, box, cylinder) is at an
extreme point:

* meshes and boxes: their vertices (the maximum over a triangle is at a vertex);
* spheres and capsules (primitives): their centre(s) with the primitive's radius added;
* cylinders: the two rim circles sampled at spacing ``delta`` with a margin: the distance
  is 1-Lipschitz in the point, so a point of the arc lies within ``2 r sin(pi/(2N))`` of a
  sample (``N`` samples per rim), which is added to that sample's distance.

Fit: for the extreme points of one joint, the capsule axis is one of the three principal
axes (through the centroid, or through the centre of the points' bounding rectangle
across the axis); for each axis the radius is scanned from the smallest possible (the
largest distance to the axis) upward, the ends of the segment are trimmed to the
shortest segment with that radius (a point at axial coordinate t and axis distance rho
is within R of ``[a, b]`` iff ``t - sqrt(R^2 - rho^2) <= b`` and
``t + sqrt(R^2 - rho^2) >= a``), and the smallest volume wins. Then the radius is
recomputed exactly for the chosen segment (plus 1 nm against rounding).

Two capsules per joint are used when they have at most ``SPLIT_GAIN`` (0.75) of the
single capsule's volume, with the joint's geometry objects parted along a principal axis
(Baxter: the shoulder cylinder and the upper-arm cylinder that hang on the same joint,
0.48-0.62 of one capsule). A single mesh is not cut: for the Panda's elbow-shaped links
the best cut across a principal axis saved 0-16 % of the volume, not worth a second set
of rows.

Arm-arm pairs (for self-collision rows): every pair of capsules of different arms,
except pairs that cover a link pair that the ground-truth checker
(:class:`~kssf_qp.robot.collision.CollisionChecker`) excludes (touching at the neutral
posture, or listed in the robot file), and pairs whose capsules already overlap at the
neutral posture (their rows would be violated at rest; the capsules are larger than the
links they contain). Fitting takes a few tens of milliseconds per robot; nothing is cached.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import coal
import numpy as np

from kssf_qp.errors import MeshError
from kssf_qp.robot import _distance_kernels as dk
from kssf_qp.robot.link_meshes import geometry_mesh

#: rim sample spacing [m] of cylinders (for the exact radius; the fit uses 24 per rim)
RIM_SPACING_M = 2e-4
#: accept two capsules for a joint when their volumes sum to at most this fraction of one
SPLIT_GAIN = 0.75
#: added to every fitted radius [m] so that rounding cannot put a point outside
RADIUS_EPS_M = 1e-9
_SCAN = np.linspace(0.0, 1.0, 17)


class _Piece(NamedTuple):
    """One collision geometry object in its joint frame: ``points`` (N,3) extreme points
    with margins ``pad`` (N,) (a point stands for a ball of that radius), ``coarse``
    (M,3) a subset for the fit, ``link`` the URDF link (frame) name."""

    points: np.ndarray
    pad: np.ndarray
    coarse: np.ndarray
    link: str


@dataclass(frozen=True)
class CapsuleSet:
    """The robot's capsules (C of them) and its arm-arm capsule pairs (K).

    ``names`` (C,): the joint's child link name, with ``_0``/``_1`` when a joint has two;
    ``links`` (C,): the URDF links whose collision geometry each capsule contains; ``arm``
    (C,) arm names; ``joint_id`` (C,) Pinocchio joint ids (``robot.pin_model``); ``frame_id``
    (C,) the body frame of the joint's child link; ``p0_l``, ``p1_l`` (C,3) [m] segment ends
    in the joint frame; ``radius`` (C,) [m]; ``pairs`` (K,2) capsule indices of different
    arms (lower index first); ``excluded`` ((name_a, name_b, reason), ...) the
    different-arm pairs left out. Arrays are read-only.
    """

    names: tuple[str, ...]
    links: tuple[tuple[str, ...], ...]
    arm: tuple[str, ...]
    joint_id: np.ndarray
    frame_id: np.ndarray
    p0_l: np.ndarray
    p1_l: np.ndarray
    radius: np.ndarray
    pairs: np.ndarray
    excluded: tuple[tuple[str, str, str], ...]

    @property
    def C(self) -> int:
        return len(self.names)

    def world_endpoints(self, joint_poses: np.ndarray) -> np.ndarray:
        """(C,2,3) segment ends in the world from the joint poses ``T_wj`` (C,4,4) of each
        capsule's joint."""
        R, t = joint_poses[:, :3, :3], joint_poses[:, :3, 3]
        ends = np.stack([self.p0_l, self.p1_l], axis=1)  # (C,2,3)
        return np.einsum("cij,ckj->cki", R, ends) + t[:, None, :]


# ---------------------------------------------------------------------------------------
# extreme points of one geometry object


def _transform(P: np.ndarray, M: np.ndarray) -> np.ndarray:
    return P @ M[:3, :3].T + M[:3, 3]


def _piece(go, link: str) -> _Piece:
    g = go.geometry
    M = go.placement.homogeneous
    if isinstance(g, coal.BVHModelBase | coal.Box):
        P = _transform(geometry_mesh(g)[0], M)
        return _Piece(P, np.zeros(len(P)), P, link)
    if isinstance(g, coal.Sphere):
        P = _transform(np.zeros((1, 3)), M)
        return _Piece(P, np.array([float(g.radius)]), P, link)
    if isinstance(g, coal.Capsule):
        hl = float(g.halfLength)
        P = _transform(np.array([[0, 0, -hl], [0, 0, hl]], dtype=float), M)
        return _Piece(P, np.full(2, float(g.radius)), P, link)
    if isinstance(g, coal.Cylinder):
        r, hl = float(g.radius), float(g.halfLength)

        def rims(N):
            th = 2.0 * np.pi * np.arange(N) / N
            ring = np.c_[r * np.cos(th), r * np.sin(th)]
            return np.r_[np.c_[ring, np.full(N, hl)], np.c_[ring, np.full(N, -hl)]]

        N = max(8, int(np.ceil(2.0 * np.pi * r / RIM_SPACING_M)))
        pad = np.full(2 * N, 2.0 * r * np.sin(np.pi / (2 * N)))
        return _Piece(_transform(rims(N), M), pad, _transform(rims(24), M), link)
    raise MeshError(
        f"collision geometry {go.name!r} is a {type(g).__name__}; capsules support meshes "
        "(BVHModel), Box, Sphere, Capsule and Cylinder"
    )


# ---------------------------------------------------------------------------------------
# the fit


def segment_distances(P: np.ndarray, p0: np.ndarray, p1: np.ndarray) -> np.ndarray:
    """(N,) distances of points ``P`` (N,3) to the segment ``[p0, p1]``."""
    e = p1 - p0
    L2 = float(e @ e)
    t = np.clip((P - p0) @ e / L2, 0.0, 1.0) if L2 > 0.0 else np.zeros(len(P))
    return np.linalg.norm(P - p0 - t[:, None] * e, axis=1)


def _axis_fit(P: np.ndarray, pad: np.ndarray, u: np.ndarray, c: np.ndarray):
    """Best trimmed segment along the line ``c + t u``: (volume, p0, p1)."""
    d = P - c
    t = d @ u
    rho = np.linalg.norm(d - t[:, None] * u, axis=1)
    R0 = float(np.max(rho + pad))
    Rs = R0 * (1.0 + _SCAN)[:, None]
    s = np.sqrt(np.maximum((Rs - pad) ** 2 - rho**2, 0.0))
    b = np.max(t - s, axis=1)
    a = np.min(t + s, axis=1)
    R = Rs[:, 0]
    vol = np.pi * R**2 * np.maximum(b - a, 0.0) + 4.0 / 3.0 * np.pi * R**3
    k = int(np.argmin(vol))
    if a[k] <= b[k]:
        return float(vol[k]), c + a[k] * u, c + b[k] * u
    m = c + 0.5 * (a[k] + b[k]) * u  # a ball: any centre in [b, a] contains all points
    return float(vol[k]), m, m.copy()


def _principal_axes(P: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    c = P.mean(axis=0)
    if len(P) < 2:
        return c, np.eye(3)
    X = P - c
    _, U = np.linalg.eigh(X.T @ X)
    return c, U[:, ::-1]  # columns: largest variance first


def _coarse_fit(P: np.ndarray, pad: np.ndarray, full: bool = True):
    """(volume, p0, p1) of the best of the principal-axis fits of the points (``full``
    False: the first principal axis through the centroid only, for ranking candidates)."""
    c, U = _principal_axes(P)
    if not full:
        return _axis_fit(P, pad, U[:, 0], c)
    best = None
    for k in range(3):
        u = U[:, k]
        B = U[:, [i for i in range(3) if i != k]]
        q = (P - c) @ B
        c2 = c + B @ (0.5 * (q.max(axis=0) + q.min(axis=0)))
        for cc in (c, c2):
            cand = _axis_fit(P, pad, u, cc)
            if best is None or cand[0] < best[0]:
                best = cand
    return best


def _capsule_volume(p0, p1, r) -> float:
    return float(np.pi * r * r * np.linalg.norm(p1 - p0) + 4.0 / 3.0 * np.pi * r**3)


def _exact(P: np.ndarray, pad: np.ndarray, p0, p1) -> float:
    return float(np.max(segment_distances(P, p0, p1) + pad)) + RADIUS_EPS_M


def _fit_points(coarse, coarse_pad, P, pad):
    """(volume, p0, p1, radius): segment from the coarse points, exact radius for ``P``."""
    _, p0, p1 = _coarse_fit(coarse, coarse_pad)
    r = _exact(P, pad, p0, p1)
    return _capsule_volume(p0, p1, r), p0, p1, r


def _stack_coarse(pieces: list[_Piece]) -> tuple[np.ndarray, np.ndarray]:
    """The pieces' coarse points and margins, stacked."""
    return (np.concatenate([p.coarse for p in pieces]),
            np.concatenate([_coarse_pad(p) for p in pieces]))  # fmt: skip


def _coarse_pad(p: _Piece) -> np.ndarray:
    if len(p.coarse) == len(p.points):
        return p.pad
    return np.zeros(len(p.coarse))  # cylinder rims: the exact radius adds the margin


def _split(pieces: list[_Piece], one_volume: float):
    """The best two-capsule cover, or None: a list of two (p0, p1, r, links).

    Candidates (the pieces sorted along a principal axis, cut in two) are ranked by a
    quick fit (first principal axis only); the best one is refitted in full and kept when
    its volume is at most ``SPLIT_GAIN`` of one capsule's."""
    if len(pieces) < 2:
        return None
    _, U = _principal_axes(_stack_coarse(pieces)[0])
    cands = []  # (quick volume, pieces A, pieces B)
    for k in range(3):
        order = np.argsort([p.coarse.mean(axis=0) @ U[:, k] for p in pieces])
        for cut in range(1, len(pieces)):
            ga, gb = [pieces[i] for i in order[:cut]], [pieces[i] for i in order[cut:]]
            vol = (_coarse_fit(*_stack_coarse(ga), full=False)[0]
                   + _coarse_fit(*_stack_coarse(gb), full=False)[0])  # fmt: skip
            cands.append((vol, ga, gb))
    _, ga, gb = min(cands, key=lambda c: c[0])
    fa, fb = _fit_pieces(ga), _fit_pieces(gb)
    if fa[0] + fb[0] > SPLIT_GAIN * one_volume:
        return None
    return [(fa[1], fa[2], fa[3], _links(ga)), (fb[1], fb[2], fb[3], _links(gb))]


def _links(pieces: list[_Piece]) -> tuple[str, ...]:
    return tuple(dict.fromkeys(p.link for p in pieces))


def _fit_pieces(pieces: list[_Piece]):
    """(volume, p0, p1, radius) of one capsule around ``pieces``."""
    P = np.concatenate([p.points for p in pieces])
    pad = np.concatenate([p.pad for p in pieces])
    return _fit_points(*_stack_coarse(pieces), P, pad)


def _fit_joint(pieces: list[_Piece], max_per_joint: int):
    """A list of (p0, p1, r, links) covering the pieces of one joint."""
    vol, p0, p1, r = _fit_pieces(pieces)
    if max_per_joint >= 2:
        two = _split(pieces, vol)
        if two is not None:
            return two
    return [(p0, p1, r, _links(pieces))]


def _ro(a, dtype=float) -> np.ndarray:
    a = np.array(a, dtype=dtype)
    a.setflags(write=False)
    return a


def fit_capsules(robot, *, max_per_joint: int = 2) -> CapsuleSet:
    """The :class:`CapsuleSet` of ``robot`` (a RobotModel): see the module docstring."""
    model, gm = robot.pin_model, robot.collision_model
    joint_arm = {}
    for a in robot.arms:
        for qi in a.joint_idx:
            for j in range(1, model.njoints):
                if model.joints[j].idx_q == int(qi):
                    joint_arm[j] = a.name
    by_joint: dict[int, list[_Piece]] = {}
    for go in gm.geometryObjects:
        if go.parentJoint in joint_arm:
            by_joint.setdefault(go.parentJoint, []).append(
                _piece(go, model.frames[go.parentFrame].name)
            )
    names, links, arms, jids, fids, p0s, p1s, radii = [], [], [], [], [], [], [], []
    for j in sorted(by_joint):
        fid = robot._child_link_frame(j)
        base = model.frames[fid].name if fid is not None else model.names[j]
        caps = _fit_joint(by_joint[j], max_per_joint)
        for i, (p0, p1, r, ln) in enumerate(caps):
            names.append(base if len(caps) == 1 else f"{base}_{i}")
            links.append(ln)
            arms.append(joint_arm[j])
            jids.append(j)
            fids.append(fid if fid is not None else -1)
            p0s.append(p0)
            p1s.append(p1)
            radii.append(r)
    caps = CapsuleSet(tuple(names), tuple(links), tuple(arms), _ro(jids, np.int64),
                      _ro(fids, np.int64), _ro(np.reshape(p0s, (-1, 3))),
                      _ro(np.reshape(p1s, (-1, 3))), _ro(radii), _ro(np.zeros((0, 2)), np.int64),
                      ())  # fmt: skip
    pairs, excluded = _arm_pairs(robot, caps)
    return CapsuleSet(caps.names, caps.links, caps.arm, caps.joint_id, caps.frame_id, caps.p0_l,
                      caps.p1_l, caps.radius, pairs, excluded)  # fmt: skip


def _arm_pairs(robot, caps: CapsuleSet):
    """Different-arm capsule pairs minus the exclusions (module docstring)."""
    C = caps.C
    cand = [(a, b) for a in range(C) for b in range(a + 1, C) if caps.arm[a] != caps.arm[b]]
    if not cand:
        return _ro(np.zeros((0, 2)), np.int64), ()
    from kssf_qp.robot.collision import CollisionChecker

    checker = CollisionChecker(robot)
    link_excl = {frozenset(p): checker.exclusion_reasons[p] for p in checker.excluded_pairs}
    import pinocchio as pin

    data = robot.pin_model.createData()
    pin.forwardKinematics(robot.pin_model, data, robot.q_neutral)
    T = np.array([data.oMi[int(j)].homogeneous for j in caps.joint_id]).reshape(-1, 4, 4)
    E = caps.world_endpoints(T)
    keep, excluded = [], []
    for a, b in cand:
        why = next((link_excl[frozenset((la, lb))] for la in caps.links[a] for lb in caps.links[b]
                    if frozenset((la, lb)) in link_excl), None)  # fmt: skip
        if why is None:
            d = dk.capsule_capsule_np(E[a, 0], E[a, 1], caps.radius[a], E[b, 0], E[b, 1],
                                      caps.radius[b])[0]  # fmt: skip
            if d <= robot.config.touch_margin_m:
                why = f"capsules overlap at q_neutral (d = {d:.4f} m)"
        if why is None:
            keep.append((a, b))
        else:
            excluded.append((caps.names[a], caps.names[b], why))
    return _ro(np.array(keep, dtype=np.int64).reshape(-1, 2), np.int64), tuple(excluded)
