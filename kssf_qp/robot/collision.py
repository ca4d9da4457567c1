"""Ground-truth distances with coal: robot collision geometry vs scene objects and arm vs arm.

This is the yardstick of a run, not part of the controller: the URDF collision model of the
(reduced) robot, placed at ``q`` by Pinocchio, against

* external objects, each a box ``("box", size (3,) [m])`` centred on its frame, a mesh
  ``("mesh", vertices (V,3) [m], faces (F,3))`` in its frame, or any coal geometry, posed by
  a world transform ``T_wo`` (4,4) per call;
* the other arm(s): every pair (geometry of arm A, geometry of arm B), except pairs of links
  that are closer than ``touch_margin_m`` at the neutral posture (they touch by design, e.g.
  through the torso mount) and pairs listed in the robot YAML
  (``self_collision.exclude_pairs``). Same-arm pairs are never measured ("the two arms").

Only geometry that moves with a controlled joint counts as "the robot" by default
(``include_base=False``): the pedestal, torso and head cannot move away from anything, so
including them would measure the scene, not the controller. Distances are coal's (signed:
negative when primitives interpenetrate). A broad phase with bounding spheres skips pairs whose
lower bound ``|c_a - c_b| - r_a - r_b`` already exceeds the best distance found, so the answer
is exactly the minimum over all pairs.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import NamedTuple

import coal
import numpy as np
import pinocchio as pin

from kssf_qp._jit import kernels
from kssf_qp.errors import KssfError, MeshError, StateError
from kssf_qp.robot.se3_block import se3_block

_sk = kernels("kssf_qp.robot._broad_phase_kernels")


class ExcludedPair(NamedTuple):
    """Two robot links whose distance the self measure ignores (``for a, b in ...`` works)."""

    a: str
    b: str


class DistanceReport(NamedTuple):
    """Ground truth at one q [m]: ``external`` (S,) per object (+inf if no robot geometry),
    ``self_m`` the arm-arm minimum (NaN when the robot has no measured self pairs) and
    ``self_pair`` the two links achieving it (None without self pairs)."""

    external: np.ndarray
    self_m: float
    self_pair: tuple[str, str] | None


def make_geometry(spec) -> coal.CollisionGeometry:
    """A coal geometry from ``("box", size)``, ``("mesh", V, F)`` or a coal geometry."""
    if isinstance(spec, coal.CollisionGeometry):
        return spec
    if not isinstance(spec, tuple | list) or not spec:
        raise KssfError(
            f"external geometry must be ('box', size), ('mesh', vertices, faces) or a coal "
            f"geometry, got {spec!r:.80}"
        )
    kind = spec[0]
    if kind == "box" and len(spec) == 2:
        size = np.asarray(spec[1], dtype=float)
        if size.shape != (3,) or not np.all(np.isfinite(size)) or np.any(size <= 0):
            raise MeshError(f"box size must be 3 finite numbers > 0 [m], got {spec[1]!r}")
        return coal.Box(float(size[0]), float(size[1]), float(size[2]))
    if kind == "mesh" and len(spec) == 3:
        V = np.asarray(spec[1], dtype=float)
        F = np.asarray(spec[2])
        if V.ndim != 2 or V.shape[1] != 3 or len(V) < 3 or not np.all(np.isfinite(V)):
            raise MeshError(f"mesh vertices must be (V,3) finite with V >= 3, got {V.shape}")
        if F.ndim != 2 or F.shape[1] != 3 or len(F) == 0:
            raise MeshError(f"mesh faces must be (F,3) with F >= 1, got {F.shape}")
        if not np.issubdtype(F.dtype, np.integer) or F.min() < 0 or F.max() >= len(V):
            raise MeshError(f"mesh faces must be integer indices in [0, {len(V) - 1}]")
        m = coal.BVHModelOBBRSS()
        m.beginModel(len(F), len(V))
        m.addVertices(V)
        m.addTriangles(F.astype(np.int64))
        m.endModel()
        return m
    raise KssfError(f"unknown external geometry {kind!r}; allowed: 'box', 'mesh'")


#: Relative volume difference below which a mesh counts as convex (its hull is the mesh).
CONVEX_VOLUME_TOL = 1e-3


def convex_hull_if_convex(geom: coal.CollisionGeometry) -> coal.CollisionGeometry | None:
    """The convex hull of a coal triangle mesh if the mesh is convex (hull volume within
    :data:`CONVEX_VOLUME_TOL` of the mesh's), else None (also for non-meshes)."""
    if not isinstance(geom, coal.BVHModelBase):
        return None
    mesh = geom.clone()
    mesh.buildConvexHull(True, "Qt")   # keep triangles: the hull has a volume
    hull = mesh.convex
    v_mesh, v_hull = float(geom.computeVolume()), float(hull.computeVolume())
    if not v_mesh > 0 or abs(v_hull - v_mesh) > CONVEX_VOLUME_TOL * v_mesh:
        return None
    return hull


def _bounding_sphere(geom: coal.CollisionGeometry) -> tuple[np.ndarray, float]:
    geom.computeLocalAABB()
    return np.array(geom.aabb_center, dtype=float), float(geom.aabb_radius)


def _pose(T) -> pin.SE3:
    T = np.asarray(T, dtype=float)
    if T.shape != (4, 4) or not np.all(np.isfinite(T)):
        raise StateError(f"object pose must be a finite (4,4) transform, got shape {T.shape}")
    return pin.SE3(T[:3, :3].copy(), T[:3, 3].copy())


class CollisionChecker:
    """coal distances of one robot against a fixed list of external geometries and itself.

    ``geometries``: the scene objects (their poses are given per call, in the same order).
    Attributes: ``robot_geometry`` (names measured), ``self_pairs`` (geometry index pairs
    measured), ``excluded_pairs`` (list of :class:`ExcludedPair`, link names),
    ``exclusion_reasons`` ({pair: "touch at q_neutral (d = ... m)" | "robot yaml"}),
    ``has_self_pairs``.

    ``convex_meshes``: a robot mesh that is convex (its convex hull's volume within
    :data:`CONVEX_VOLUME_TOL` of its own) is measured as its hull (``coal.Convex``, GJK):
    the same distance while apart (to the hull's triangulation, ~1e-4 m), a true
    penetration depth (EPA) when overlapping where the triangle soup gives the depth of
    the nearest triangles, and several times faster. Non-convex meshes stay triangle
    meshes. ``convex_meshes_used`` names the geometries measured as hulls.
    """

    def __init__(self, robot, geometries: Sequence = (), *, include_base: bool = False,
                 convex_meshes: bool = False):
        self.robot = robot
        self.model: pin.Model = robot.pin_model
        self.data = self.model.createData()
        gm: pin.GeometryModel = robot.collision_model
        self.geometry_model = gm
        self.geometry_data = pin.GeometryData(gm)
        # live references into geometry_data.oMg (updated in place by each placement)
        self._oMg_items = self.geometry_data.oMg.tolist()
        joint_arm: dict[int, str] = {}
        for a in robot.arms:
            for qi in a.joint_idx:
                joint_arm[self._joint_of_q(int(qi))] = a.name
        ids = [i for i, go in enumerate(gm.geometryObjects) if include_base or go.parentJoint != 0]
        self._ids = ids
        self._ids_arr = np.array(ids, dtype=np.int64)
        self._placed: np.ndarray | None = None  # the q of the current placement
        self._M = [self._oMg_items[i] for i in ids]
        self._oMg = self._bulk_view(gm)
        self.robot_geometry = [gm.geometryObjects[i].name for i in ids]
        self._geoms = [gm.geometryObjects[i].geometry for i in ids]
        self.convex_meshes_used: list[str] = []
        if convex_meshes:
            hulls = robot.collision_hulls
            for k, i in enumerate(ids):
                hull = hulls[i]
                if hull is not None:
                    self._geoms[k] = hull
                    self.convex_meshes_used.append(self.robot_geometry[k])
        spheres = [_bounding_sphere(g) for g in self._geoms]
        self._c_local = np.array([s[0] for s in spheres]).reshape(-1, 3)
        self._c_buf = np.zeros_like(self._c_local)  # world centres, rewritten per placement
        self._r = np.array([s[1] for s in spheres])
        self._link = [self.model.frames[gm.geometryObjects[i].parentFrame].name for i in ids]
        self._arm = [joint_arm.get(gm.geometryObjects[i].parentJoint) for i in ids]

        self.external = [make_geometry(g) for g in geometries]
        self._setup_capsules()
        ext_spheres = [_bounding_sphere(g) for g in self.external]
        self._ext_c = np.array([s[0] for s in ext_spheres]).reshape(-1, 3)
        self._ext_r = np.array([s[1] for s in ext_spheres])
        self._req = coal.DistanceRequest()
        self._res = coal.DistanceResult()

        self._build_self_pairs()

    def _setup_capsules(self) -> None:
        """The capsule bound of box objects (:meth:`capsule_bounds`): on when numba is on,
        some objects are boxes, the robot's capsules cover every measured geometry's joint
        and ``data.oMi`` has the bulk layout."""
        self._boxes = np.array([s for s, g in enumerate(self.external)
                                if isinstance(g, coal.Box)], dtype=np.int64)
        self._H = np.zeros((len(self.external), 3))
        for s in self._boxes:
            self._H[s] = np.asarray(self.external[s].halfSide, dtype=float)
        self._caps = None
        if _sk is None or not len(self._boxes) or not self._ids:
            return
        caps = self.robot.capsules
        joints = {self.geometry_model.geometryObjects[i].parentJoint for i in self._ids}
        oMi = se3_block(self.data.oMi, self.model.njoints)
        if oMi is None or not joints <= {int(j) for j in caps.joint_id}:
            return  # pragma: no cover - another layout, or geometry the capsules miss
        self._oMi = oMi
        self._caps = (np.ascontiguousarray(caps.joint_id, dtype=np.int64),
                      np.ascontiguousarray(caps.p0_l), np.ascontiguousarray(caps.p1_l),
                      np.ascontiguousarray(caps.radius))

    # ------------------------------------------------------------------------------------
    def _joint_of_q(self, qi: int) -> int:
        for j in range(1, self.model.njoints):
            if self.model.joints[j].idx_q == qi:
                return j
        raise KssfError(f"no joint at q index {qi}")

    def _build_self_pairs(self) -> None:
        cfg = self.robot.config
        configured = {frozenset(p) for p in cfg.exclude_pairs}
        cand = []
        for a in range(len(self._ids)):
            for b in range(a + 1, len(self._ids)):
                arm_a, arm_b = self._arm[a], self._arm[b]
                if arm_a is None or arm_b is None or arm_a == arm_b:
                    continue
                cand.append((a, b))
        self._place(self.robot.q_neutral)
        reasons: dict[ExcludedPair, str] = {}
        keep = []
        for a, b in cand:
            key = ExcludedPair(*sorted((self._link[a], self._link[b])))
            if frozenset((self._link[a], self._link[b])) in configured:
                reasons.setdefault(key, "robot yaml")
                continue
            d = self._pair_distance(a, b)
            if d <= cfg.touch_margin_m:
                reasons[key] = f"touch at q_neutral (d = {d:.4f} m)"
                continue
            keep.append((a, b))
        # A link pair is excluded as a whole: drop remaining geometry pairs of excluded links.
        keep = [
            (a, b)
            for a, b in keep
            if ExcludedPair(*sorted((self._link[a], self._link[b]))) not in reasons
        ]
        self.self_pairs: list[tuple[int, int]] = keep
        self._pa = np.array([p[0] for p in keep], dtype=np.int64)
        self._pb = np.array([p[1] for p in keep], dtype=np.int64)
        self.excluded_pairs: list[ExcludedPair] = sorted(reasons)
        self.exclusion_reasons = dict(reasons)

    @property
    def has_self_pairs(self) -> bool:
        return bool(self.self_pairs)

    def _bulk_view(self, gm) -> np.ndarray | None:
        """The (G, 12) view of all placements, checked once against element reads at a
        random posture (None: read element by element)."""
        view = se3_block(self.geometry_data.oMg, len(gm.geometryObjects))
        if view is None or not self._ids:
            return None
        q = pin.randomConfiguration(self.model)
        pin.updateGeometryPlacements(self.model, self.data, gm, self.geometry_data, q)
        ref = np.array([np.concatenate((M.rotation.T.reshape(9), M.translation))
                        for M in self._oMg_items])
        return view if np.array_equal(view, ref) else None  # pragma: no branch

    def _place(self, q) -> None:
        """Place the geometry (and ``data.oMi``) at ``q``; nothing to do when the last
        placement was at the same ``q`` (a caller bounding, then measuring one state)."""
        q = np.asarray(q, dtype=float)
        if q.shape != (self.robot.n,) or not np.all(np.isfinite(q)):
            raise StateError(f"q must be finite with shape ({self.robot.n},), got {q.shape}")
        if self._placed is not None and np.array_equal(q, self._placed):
            return
        self._placed = q.copy()
        pin.updateGeometryPlacements(
            self.model, self.data, self.geometry_model, self.geometry_data, q
        )
        if not self._ids:
            self._c_world = np.zeros((0, 3))
            return
        if self._oMg is not None and _sk is not None:
            _sk.place_centres(self._oMg, self._ids_arr, self._c_local, self._c_buf)
            self._c_world = self._c_buf
        elif self._oMg is not None:
            raw = self._oMg[self._ids_arr]  # (G, 12) rows [R column-major, t]
            cols = raw[:, :9].reshape(-1, 3, 3)  # cols[g, k] = column k of R_g
            self._c_world = np.einsum("gkj,gk->gj", cols, self._c_local) + raw[:, 9:]
        else:  # pragma: no cover - storage layout differs: read element by element
            R = np.array([M.rotation for M in self._M])
            t = np.array([M.translation for M in self._M])
            self._c_world = (R @ self._c_local[:, :, None])[:, :, 0] + t

    def _pair_distance(self, a: int, b: int) -> float:
        self._res.clear()
        return float(
            coal.distance(
                self._geoms[a], self._M[a], self._geoms[b], self._M[b], self._req, self._res
            )
        )

    # ------------------------------------------------------------------------------------
    def external_distances(self, q, poses: Sequence, cutoff=None) -> np.ndarray:
        """(S,) minimum distance [m] between the robot and each external object at ``q``.

        ``poses[s]`` is the world pose (4,4) of object s (the order of ``geometries``).
        ``cutoff`` (S,) [m] (None: +inf): object s's distance is exact where it is below
        ``cutoff[s]``; otherwise the result is a lower bound that is ``>= cutoff[s]``
        (the bounding spheres, or ``cutoff[s]`` itself), which skips the exact pairs. A
        running minimum passed as the cutoff keeps the minimum over many calls exact.
        """
        S = len(self.external)
        T = self._poses(poses)
        self._place(q)
        out = np.full(S, np.inf)
        if S == 0 or not self._ids:
            return out
        lb = self._sphere_bounds(T)  # (S, G) bounding-sphere lower bounds
        lb_min = lb.min(axis=1)
        best_all = np.full(S, np.inf) if cutoff is None else np.asarray(cutoff, dtype=float)
        req, res = self._req, self._res
        for s in np.flatnonzero(lb_min < best_all):
            best = float(best_all[s])
            M = _pose(T[s])
            geom, lbs = self.external[s], lb[s]
            for g in np.argsort(lbs):
                if lbs[g] >= best:
                    break
                res.clear()
                d = coal.distance(self._geoms[g], self._M[g], geom, M, req, res)
                best = min(best, float(d))
            out[s] = best
        skipped = lb_min >= best_all
        out[skipped] = lb_min[skipped]
        return out

    def _poses(self, poses) -> np.ndarray:
        """The objects' poses as one contiguous (S, 4, 4) array, one per external geometry
        (finiteness is checked where they are used)."""
        S = len(self.external)
        if len(poses) != S:
            raise KssfError(f"got {len(poses)} poses for {S} external geometries")
        T = np.ascontiguousarray(poses, dtype=float)
        if S and T.shape != (S, 4, 4):
            raise StateError(f"object poses must be (4,4) transforms, got shape {T.shape}")
        return T.reshape(S, 4, 4)

    def _sphere_bounds(self, T: np.ndarray) -> np.ndarray:
        """(S, G) lower bounds ``|c_g - c_s| - r_g - r_s`` of every (object, geometry)
        pair at the placed posture; object poses ``T`` (S, 4, 4) must be finite."""
        lb = np.empty((len(T), len(self._ids)))
        if _sk is not None:
            ok = _sk.sphere_bounds(T, self._c_world, self._r,
                                   self._ext_c, self._ext_r, lb)
        else:
            ok = bool(np.all(np.isfinite(T)))
            c = np.einsum("sij,sj->si", T[:, :3, :3], self._ext_c) + T[:, :3, 3]  # (S, 3)
            diff = self._c_world[None, :, :] - c[:, None, :]
            lb[:] = (np.sqrt(np.einsum("sgi,sgi->sg", diff, diff)) - self._r[None, :]
                     - self._ext_r[:, None])
        if not ok:
            raise StateError("object poses must be finite (4,4) transforms")
        return lb

    def self_distance(self, q, cutoff: float = np.inf) -> float:
        """Minimum arm-arm distance [m] over the measured pairs at ``q``; NaN if none.

        Exact where below ``cutoff`` [m], else a lower bound ``>= cutoff`` (as for
        :meth:`external_distances`).
        """
        self._place(q)
        return self._self_min(cutoff)[0]

    def lower_bounds(self, q, poses, *, self_pairs: bool = True) -> tuple[np.ndarray, float]:
        """Bounding-sphere lower bounds at ``q``: (S,) per external object (poses as for
        :meth:`external_distances`; +inf without robot geometry) and of the arm-arm
        distance (NaN without self pairs or with ``self_pairs`` False). No pair is measured:
        this is the broad phase alone, for callers that measure later
        (:class:`~kssf_qp.sim.ground_truth.MinimumGroundTruth`)."""
        S = len(self.external)
        T = self._poses(poses)
        self._place(q)
        ext = np.full(S, np.inf)
        if S and self._ids:
            ext = self._sphere_bounds(T).min(axis=1)
        own = float(self._self_bounds().min()) if self_pairs and self.self_pairs else np.nan
        return ext, own

    def capsule_bounds(self, q, poses) -> np.ndarray:
        """(S,) lower bounds [m] of each box object's signed distance at ``q`` from the
        robot's capsules (tighter than the spheres; penetrating or not, see
        :mod:`kssf_qp.robot._broad_phase_kernels`); ``-inf`` for other objects or when the
        bound is off."""
        out = np.full(len(self.external), -np.inf)
        if self._caps is None:
            return out
        T = self._poses(poses)
        if not np.all(np.isfinite(T)):
            raise StateError("object poses must be finite (4,4) transforms")
        self._place(q)  # also places data.oMi
        _sk.capsule_box_min(self._oMi, *self._caps, T, self._H, self._boxes, out)
        return out

    def capsule_bounds_series(self, E, poses) -> np.ndarray | None:
        """(n, S) :meth:`capsule_bounds` at n instants, from the capsules' world segments
        ``E`` (n, C, 2, 3) (``Kinematics.capsule_endpoints`` of each instant: the robot is
        not placed) and the objects' poses (n, S, 4, 4); ``-inf`` for objects that are not
        boxes. None when the bound is off (see :meth:`capsule_bounds`)."""
        if self._caps is None:
            return None
        E = np.ascontiguousarray(E, dtype=float)
        T = np.ascontiguousarray(poses, dtype=float)
        n, S, C = len(E), len(self.external), len(self._caps[0])
        if E.shape != (n, C, 2, 3) or T.shape != (n, S, 4, 4):
            raise StateError(f"need capsule segments ({n}, {C}, 2, 3) and object poses "
                             f"({n}, {S}, 4, 4), got {E.shape} and {T.shape}")
        out = np.full((n, S), -np.inf)
        if not _sk.capsule_box_min_series(E, self._caps[3], T, self._H, self._boxes, out):
            raise StateError("capsule segments and object poses must be finite")
        return out

    def _self_bounds(self) -> np.ndarray:
        """(pairs,) bounding-sphere lower bounds of the measured arm-arm pairs."""
        cw, r = self._c_world, self._r
        return np.linalg.norm(cw[self._pa] - cw[self._pb], axis=1) - r[self._pa] - r[self._pb]

    def _self_min(self, cutoff: float = np.inf) -> tuple[float, tuple[str, str] | None]:
        if not self.self_pairs:
            return float("nan"), None
        lb = self._self_bounds()
        best, pair = float(cutoff), None
        if lb.min() >= best:
            return float(lb.min()), None
        for k in np.argsort(lb):
            if lb[k] >= best:
                break
            a, b = int(self._pa[k]), int(self._pb[k])
            d = self._pair_distance(a, b)
            if d < best:
                best, pair = d, (self._link[a], self._link[b])
        return float(best), pair

    def closest_link(self, q, poses: Sequence, s: int) -> tuple[float, str | None]:
        """The distance [m] between the robot at ``q`` and external object ``s`` (poses as
        for :meth:`external_distances`) and the link whose collision geometry achieves it
        (the link in contact when the distance is negative; None without robot geometry).
        Every geometry is measured: for one instant, not for a loop."""
        T = self._poses(poses)
        if not 0 <= s < len(self.external):
            raise KssfError(f"no external object {s}; there are {len(self.external)}")
        self._place(q)
        M, geom = _pose(T[s]), self.external[s]
        best, link = np.inf, None
        for g in range(len(self._ids)):
            self._res.clear()
            d = float(coal.distance(self._geoms[g], self._M[g], geom, M, self._req, self._res))
            if d < best:
                best, link = d, self._link[g]
        return best, link

    def distances(self, q, poses: Sequence = ()) -> DistanceReport:
        """External distances and the self distance at ``q`` in one record."""
        ext = self.external_distances(q, poses) if self.external else np.zeros(0)
        if not self.external:
            self._place(q)
        d, pair = self._self_min()
        return DistanceReport(ext, d, pair)
