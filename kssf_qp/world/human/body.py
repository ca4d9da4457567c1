"""The human upper body as eight boxes (the paper's fig. 15), placed from skeleton keypoints.

Parts (:data:`PART_NAMES`) and the two keypoints each box spans (proximal -> distal)::

    head             neck -> head            torso            pelvis -> neck
    upper_arm_left   shoulder_left -> elbow_left     (and _right)
    forearm_left     elbow_left -> wrist_left        (and _right)
    hand_left        wrist_left -> hand_left         (and _right)

Box frames (sec. 4.3: "a frame local to each single box ... exploiting the position of the
set of points ... returned by [the] skeletal tracking"):

* origin at the midpoint of the two keypoints, **z axis along the bone** (proximal ->
  distal), box centred on the origin with edge lengths ``size = (x, y, z)`` [m];
* torso reference frame ``R_t``: ``z_t`` = unit(neck - pelvis) (up), ``y_t`` = the part of
  (shoulder_left - shoulder_right) orthogonal to ``z_t`` (the person's left), ``x_t`` =
  ``y_t x z_t`` (forward). The torso box has ``R = R_t``;
* every other box turns with the torso and then by the **shortest arc** that takes the
  bone's neutral direction ``d0`` (in the torso frame: up for the head, down for arms and
  hands, the standing pose with hanging arms) onto its current direction:
  ``R = R_t A(d0 -> R_t^T u) R0`` with ``R0`` the neutral box orientation in the torso frame
  (head: identity; arm boxes: x forward, y to the person's right, z down). This is smooth
  for every bone direction except exactly opposite to ``d0`` (arm straight up, head
  straight down), where the arc's axis is undefined and the rotation by pi about ``x_t``
  is used. So the box frames do not flip when an arm reaches forward or sideways.

A frame is degenerate (``ok`` False) when a bone is shorter than 1 mm or the shoulders line
up with the spine. Box sizes are fixed: the tracked bone length does not resize the box.

Default sizes for an adult of stature H = 1.75 m (about the 50th-percentile adult male
stature of DIN 33402-2), ``stature_m`` configurable. Lengths along the bone are the
segment-length ratios of Drillis & Contini (1966) as tabulated in D. A. Winter,
*Biomechanics and Motor Control of Human Movement*, 4th ed., 2009, fig. 4.1:

==============  ======================================  ============================
part            length along the bone (z)               cross-section x, y [m]
==============  ======================================  ============================
head            (1 - 0.818) H = 0.318 m (shoulder ht.   0.20 x 0.16
                to vertex: head and neck)
torso           (0.818 - 0.530) H = 0.504 m (shoulder   0.24 x 0.353 (width = 0.259 H
                height to hip height)                   shoulder breadth - 0.10)
upper arm       0.186 H = 0.326 m                       0.10 x 0.10
forearm         0.146 H = 0.256 m                       0.08 x 0.08
hand            0.108 H = 0.189 m                       0.09 x 0.03
==============  ======================================  ============================

The cross sections are rounded engineering values (not from the table); the torso width is
the shoulder breadth 0.259 H less one upper-arm thickness, so the shoulder keypoints of the
neutral skeleton sit at +-width/2.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, NamedTuple

import numpy as np

from kssf_qp._jit import enabled, njit
from kssf_qp.config_reader import join, rewrap
from kssf_qp.errors import ConfigError
from kssf_qp.world._checks import as_float, as_pose, as_vec3, check_keys, readonly
from kssf_qp.world.human.skeleton import KEYPOINT_INDEX, N_KEYPOINTS

PART_NAMES: tuple[str, ...] = (
    "head",
    "torso",
    "upper_arm_left",
    "upper_arm_right",
    "forearm_left",
    "forearm_right",
    "hand_left",
    "hand_right",
)

_UP = np.array([0.0, 0.0, 1.0])
_DOWN = np.array([0.0, 0.0, -1.0])
_ARM_R0 = np.diag([1.0, -1.0, -1.0])  # box x forward, y right, z down (torso frame)


@dataclass(frozen=True)
class BoxPart:
    """One body box: keypoints it spans and its neutral direction/orientation (torso frame)."""

    name: str
    proximal: str
    distal: str
    d0: np.ndarray  # (3,) neutral bone direction, torso frame
    R0: np.ndarray  # (3,3) neutral box orientation, torso frame (R0 e_z = d0)


def _parts() -> tuple[BoxPart, ...]:
    parts = [
        BoxPart("head", "neck", "head", _UP, np.eye(3)),
        BoxPart("torso", "pelvis", "neck", _UP, np.eye(3)),
    ]
    for seg, (a, b) in (
        ("upper_arm", ("shoulder", "elbow")),
        ("forearm", ("elbow", "wrist")),
        ("hand", ("wrist", "hand")),
    ):
        for side in ("left", "right"):
            parts.append(BoxPart(f"{seg}_{side}", f"{a}_{side}", f"{b}_{side}", _DOWN, _ARM_R0))
    order = {p.name: p for p in parts}
    return tuple(order[n] for n in PART_NAMES)


PARTS: tuple[BoxPart, ...] = _parts()
_PROX = np.array([KEYPOINT_INDEX[p.proximal] for p in PARTS])
_DIST = np.array([KEYPOINT_INDEX[p.distal] for p in PARTS])
_D0 = np.stack([p.d0 for p in PARTS])  # (8,3)
_R0 = np.stack([p.R0 for p in PARTS])  # (8,3,3)

#: Drillis & Contini ratios used for the defaults (fractions of stature H).
SHOULDER_HEIGHT_RATIO = 0.818
HIP_HEIGHT_RATIO = 0.530
SHOULDER_BREADTH_RATIO = 0.259
UPPER_ARM_RATIO = 0.186
FOREARM_RATIO = 0.146
HAND_RATIO = 0.108


def default_sizes(stature_m: float = 1.75) -> dict[str, np.ndarray]:
    """Default box sizes (x, y, z) [m] per part for stature ``stature_m`` (module table)."""
    H = as_float(stature_m, "stature_m", positive=True)
    ua = np.array([0.10, 0.10, UPPER_ARM_RATIO * H])
    fa = np.array([0.08, 0.08, FOREARM_RATIO * H])
    hand = np.array([0.09, 0.03, HAND_RATIO * H])
    sizes = {
        "head": np.array([0.20, 0.16, (1.0 - SHOULDER_HEIGHT_RATIO) * H]),
        "torso": np.array(
            [
                0.24,
                SHOULDER_BREADTH_RATIO * H - ua[0],
                (SHOULDER_HEIGHT_RATIO - HIP_HEIGHT_RATIO) * H,
            ]
        ),
    }
    for side in ("left", "right"):
        sizes[f"upper_arm_{side}"] = ua.copy()
        sizes[f"forearm_{side}"] = fa.copy()
        sizes[f"hand_{side}"] = hand.copy()
    return sizes


class BoxPoses(NamedTuple):
    """World poses of the eight boxes, :data:`PART_NAMES` order."""

    T: np.ndarray  # (8,4,4)
    ok: np.ndarray  # (8,) bool: False where the keypoints are degenerate or non-finite


class HumanBody:
    """Box sizes and the keypoint -> box-frame rule (module docstring).

    ``stature_m`` [m] sets the defaults; ``sizes`` maps part names to (3,) sizes [m]
    overriding them (unknown part names raise ConfigError listing the valid ones).
    """

    def __init__(self, stature_m: float = 1.75, sizes: Mapping[str, Any] | None = None):
        self.stature_m = as_float(stature_m, "stature_m", positive=True)
        base = default_sizes(self.stature_m)
        for name, size in (sizes or {}).items():
            if name not in base:
                raise ConfigError(
                    join("sizes", str(name)),
                    f"unknown body part; valid parts: {', '.join(PART_NAMES)}",
                )
            base[name] = as_vec3(size, join("sizes", name), positive=True)
        self.sizes: dict[str, np.ndarray] = {n: readonly(base[n]) for n in PART_NAMES}

    def size(self, part: str) -> np.ndarray:
        """Box size (3,) [m] of ``part``."""
        if part not in self.sizes:
            raise ConfigError("part", f"unknown body part {part!r}; valid: {', '.join(PART_NAMES)}")
        return self.sizes[part]

    def neutral_keypoints(self, T_wh: Any = None) -> np.ndarray:
        """Standing pose, arms hanging, as (K,3) world keypoints [m].

        In the human frame h (origin on the floor between the feet, x forward, y left,
        z up): pelvis at ``0.530 H``, neck one torso length above, head one head length
        above the neck, shoulders at the neck's height at ``+-torso width / 2``, then
        elbow, wrist and hand tip straight below at the boxes' lengths. ``T_wh`` (4,4)
        places h in the world (default identity).
        """
        T = np.eye(4) if T_wh is None else as_pose(T_wh, "T_wh")
        s = self.sizes
        kp = np.zeros((N_KEYPOINTS, 3))
        pelvis = np.array([0.0, 0.0, HIP_HEIGHT_RATIO * self.stature_m])
        neck = pelvis + _vec(0.0, 0.0, s["torso"][2])
        kp[KEYPOINT_INDEX["pelvis"]] = pelvis
        kp[KEYPOINT_INDEX["neck"]] = neck
        kp[KEYPOINT_INDEX["head"]] = neck + _vec(0.0, 0.0, s["head"][2])
        for side, sign in (("left", 1.0), ("right", -1.0)):
            sh = neck + _vec(0.0, sign * 0.5 * s["torso"][1], 0.0)
            el = sh - [0.0, 0.0, s[f"upper_arm_{side}"][2]]
            wr = el - [0.0, 0.0, s[f"forearm_{side}"][2]]
            kp[KEYPOINT_INDEX[f"shoulder_{side}"]] = sh
            kp[KEYPOINT_INDEX[f"elbow_{side}"]] = el
            kp[KEYPOINT_INDEX[f"wrist_{side}"]] = wr
            kp[KEYPOINT_INDEX[f"hand_{side}"]] = wr - [0.0, 0.0, s[f"hand_{side}"][2]]
        return kp @ T[:3, :3].T + T[:3, 3]

    def torso_rotation(self, keypoints: np.ndarray) -> tuple[np.ndarray, bool]:
        """Torso reference rotation ``R_t`` (3,3) (columns x_t, y_t, z_t) and whether it is
        well defined, from (K,3) keypoints (module docstring)."""
        kp = np.asarray(keypoints, dtype=float)
        z = kp[KEYPOINT_INDEX["neck"]] - kp[KEYPOINT_INDEX["pelvis"]]
        y = kp[KEYPOINT_INDEX["shoulder_left"]] - kp[KEYPOINT_INDEX["shoulder_right"]]
        nz = np.linalg.norm(z)
        if not (np.isfinite(nz) and nz > 1e-3 and np.all(np.isfinite(y))):
            return np.eye(3), False
        z = z / nz
        y = y - (y @ z) * z
        ny = np.linalg.norm(y)
        if ny < 1e-3:
            return np.eye(3), False
        y = y / ny
        x = np.array(
            [y[1] * z[2] - y[2] * z[1], y[2] * z[0] - y[0] * z[2], y[0] * z[1] - y[1] * z[0]]
        )
        return np.column_stack([x, y, z]), True

    def box_poses(self, keypoints: np.ndarray) -> BoxPoses:
        """World poses of the eight boxes from (K,3) keypoints [m] (module docstring).

        Degenerate or non-finite parts get ``ok`` False and an identity rotation; their
        origin is the midpoint, with non-finite coordinates replaced by 0. One compiled pass
        (:func:`_frame_rows_loops`; :meth:`box_poses_numpy` is the numpy reference, used
        without numba).
        """
        kp = np.asarray(keypoints, dtype=float)
        if kp.shape != (N_KEYPOINTS, 3):
            raise ConfigError("keypoints", f"must have shape ({N_KEYPOINTS}, 3), got {kp.shape}")
        if _box_kernel is None:
            return self.box_poses_numpy(kp)
        T, ok = _box_kernel(np.ascontiguousarray(kp)[None], _IDX, _GEO)
        return BoxPoses(T[0], ok[0])

    def box_poses_batch(self, keypoints: np.ndarray) -> BoxPoses:
        """:meth:`box_poses` of F frames at once: (F,K,3) -> ``T`` (F,8,4,4), ``ok`` (F,8)."""
        kp = np.asarray(keypoints, dtype=float)
        if kp.ndim != 3 or kp.shape[1:] != (N_KEYPOINTS, 3):
            raise ConfigError(
                "keypoints", f"must have shape (F, {N_KEYPOINTS}, 3), got {kp.shape}"
            )
        if _box_kernel is None:
            out = [self.box_poses_numpy(k) for k in kp]
            return BoxPoses(np.stack([o.T for o in out]), np.stack([o.ok for o in out]))
        return BoxPoses(*_box_kernel(np.ascontiguousarray(kp), _IDX, _GEO))

    def box_poses_numpy(self, keypoints: np.ndarray) -> BoxPoses:
        """:meth:`box_poses` in vectorised numpy (the reference of the numba kernel)."""
        kp = np.asarray(keypoints, dtype=float)
        if kp.shape != (N_KEYPOINTS, 3):
            raise ConfigError("keypoints", f"must have shape ({N_KEYPOINTS}, 3), got {kp.shape}")
        R_t, torso_ok = self.torso_rotation(kp)
        a, b = kp[_PROX], kp[_DIST]
        mid = 0.5 * (a + b)
        bone = b - a
        with np.errstate(invalid="ignore"):
            n = np.linalg.norm(bone, axis=1)
            ok = np.isfinite(n) & (n > 1e-3) & torso_ok
        d = np.where(ok[:, None], bone / np.where(ok, n, 1.0)[:, None], _D0) @ R_t  # R_t^T u
        T = np.tile(np.eye(4), (len(PARTS), 1, 1))
        R = R_t @ shortest_arcs(_D0, d) @ _R0
        T[:, :3, :3] = np.where(ok[:, None, None], R, np.eye(3))
        T[:, :3, 3] = np.where(np.isfinite(mid), mid, 0.0)
        return BoxPoses(T, ok)

    def box_angular_velocities(self, keypoints: np.ndarray, velocities: np.ndarray) -> np.ndarray:
        """Exact world angular velocities (8,3) [rad/s] of the boxes of :meth:`box_poses`
        for keypoints (K,3) [m] moving at ``velocities`` (K,3) [m/s].

        Differentiates ``R = R_t A(d0 -> d) R0`` (module docstring), ``d = R_t^T u``:
        ``dR = dR_t A R0 + R_t dA R0`` with the derivatives of the normalisations
        (``d(v/|v|) = (dv - e (e . dv)) / |v|``), of ``x_t = y_t x z_t`` and of the shortest
        arc ``A = I + K + K^2 / (1 + c)``; ``omega = vee(dR R^T)``. Zero for parts that are not
        ``ok`` (and on the antiparallel branch of the arc, whose rotation is constant).
        """
        kp = np.asarray(keypoints, dtype=float)
        kv = np.asarray(velocities, dtype=float)
        for name, a in (("keypoints", kp), ("velocities", kv)):
            if a.shape != (N_KEYPOINTS, 3):
                raise ConfigError(name, f"must have shape ({N_KEYPOINTS}, 3), got {a.shape}")
        if _box_kernel is None:
            return _box_rates_py(kp, kv, _PROX, _DIST, _D0, _R0, _TORSO)
        n = len(PARTS)
        T, V, ok = np.empty((n, 4, 4)), np.empty((2, n, 3)), np.empty(n, dtype=bool)
        kpv = np.stack([kp, kv])
        _frame_rows(kpv[0], kpv[1], _IDX, _GEO, T, V[0], V[1], ok, True, np.empty((9, 3, 3)))
        return V[1]

    def fill_box_rows(self, kpv, Tb, Vb, okb, i, rates) -> None:
        """Box poses (and with ``rates`` the twists) of the keypoints ``kpv[0]`` (K,3) [m]
        moving at ``kpv[1]`` (K,3) [m/s], written into row ``i`` of the blocks ``Tb``
        (R,8,4,4) (poses of :meth:`box_poses`), ``okb`` (R,8) (its ``ok``) and ``Vb``
        (R,2,8,3): ``Vb[i, 0]`` the box origins' velocities [m/s] (mean of each bone's two
        keypoint velocities), ``Vb[i, 1]`` the angular velocities [rad/s] of
        :meth:`box_angular_velocities`; without ``rates`` ``Vb`` is left alone. One
        compiled call (:func:`box_rows`), the numpy references without numba. No checks:
        the per-tick path of the human source (float64 C-order arrays)."""
        if _box_rows is not None:
            _box_rows(kpv, _IDX, _GEO, Tb, Vb, okb, i, rates)
            return
        kp, kv = kpv[0], kpv[1]
        bp = self.box_poses_numpy(kp)
        Tb[i], okb[i] = bp.T, bp.ok
        if rates:
            Vb[i, 0] = 0.5 * (kv[_PROX] + kv[_DIST])
            Vb[i, 1] = _box_rates_py(kp, kv, _PROX, _DIST, _D0, _R0, _TORSO)

    @classmethod
    def from_config(cls, cfg: Mapping[str, Any] | None, path: str) -> HumanBody:
        """From ``{stature_m: 1.75, sizes: {part: [x, y, z] m}}`` (both optional)."""
        cfg = check_keys(cfg if cfg is not None else {}, path, ("stature_m", "sizes"))
        sizes = cfg.get("sizes", {})
        if not isinstance(sizes, Mapping):
            raise ConfigError(
                join(path, "sizes"), f"must be a mapping part -> [x, y, z], got {sizes!r}"
            )
        try:
            return cls(cfg.get("stature_m", 1.75), sizes)
        except ConfigError as exc:
            raise rewrap(exc, path) from None


def _vec(x: float, y: float, z: float) -> np.ndarray:
    return np.array([x, y, z], dtype=float)


def shortest_arc(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Rotation (3,3) of least angle taking unit vector ``a`` onto unit vector ``b``.

    ``R = I + [k]x + [k]x^2 / (1 + c)`` with ``k = a x b``, ``c = a . b``; for ``b = -a``
    (c = -1) the rotation by pi about the unit axis orthogonal to ``a`` closest to x.
    """
    k = np.cross(a, b)
    c = float(a @ b)
    if c > -1.0 + 1e-9:
        K = np.array([[0.0, -k[2], k[1]], [k[2], 0.0, -k[0]], [-k[1], k[0], 0.0]])
        return np.eye(3) + K + (K @ K) / (1.0 + c)
    ex = np.array([1.0, 0.0, 0.0])
    axis = ex - (ex @ a) * a
    if np.linalg.norm(axis) < 1e-6:
        ey = np.array([0.0, 1.0, 0.0])
        axis = ey - (ey @ a) * a
    axis /= np.linalg.norm(axis)
    return 2.0 * np.outer(axis, axis) - np.eye(3)


