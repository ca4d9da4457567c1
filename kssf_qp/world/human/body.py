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

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, NamedTuple

import numpy as np

from kssf_qp.config_reader import join, rewrap
from kssf_qp.errors import ConfigError
from kssf_qp.world._checks import as_float, as_pose, as_vec3, check_keys, readonly
from kssf_qp.world.human._body_kernels import (
    box_frames_kernel,
    box_rates_py,
    box_rows_kernel,
    frame_rows,
)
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
        (:func:`~kssf_qp.world.human._body_kernels.frame_rows_loops`;
        :meth:`box_poses_numpy` is the numpy reference, used without numba).
        """
        kp = np.asarray(keypoints, dtype=float)
        if kp.shape != (N_KEYPOINTS, 3):
            raise ConfigError("keypoints", f"must have shape ({N_KEYPOINTS}, 3), got {kp.shape}")
        if box_frames_kernel is None:
            return self.box_poses_numpy(kp)
        T, ok = box_frames_kernel(np.ascontiguousarray(kp)[None], _IDX, _GEO)
        return BoxPoses(T[0], ok[0])

    def box_poses_batch(self, keypoints: np.ndarray) -> BoxPoses:
        """:meth:`box_poses` of F frames at once: (F,K,3) -> ``T`` (F,8,4,4), ``ok`` (F,8)."""
        kp = np.asarray(keypoints, dtype=float)
        if kp.ndim != 3 or kp.shape[1:] != (N_KEYPOINTS, 3):
            raise ConfigError(
                "keypoints", f"must have shape (F, {N_KEYPOINTS}, 3), got {kp.shape}"
            )
        if box_frames_kernel is None:
            out = [self.box_poses_numpy(k) for k in kp]
            return BoxPoses(np.stack([o.T for o in out]), np.stack([o.ok for o in out]))
        return BoxPoses(*box_frames_kernel(np.ascontiguousarray(kp), _IDX, _GEO))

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
        if box_frames_kernel is None:
            return box_rates_py(kp, kv, _PROX, _DIST, _D0, _R0, _TORSO)
        n = len(PARTS)
        T, V, ok = np.empty((n, 4, 4)), np.empty((2, n, 3)), np.empty(n, dtype=bool)
        kpv = np.stack([kp, kv])
        frame_rows(kpv[0], kpv[1], _IDX, _GEO, T, V[0], V[1], ok, True, np.empty((9, 3, 3)))
        return V[1]

    def fill_box_rows(self, kpv, Tb, Vb, okb, i, rates) -> None:
        """Box poses (and with ``rates`` the twists) of the keypoints ``kpv[0]`` (K,3) [m]
        moving at ``kpv[1]`` (K,3) [m/s], written into row ``i`` of the blocks ``Tb``
        (R,8,4,4) (poses of :meth:`box_poses`), ``okb`` (R,8) (its ``ok``) and ``Vb``
        (R,2,8,3): ``Vb[i, 0]`` the box origins' velocities [m/s] (mean of each bone's two
        keypoint velocities), ``Vb[i, 1]`` the angular velocities [rad/s] of
        :meth:`box_angular_velocities`; without ``rates`` ``Vb`` is left alone. One
        compiled call (:func:`~kssf_qp.world.human._body_kernels.box_rows`), the numpy
        references without numba. No checks: the per-tick path of the human source
        (float64 C-order arrays)."""
        if box_rows_kernel is not None:
            box_rows_kernel(kpv, _IDX, _GEO, Tb, Vb, okb, i, rates)
            return
        kp, kv = kpv[0], kpv[1]
        bp = self.box_poses_numpy(kp)
        Tb[i], okb[i] = bp.T, bp.ok
        if rates:
            Vb[i, 0] = 0.5 * (kv[_PROX] + kv[_DIST])
            Vb[i, 1] = box_rates_py(kp, kv, _PROX, _DIST, _D0, _R0, _TORSO)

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