def shortest_arcs(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Batched :func:`shortest_arc`: unit vectors ``a``, ``b`` (N,3) -> rotations (N,3,3)."""
    k = np.stack(
        [
            a[:, 1] * b[:, 2] - a[:, 2] * b[:, 1],
            a[:, 2] * b[:, 0] - a[:, 0] * b[:, 2],
            a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0],
        ],
        axis=1,
    )
    c = np.sum(a * b, axis=1)
    K = np.zeros((len(a), 3, 3))
    K[:, 0, 1], K[:, 0, 2], K[:, 1, 2] = -k[:, 2], k[:, 1], -k[:, 0]
    K[:, 1, 0], K[:, 2, 0], K[:, 2, 1] = k[:, 2], -k[:, 1], k[:, 0]
    regular = c > -1.0 + 1e-9
    denom = np.where(regular, 1.0 + c, 1.0)
    R = np.eye(3) + K + (K @ K) / denom[:, None, None]
    for i in np.flatnonzero(~regular):
        R[i] = shortest_arc(a[i], b[i])
    return R


#: keypoint rows of the torso reference: pelvis, neck, shoulder_left, shoulder_right
_TORSO = np.array(
    [KEYPOINT_INDEX[k] for k in ("pelvis", "neck", "shoulder_left", "shoulder_right")],
    dtype=np.int64,
)
#: the constant tables of the compiled kernel: keypoint rows ``prox`` (8), ``dist`` (8) and
#: :data:`_TORSO` (4) in one int64 array; per part ``R0`` (rows 0-2) and ``d0`` (row 3) in
#: one (8,4,3) float array.
_IDX = np.concatenate([_PROX, _DIST, _TORSO]).astype(np.int64)
_GEO = np.ascontiguousarray(np.concatenate([_R0, _D0[:, None, :]], axis=1), dtype=float)


def _mm3(A, B, out):
    """``out[:3, :3] = A @ B`` for (3,3) A, B (sums in index order, as the references)."""
    for i in range(3):
        for j in range(3):
            out[i, j] = A[i, 0] * B[0, j] + A[i, 1] * B[1, j] + A[i, 2] * B[2, j]


def _skew_into(k0, k1, k2, K):
    """``K = [k]x`` (3,3)."""
    K[0, 0] = 0.0
    K[0, 1] = -k2
    K[0, 2] = k1
    K[1, 0] = k2
    K[1, 1] = 0.0
    K[1, 2] = -k0
    K[2, 0] = -k1
    K[2, 1] = k0
    K[2, 2] = 0.0


def _frame_rows_loops(kp, kv, idx, geo, T, V, W, ok, rates, M):
    """Box poses and, if ``rates``, box twists of one keypoint frame, written into outputs.

    ``kp`` (K,3) [m] keypoints and ``kv`` (K,3) [m/s] their velocities (read only if
    ``rates``); ``idx``, ``geo``: :data:`_IDX`, :data:`_GEO`; ``M`` (9,3,3) scratch. Writes,
    for every part p, ``T[p]`` (4,4) and ``ok[p]`` as :meth:`HumanBody.box_poses`, and with
    ``rates`` ``V[p]`` (3,) [m/s], the mean of the bone's two keypoint velocities, and
    ``W[p]`` (3,) [rad/s], the exact angular velocity of
    :meth:`HumanBody.box_angular_velocities` (zero where not ``ok``). Scalar code with the
    operations of the references (:meth:`HumanBody.box_poses_numpy`,
    :func:`_box_rates_py`) in their order; no allocations. Compiled by numba.
    """
    B = ok.shape[0]
    pel, nec, shl, shr = idx[2 * B], idx[2 * B + 1], idx[2 * B + 2], idx[2 * B + 3]
    Rt, dRt, A, dA, K, dK, RA, X, Y = M[0], M[1], M[2], M[3], M[4], M[5], M[6], M[7], M[8]
    # ---- torso reference R_t = [x y z] (module docstring) and, with rates, dR_t
    zt0 = kp[nec, 0] - kp[pel, 0]
    zt1 = kp[nec, 1] - kp[pel, 1]
    zt2 = kp[nec, 2] - kp[pel, 2]
    yt0 = kp[shl, 0] - kp[shr, 0]
    yt1 = kp[shl, 1] - kp[shr, 1]
    yt2 = kp[shl, 2] - kp[shr, 2]
    nz = math.sqrt(zt0 * zt0 + zt1 * zt1 + zt2 * zt2)
    torso_ok = (math.isfinite(nz) and nz > 1e-3 and math.isfinite(yt0) and math.isfinite(yt1)
                and math.isfinite(yt2))  # fmt: skip
    ny = 1.0
    z0 = z1 = z2 = y0 = y1 = y2 = 0.0
    if torso_ok:
        z0 = zt0 / nz
        z1 = zt1 / nz
        z2 = zt2 / nz
        yz = yt0 * z0 + yt1 * z1 + yt2 * z2
        w0 = yt0 - yz * z0
        w1 = yt1 - yz * z1
        w2 = yt2 - yz * z2
        ny = math.sqrt(w0 * w0 + w1 * w1 + w2 * w2)
        if ny < 1e-3:
            torso_ok = False
        else:
            y0 = w0 / ny
            y1 = w1 / ny
            y2 = w2 / ny
            Rt[0, 0] = y1 * z2 - y2 * z1
            Rt[1, 0] = y2 * z0 - y0 * z2
            Rt[2, 0] = y0 * z1 - y1 * z0
            Rt[0, 1], Rt[1, 1], Rt[2, 1] = y0, y1, y2
            Rt[0, 2], Rt[1, 2], Rt[2, 2] = z0, z1, z2
    if rates and torso_ok:
        zd0 = kv[nec, 0] - kv[pel, 0]
        zd1 = kv[nec, 1] - kv[pel, 1]
        zd2 = kv[nec, 2] - kv[pel, 2]
        yd0 = kv[shl, 0] - kv[shr, 0]
        yd1 = kv[shl, 1] - kv[shr, 1]
        yd2 = kv[shl, 2] - kv[shr, 2]
        zzd = z0 * zd0 + z1 * zd1 + z2 * zd2
        dz0 = (zd0 - z0 * zzd) / nz
        dz1 = (zd1 - z1 * zzd) / nz
        dz2 = (zd2 - z2 * zzd) / nz
        yz = yt0 * z0 + yt1 * z1 + yt2 * z2
        q = (yd0 * z0 + yd1 * z1 + yd2 * z2) + (yt0 * dz0 + yt1 * dz1 + yt2 * dz2)
        e0 = yd0 - q * z0 - yz * dz0
        e1 = yd1 - q * z1 - yz * dz1
        e2 = yd2 - q * z2 - yz * dz2
        ye = y0 * e0 + y1 * e1 + y2 * e2
        dy0 = (e0 - y0 * ye) / ny
        dy1 = (e1 - y1 * ye) / ny
        dy2 = (e2 - y2 * ye) / ny
        dRt[0, 0] = (dy1 * z2 - dy2 * z1) + (y1 * dz2 - y2 * dz1)
        dRt[1, 0] = (dy2 * z0 - dy0 * z2) + (y2 * dz0 - y0 * dz2)
        dRt[2, 0] = (dy0 * z1 - dy1 * z0) + (y0 * dz1 - y1 * dz0)
        dRt[0, 1], dRt[1, 1], dRt[2, 1] = dy0, dy1, dy2
        dRt[0, 2], dRt[1, 2], dRt[2, 2] = dz0, dz1, dz2
    # ---- the eight boxes
    for p in range(B):
        ia, ib = idx[p], idx[B + p]
        Tp = T[p]
        for r in range(3):
            m = 0.5 * (kp[ia, r] + kp[ib, r])
            Tp[r, 3] = m if math.isfinite(m) else 0.0
            Tp[3, r] = 0.0
        Tp[3, 3] = 1.0
        b0 = kp[ib, 0] - kp[ia, 0]
        b1 = kp[ib, 1] - kp[ia, 1]
        b2 = kp[ib, 2] - kp[ia, 2]
        n = math.sqrt(b0 * b0 + b1 * b1 + b2 * b2)
        okp = torso_ok and math.isfinite(n) and n > 1e-3
        ok[p] = okp
        if rates:
            for r in range(3):
                V[p, r] = 0.5 * (kv[ia, r] + kv[ib, r])
                W[p, r] = 0.0
        if not okp:
            for r in range(3):
                for c in range(3):
                    Tp[r, c] = 1.0 if r == c else 0.0
            continue
        u0 = b0 / n
        u1 = b1 / n
        u2 = b2 / n
        d0 = u0 * Rt[0, 0] + u1 * Rt[1, 0] + u2 * Rt[2, 0]  # d = R_t^T u
        d1 = u0 * Rt[0, 1] + u1 * Rt[1, 1] + u2 * Rt[2, 1]
        d2 = u0 * Rt[0, 2] + u1 * Rt[1, 2] + u2 * Rt[2, 2]
        a0, a1, a2 = geo[p, 3, 0], geo[p, 3, 1], geo[p, 3, 2]  # d0 of the part
        c = a0 * d0 + a1 * d1 + a2 * d2
        regular = c > -1.0 + 1e-9
        den = 1.0 + c
        if regular:  # shortest arc A = I + K + K^2 / (1 + c), K = [a x d]x
            _skew_into(a1 * d2 - a2 * d1, a2 * d0 - a0 * d2, a0 * d1 - a1 * d0, K)
            _mm3(K, K, X)  # K^2
            for i in range(3):
                for j in range(3):
                    A[i, j] = ((1.0 if i == j else 0.0) + K[i, j]) + X[i, j] / den
        else:  # antiparallel: rotation by pi about the axis orthogonal to a closest to x
            w0, w1, w2 = 1.0 - a0 * a0, 0.0 - a0 * a1, 0.0 - a0 * a2
            if math.sqrt(w0 * w0 + w1 * w1 + w2 * w2) < 1e-6:
                w0, w1, w2 = 0.0 - a1 * a0, 1.0 - a1 * a1, 0.0 - a1 * a2
            nw = math.sqrt(w0 * w0 + w1 * w1 + w2 * w2)
            w0, w1, w2 = w0 / nw, w1 / nw, w2 / nw
            A[0, 0], A[0, 1], A[0, 2] = 2.0 * w0 * w0 - 1.0, 2.0 * w0 * w1, 2.0 * w0 * w2
            A[1, 0], A[1, 1], A[1, 2] = 2.0 * w1 * w0, 2.0 * w1 * w1 - 1.0, 2.0 * w1 * w2
            A[2, 0], A[2, 1], A[2, 2] = 2.0 * w2 * w0, 2.0 * w2 * w1, 2.0 * w2 * w2 - 1.0
        R0 = geo[p]
        _mm3(Rt, A, RA)
        _mm3(RA, R0, Tp)  # R = R_t A R0
        if not rates:
            continue
        # ---- omega = vee(dR R^T), dR = (dR_t A + R_t dA) R0
        g0 = kv[ib, 0] - kv[ia, 0]
        g1 = kv[ib, 1] - kv[ia, 1]
        g2 = kv[ib, 2] - kv[ia, 2]
        ug = u0 * g0 + u1 * g1 + u2 * g2
        du0 = (g0 - u0 * ug) / n
        du1 = (g1 - u1 * ug) / n
        du2 = (g2 - u2 * ug) / n
        # dd = dR_t^T u + R_t^T du
        e0 = (u0 * dRt[0, 0] + u1 * dRt[1, 0] + u2 * dRt[2, 0]) + (
            du0 * Rt[0, 0] + du1 * Rt[1, 0] + du2 * Rt[2, 0])
        e1 = (u0 * dRt[0, 1] + u1 * dRt[1, 1] + u2 * dRt[2, 1]) + (
            du0 * Rt[0, 1] + du1 * Rt[1, 1] + du2 * Rt[2, 1])
        e2 = (u0 * dRt[0, 2] + u1 * dRt[1, 2] + u2 * dRt[2, 2]) + (
            du0 * Rt[0, 2] + du1 * Rt[1, 2] + du2 * Rt[2, 2])
        if regular:
            _skew_into(a1 * e2 - a2 * e1, a2 * e0 - a0 * e2, a0 * e1 - a1 * e0, dK)
            dc = a0 * e0 + a1 * e1 + a2 * e2
            _mm3(dK, K, Y)
            _mm3(K, dK, RA)  # RA is free again: R_t A is in Tp @ R0^T, recomputed below
            f = dc / (den * den)
            for i in range(3):
                for j in range(3):
                    dA[i, j] = (dK[i, j] + (Y[i, j] + RA[i, j]) / den) - X[i, j] * f
        else:
            for i in range(3):
                for j in range(3):
                    dA[i, j] = 0.0
        _mm3(dRt, A, X)
        _mm3(Rt, dA, Y)
        for i in range(3):
            for j in range(3):
                X[i, j] = X[i, j] + Y[i, j]
        _mm3(X, R0, Y)  # dR
        # W = dR R^T with R = Tp[:3, :3]
        w10 = Y[1, 0] * Tp[0, 0] + Y[1, 1] * Tp[0, 1] + Y[1, 2] * Tp[0, 2]
        w01 = Y[0, 0] * Tp[1, 0] + Y[0, 1] * Tp[1, 1] + Y[0, 2] * Tp[1, 2]
        w20 = Y[2, 0] * Tp[0, 0] + Y[2, 1] * Tp[0, 1] + Y[2, 2] * Tp[0, 2]
        w02 = Y[0, 0] * Tp[2, 0] + Y[0, 1] * Tp[2, 1] + Y[0, 2] * Tp[2, 2]
        w21 = Y[2, 0] * Tp[1, 0] + Y[2, 1] * Tp[1, 1] + Y[2, 2] * Tp[1, 2]
        w12 = Y[1, 0] * Tp[2, 0] + Y[1, 1] * Tp[2, 1] + Y[1, 2] * Tp[2, 2]
        W[p, 0] = 0.5 * (w21 - w12)
        W[p, 1] = 0.5 * (w02 - w20)
        W[p, 2] = 0.5 * (w10 - w01)


def box_rows(kpv, idx, geo, Tb, Vb, okb, i, rates):
    """:func:`_frame_rows_loops` of the frame ``kpv`` (2,K,3) (positions, velocities) into row
    ``i`` of the blocks ``Tb`` (R,8,4,4), ``Vb`` (R,2,8,3) (``v_o``, ``omega``), ``okb``
    (R,8): the per-tick call of :class:`HumanSource`. Compiled by numba."""
    M = np.empty((9, 3, 3))
    _frame_rows(kpv[0], kpv[1], idx, geo, Tb[i], Vb[i, 0], Vb[i, 1], okb[i], rates, M)


def box_frames(kp, idx, geo):
    """Box poses of F frames ``kp`` (F,K,3) -> ``T`` (F,8,4,4), ``ok`` (F,8) (poses of
    :func:`_frame_rows_loops`). Compiled by numba."""
    F, B = kp.shape[0], idx.shape[0] // 2 - 2
    T = np.empty((F, B, 4, 4))
    ok = np.empty((F, B), dtype=np.bool_)
    M = np.empty((9, 3, 3))
    V = np.empty((B, 3))
    for f in range(F):
        _frame_rows(kp[f], kp[f], idx, geo, T[f], V, V, ok[f], False, M)
    return T, ok


if enabled():
    _mm3 = njit(_mm3, inline="always")
    _skew_into = njit(_skew_into, inline="always")
    _frame_rows = njit(_frame_rows_loops)
    _box_rows = njit(box_rows)
    _box_kernel = njit(box_frames)
else:  # KSSF_QP_NO_NUMBA=1: the numpy references serve (HumanBody.box_poses_numpy, ...)
    _frame_rows = _frame_rows_loops
    _box_rows = _box_kernel = None

def _cross3(a, b):
    return np.array(
        [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]
    )


def _skew3(k):
    return np.array([[0.0, -k[2], k[1]], [k[2], 0.0, -k[0]], [-k[1], k[0], 0.0]])


def _mm(A, B):
    """A @ B for (3,3) matrices (explicit loops)."""
    C = np.empty((3, 3))
    for i in range(3):
        for j in range(3):
            C[i, j] = A[i, 0] * B[0, j] + A[i, 1] * B[1, j] + A[i, 2] * B[2, j]
    return C


def _mtv(A, v):
    """A^T v for a (3,3) matrix and a (3,) vector."""
    return np.array(
        [
            A[0, 0] * v[0] + A[1, 0] * v[1] + A[2, 0] * v[2],
            A[0, 1] * v[0] + A[1, 1] * v[1] + A[2, 1] * v[2],
            A[0, 2] * v[0] + A[1, 2] * v[1] + A[2, 2] * v[2],
        ]
    )


def _box_rates_py(kp, kv, prox, dist, D0, R0, torso):
    """Angular velocities (B,3) of the boxes (HumanBody.box_angular_velocities): the
    reference of the compiled :func:`_frame_rows_loops`, used without numba."""
    B = prox.shape[0]
    out = np.zeros((B, 3))
    zt = kp[torso[1]] - kp[torso[0]]
    zd = kv[torso[1]] - kv[torso[0]]
    yt = kp[torso[2]] - kp[torso[3]]
    yd = kv[torso[2]] - kv[torso[3]]
    nz = np.sqrt(zt @ zt)
    if not (np.isfinite(nz) and nz > 1e-3 and np.all(np.isfinite(yt))):
        return out
    z = zt / nz
    dz = (zd - z * (z @ zd)) / nz
    yz = yt @ z
    y1 = yt - yz * z
    dy1 = yd - ((yd @ z) + (yt @ dz)) * z - yz * dz
    ny = np.sqrt(y1 @ y1)
    if ny < 1e-3:
        return out
    y = y1 / ny
    dy = (dy1 - y * (y @ dy1)) / ny
    x = _cross3(y, z)
    dx = _cross3(dy, z) + _cross3(y, dz)
    R_t = np.empty((3, 3))
    dR_t = np.empty((3, 3))
    for i in range(3):
        R_t[i, 0], R_t[i, 1], R_t[i, 2] = x[i], y[i], z[i]
        dR_t[i, 0], dR_t[i, 1], dR_t[i, 2] = dx[i], dy[i], dz[i]
    for p in range(B):
        bone = kp[dist[p]] - kp[prox[p]]
        dbone = kv[dist[p]] - kv[prox[p]]
        n = np.sqrt(bone @ bone)
        if not (np.isfinite(n) and n > 1e-3):
            continue
        u = bone / n
        du = (dbone - u * (u @ dbone)) / n
        d = _mtv(R_t, u)
        dd = _mtv(dR_t, u) + _mtv(R_t, du)
        a = D0[p]
        c = a @ d
        if not c > -1.0 + 1e-9:
            # antiparallel branch: A depends on d0 only, so dA = 0
            ex = np.array([1.0, 0.0, 0.0])
            axis = ex - a[0] * a
            if np.sqrt(axis @ axis) < 1e-6:
                axis = np.array([0.0, 1.0, 0.0]) - a[1] * a
            axis = axis / np.sqrt(axis @ axis)
            A = 2.0 * np.outer(axis, axis) - np.eye(3)
            dA = np.zeros((3, 3))
        else:
            K = _skew3(_cross3(a, d))
            dK = _skew3(_cross3(a, dd))
            dc = a @ dd
            den = 1.0 + c
            KK = _mm(K, K)
            A = np.eye(3) + K + KK / den
            dA = dK + (_mm(dK, K) + _mm(K, dK)) / den - KK * (dc / (den * den))
        R = _mm(_mm(R_t, A), R0[p])
        dR = _mm(_mm(dR_t, A) + _mm(R_t, dA), R0[p])
        W = _mm(dR, R.T)
        out[p, 0] = 0.5 * (W[2, 1] - W[1, 2])
        out[p, 1] = 0.5 * (W[0, 2] - W[2, 0])
        out[p, 2] = 0.5 * (W[1, 0] - W[0, 1])
    return out
