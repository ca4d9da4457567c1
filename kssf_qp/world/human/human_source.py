"""The human as eight box danger sources (fig. 15), fed by a tracker as a controller sees it.

:class:`HumanSource` owns the true keypoint motion, the body (box sizes and the
keypoint -> box-frame rule of :mod:`~kssf_qp.world.human.body`), one ``SafetyField.box``
per part (built once) and the tracker. :attr:`HumanSource.sources` gives one
:class:`~kssf_qp.world.source.Source` per box, named ``"<name>.<part>"`` (e.g.
``"human.forearm_right"``), kind ``"human"``.

What the controller gets (``state(t)``), with a tracker:

* ``T_wl``: the box pose from the newest valid tracked frame (held while the tracker
  reading is valid, see :mod:`~kssf_qp.world.human.tracker` for the exact semantics);
* ``v_o`` [m/s], ``omega`` [rad/s]: backward finite differences of the box poses of the two
  newest valid tracked frames, over their capture-time difference Dt:
  ``v_o = (p_k - p_j) / Dt``, ``omega = log(R_k R_j^T) / Dt`` (world frame); zero when
  there is only one valid frame;
* ``valid``: the tracker reading's validity, and False for a box whose keypoints are
  degenerate. When there is no valid frame at all (before the first frame arrives, or
  after ``history_s`` of dropout) the pose is the configured initial one (the motion at
  t = 0) with zero twist and ``valid`` False; poses are never NaN.

With ``tracker=None`` (ideal tracking) the state is the ground truth: box poses from the
true keypoints at t, ``v_o`` exact (mean of the two keypoint velocities), ``omega`` exact
(the time derivative of the box-frame rule along the true keypoint velocities,
:meth:`~kssf_qp.world.human.body.HumanBody.box_angular_velocities`).

The ground truth for coal distances and viz is :meth:`HumanSource.true_boxes` (and each
part source's ``true_pose``). The default ``kinetic`` is False: the paper uses only the
static field (eq. 7) for the tracked human "due to the inaccuracy in human velocity
estimation" (sec. 4.3).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np

from kssf_qp.config_reader import boolean, join, rewrap
from kssf_qp.errors import ConfigError
from kssf_qp.field import SafetyField
from kssf_qp.world._checks import (
    WEIGHTINGS,
    as_float,
    as_str,
    as_vec3,
    check_keys,
    pose_from_config,
    readonly,
)
from kssf_qp.world.human.body import PART_NAMES, PARTS, BoxPoses, HumanBody
from kssf_qp.world.human.keypoint_motion import (
    KeypointMotion,
    KeypointRecording,
    KeypointScript,
    fill_motion,
)
from kssf_qp.world.human.skeleton import KEYPOINT_INDEX, N_KEYPOINTS
from kssf_qp.world.human.tracker import Tracker, TrackerSettings
from kssf_qp.world.rotation import log_so3
from kssf_qp.world.source import BoxGeometry, SourceState, state_factory

_PROX = np.array([KEYPOINT_INDEX[p.proximal] for p in PARTS], dtype=np.int64)
_DIST = np.array([KEYPOINT_INDEX[p.distal] for p in PARTS], dtype=np.int64)
_ZERO3 = readonly(np.zeros(3))
_isfinite = math.isfinite
_tuple_new = tuple.__new__  # TrueBox((name, T, size)) without the NamedTuple __new__ call
HUMAN_KEYS = ("type", "name", "body", "placement", "motion", "tracker", "kinetic")
HUMAN_MOTION_KEYS = {
    "static": (),
    "script": ("keypoints", "translation", "accel_fraction"),
    "csv": ("file", "rate_hz"),
}


class TrueBox(NamedTuple):
    """Ground-truth box of a human part: ``name`` (e.g. "human.torso"), world pose ``T_wl``
    (4,4), edge lengths ``size`` (3,) [m]."""

    name: str
    T_wl: np.ndarray
    size: np.ndarray


class HumanSource:
    """The human: true keypoint ``motion``, ``body``, fields of ``gamma`` [m^2/s] and
    ``weighting``, ``kinetic`` flag, ``tracker`` settings (None: ideal tracking)."""

    _GT_ROWS = 32  # instants per ground-truth block

    def __init__(
        self,
        motion: KeypointMotion,
        gamma: float,
        body: HumanBody | None = None,
        name: str = "human",
        weighting: str = "triangle",
        kinetic: bool = False,
        tracker: TrackerSettings | None = TrackerSettings(),  # noqa: B008 (frozen, immutable)
    ):
        if not isinstance(motion, KeypointMotion):
            raise ConfigError("motion", f"must have positions(t) and velocities(t), got {motion!r}")
        self.motion = motion
        self.body = body if body is not None else HumanBody()
        if not isinstance(self.body, HumanBody):
            raise ConfigError("body", f"must be a HumanBody, got {body!r}")
        self.name = as_str(name, "name")
        self.gamma = as_float(gamma, "gamma", positive=True)
        self.weighting = as_str(weighting, "weighting", WEIGHTINGS)
        self.kinetic = boolean(kinetic, "kinetic")
        self.tracker = Tracker(motion, tracker) if tracker is not None else None
        fields: dict[tuple[float, ...], Any] = {}
        self.fields = []
        for part in PART_NAMES:  # left/right parts of equal size share one field
            key = tuple(self.body.size(part))
            if key not in fields:
                fields[key] = SafetyField.box(self.body.size(part), self.gamma, self.weighting)
            self.fields.append(fields[key])
        self.part_names = tuple(f"{self.name}.{p}" for p in PART_NAMES)
        self._sizes = tuple(self.body.size(p) for p in PART_NAMES)
        self._make_state = [
            state_factory(n, "human", f, self.kinetic)
            for n, f in zip(self.part_names, self.fields, strict=True)
        ]
        self.sources = [HumanPartSource(self, i) for i in range(len(PART_NAMES))]
        self._initial = self._readonly_poses(self.body.box_poses(motion.positions(0.0)))
        self._frame_boxes: dict[int, BoxPoses] = {}
        self._cache_t: float | None = None
        self._true_t: float | None = None
        self._true_cache: list[TrueBox] = []
        self._cache_states: list[SourceState] = []
        self._trk_key: tuple | None = None
        self._trk_states: list[SourceState] = []
        # ground truth per instant: keypoints and velocities (2,K,3) of the last t, and
        # blocks of _GT_ROWS instants (poses, v_o/omega, ok) handed out as read-only views;
        # a full block is replaced by a new one, so a row handed out is never written again
        self._kpv = np.empty((2, N_KEYPOINTS, 3))
        self._gt: tuple | None = None  # (t, rates, T rows, ok, v_o rows, omega rows)
        self._gt_row = self._GT_ROWS

    # ---- ground truth -------------------------------------------------------------
    def true_boxes(self, t: float) -> list[TrueBox]:
        """Ground-truth boxes at ``t`` [s] (from the true keypoints), PART_NAMES order
        (cached for the last t asked)."""
        if t.__class__ is not float or not _isfinite(t):
            t = as_float(t, "t")
        if self._true_t == t:
            return self._true_cache
        T = self._ground_truth(t, self.tracker is None)[2]
        self._true_t = t
        self._true_cache = [
            _tuple_new(TrueBox, (n, T_i, size))
            for n, T_i, size in zip(self.part_names, T, self._sizes, strict=True)
        ]
        return self._true_cache

    @staticmethod
    def _readonly_poses(bp: BoxPoses) -> BoxPoses:
        """``bp`` with its pose array (8,4,4) read-only: the states hand out row views."""
        readonly(bp.T)
        return bp

    def _ground_truth(self, t: float, rates: bool) -> tuple:
        """``(t, rates, T, ok, v_o, omega)`` of the true keypoints at ``t``: lists of the
        eight read-only box poses (4,4), ``ok`` flags and, with ``rates``, the eight ``v_o``
        (3,) [m/s] and ``omega`` (3,) [rad/s] (else None). Memoised for the last t (the
        ideal tracker's states and the ground truth of one tick share it); one
        :meth:`HumanBody.fill_box_rows` into the next row of the current block."""
        g = self._gt
        if g is not None and g[0] == t and (g[1] or not rates):
            return g
        i = self._gt_row
        if i == self._GT_ROWS:
            n, i = len(PARTS), 0
            self._Tb = np.zeros((self._GT_ROWS, n, 4, 4))
            self._Vb = np.zeros((self._GT_ROWS, 2, n, 3))
            self._okb = np.zeros((self._GT_ROWS, n), dtype=bool)
            self._Tro, self._Vro = readonly(self._Tb.view()), readonly(self._Vb.view())
        self._gt_row = i + 1
        fill_motion(self.motion, t, self._kpv)
        self.body.fill_box_rows(self._kpv, self._Tb, self._Vb, self._okb, i, rates)
        if rates:
            Vi = self._Vro[i]
            g = (t, True, list(self._Tro[i]), self._okb[i].tolist(), list(Vi[0]), list(Vi[1]))
        else:
            g = (t, False, list(self._Tro[i]), self._okb[i].tolist(), None, None)
        self._gt = g
        return g

    def true_states(self, t: float) -> list[SourceState]:
        """Ground-truth states at ``t`` [s] (the ideal tracker; module docstring): poses from
        the true keypoints, ``v_o`` the mean of the two keypoint velocities and ``omega``
        the exact angular velocity (:meth:`HumanBody.box_angular_velocities`)."""
        if t.__class__ is not float or not _isfinite(t):
            t = as_float(t, "t")
        _, _, T, ok, v_o, omega = self._ground_truth(t, True)
        return [mk(T_i, v_i, w_i, ok_i) for mk, T_i, v_i, w_i, ok_i
                in zip(self._make_state, T, v_o, omega, ok, strict=True)]  # fmt: skip

    def true_keypoints(self, t: float) -> np.ndarray:
        """Ground-truth keypoints (K,3) [m] at ``t`` [s] (for viz)."""
        return self.motion.positions(as_float(t, "t"))

    def tracked_keypoints(self, t: float) -> np.ndarray | None:
        """Keypoints (K,3) [m] of the newest valid tracked frame at ``t`` (None if none;
        the ground truth with ideal tracking)."""
        if self.tracker is None:
            return self.true_keypoints(t)
        rd = self.tracker.read(t)
        return None if rd.latest is None else rd.latest.keypoints

    # ---- what the controller sees ---------------------------------------------------
    def states(self, t: float) -> list[SourceState]:
        """States of the eight boxes at ``t`` [s] as the controller sees them (cached per t)."""
        if t.__class__ is not float or not _isfinite(t):
            t = as_float(t, "t")
        if self._cache_t == t:
            return self._cache_states
        if self.tracker is None:
            states = self.true_states(t)
        else:
            states = self._tracked_states(t)
        self._cache_t, self._cache_states = t, states
        return states

    def _boxes_of_frame(self, k: int) -> BoxPoses:
        if k not in self._frame_boxes:
            if len(self._frame_boxes) > 64:
                self._frame_boxes.clear()
            bp = self.body.box_poses(self.tracker.frame(k).keypoints)
            self._frame_boxes[k] = self._readonly_poses(bp)
        return self._frame_boxes[k]

    def _tracked_states(self, t: float) -> list[SourceState]:
        """States from the tracker reading at ``t``. They depend on t only through the
        reading (newest / previous valid frame, validity), so the states of one reading
        are built once and handed out until it changes (a 30 Hz tracker spans several
        control ticks)."""
        rd = self.tracker.read(t)
        key = (
            None if rd.latest is None else rd.latest.index,
            None if rd.previous is None else rd.previous.index,
            rd.valid,
        )
        if key == self._trk_key:
            return self._trk_states
        makers = self._make_state
        if rd.latest is None:
            T0 = self._initial.T
            out = [mk(T0[i], _ZERO3, _ZERO3, False) for i, mk in enumerate(makers)]
            self._trk_key, self._trk_states = key, out
            return out
        cur = self._boxes_of_frame(rd.latest.index)
        prev = self._boxes_of_frame(rd.previous.index) if rd.previous is not None else None
        n = len(PARTS)
        v_all = w_all = np.zeros((n, 3))
        both = [False] * n
        if prev is not None:
            dt = rd.latest.t_capture - rd.previous.t_capture
            both = (cur.ok & prev.ok).tolist()
            v_all = (cur.T[:, :3, 3] - prev.T[:, :3, 3]) / dt  # (8,3) backward differences
            R_rel = cur.T[:, :3, :3] @ prev.T[:, :3, :3].transpose(0, 2, 1)  # R_k R_j^T
            w_all = np.zeros((n, 3))
            for i in range(n):
                if both[i]:
                    w_all[i] = log_so3(R_rel[i]) / dt
        readonly(v_all)
        readonly(w_all)
        T, ok, valid = cur.T, cur.ok.tolist(), rd.valid
        out = [
            mk(T[i], v_all[i], w_all[i], valid and ok[i]) if both[i]
            else mk(T[i], _ZERO3, _ZERO3, valid and ok[i])
            for i, mk in enumerate(makers)
        ]  # fmt: skip
        self._trk_key, self._trk_states = key, out
        return out

    # ---- YAML -----------------------------------------------------------------------
    @classmethod
    def from_config(
        cls,
        cfg: Mapping[str, Any],
        path: str,
        gamma: float,
        weighting: str = "triangle",
        kinetic: bool = False,
        base_dir: str | Path | None = None,
    ) -> HumanSource:
        """From a YAML mapping::

            type: human                # optional here
            name: human                # source names become "<name>.<part>"
            body: {stature_m: 1.75, sizes: {forearm_right: [0.08, 0.08, 0.26]}}
            placement: {position: [1.2, 0, 0], rpy: [0, 0, 3.1416]}   # frame h in world
            motion:                    # default {type: static}: neutral standing pose
              type: script             # | static | csv
              keypoints:               # positions in frame h [m], times [s]
                hand_right: [{t: 2.0, position: [0.5, -0.2, 1.2]}, {t: 4.0, position: ...}]
              translation: [{t: 3.0, offset: [-0.3, 0, 0]}]   # world frame [m]
              accel_fraction: 0.25
              # csv: {type: csv, file: walk.csv, rate_hz: 30}  (keypoints in frame h)
            tracker: {rate_hz: 30, latency_s: 0.05, noise_std_m: 0.01, seed: 1,
                      tracking_timeout_s: 0.1, faults: [...]}   # null: ideal tracking
            kinetic: false             # default: the ``kinetic`` argument

        Errors name the key path (``path.motion.keypoints.hand_rigth: unknown keypoint ...``).
        """
        check_keys(cfg, path, HUMAN_KEYS)
        if cfg.get("type", "human") != "human":
            raise ConfigError(join(path, "type"), f"must be 'human' here, got {cfg['type']!r}")
        body = HumanBody.from_config(cfg.get("body"), join(path, "body"))
        T_wh = pose_from_config(cfg.get("placement", {}), join(path, "placement"))
        motion = _human_motion(cfg.get("motion", {"type": "static"}), join(path, "motion"),
                               body, T_wh, base_dir)  # fmt: skip
        tracker: TrackerSettings | None = TrackerSettings()
        if "tracker" in cfg:
            tcfg, tpath = cfg["tracker"], join(path, "tracker")
            tracker = None if tcfg is None else TrackerSettings.from_config(tcfg, tpath)
        try:
            return cls(motion, gamma, body, cfg.get("name", "human"), weighting,
                       cfg.get("kinetic", kinetic), tracker)  # fmt: skip
        except ConfigError as exc:
            raise rewrap(exc, path) from None


def _human_motion(
    cfg: Any, path: str, body: HumanBody, T_wh: np.ndarray, base_dir: str | Path | None
) -> KeypointMotion:
    if not isinstance(cfg, Mapping):
        raise ConfigError(path, f"must be a mapping with a 'type' key, got {cfg!r}")
    kind = as_str(cfg.get("type"), join(path, "type"), HUMAN_MOTION_KEYS)
    check_keys(cfg, path, ("type", *HUMAN_MOTION_KEYS[kind]))
    R, p = T_wh[:3, :3], T_wh[:3, 3]
    if kind == "static":
        return KeypointScript(body.neutral_keypoints(T_wh))
    if kind == "csv":
        if "file" not in cfg:
            raise ConfigError(join(path, "file"), "required key is missing")
        file = Path(as_str(cfg["file"], join(path, "file")))
        if not file.is_absolute() and base_dir is not None:
            file = Path(base_dir) / file
        rate = as_float(cfg.get("rate_hz", 30.0), join(path, "rate_hz"), positive=True)
        return KeypointRecording.from_csv(file, rate, T_wh, where=join(path, "file"))
    waypoints: dict[str, list[tuple[float, np.ndarray]]] = {}
    kps = cfg.get("keypoints", {})
    if not isinstance(kps, Mapping):
        raise ConfigError(join(path, "keypoints"), f"must map keypoint -> waypoints, got {kps!r}")
    for name, seq in kps.items():
        waypoints[name] = [
            (t, R @ pos + p)
            for t, pos in _timed(seq, join(join(path, "keypoints"), str(name)), "position")
        ]
    translation = None
    if "translation" in cfg:
        translation = _timed(cfg["translation"], join(path, "translation"), "offset")
    try:
        return KeypointScript(
            body.neutral_keypoints(T_wh), waypoints, translation, cfg.get("accel_fraction", 0.25)
        )
    except ConfigError as exc:
        raise rewrap(exc, path, {"waypoints": "keypoints"}) from None


def _timed(seq: Any, where: str, key: str) -> list[tuple[float, np.ndarray]]:
    """``[{t: s, <key>: [x, y, z]}, ...]`` -> list of ``(t, (3,))``."""
    if not isinstance(seq, Sequence) or isinstance(seq, str) or not seq:
        raise ConfigError(where, f"must be a non-empty list of {{t, {key}}} mappings, got {seq!r}")
    out = []
    for i, item in enumerate(seq):
        w = join(where, i)
        check_keys(item, w, ("t", key), required=("t", key))
        out.append((as_float(item["t"], join(w, "t")), as_vec3(item[key], join(w, key))))
    return out


class HumanPartSource:
    """One box of a :class:`HumanSource` as a :class:`~kssf_qp.world.source.Source`."""

    def __init__(self, human: HumanSource, index: int):
        self.human = human
        self.index = index
        self.part = PART_NAMES[index]
        self.name = human.part_names[index]
        self.kind = "human"
        self._geometry = BoxGeometry("box", human.body.size(self.part))

    def state(self, t: float) -> SourceState:
        """This box's state as the controller sees it (tracked)."""
        h = self.human
        if t.__class__ is float and h._cache_t == t:  # the other parts' tick
            return h._cache_states[self.index]
        return h.states(t)[self.index]

    def true_pose(self, t: float) -> np.ndarray:
        """Ground-truth world pose ``T_wl`` (4,4) at ``t`` [s]."""
        g = self.human._gt
        if t.__class__ is float and g is not None and g[0] == t:  # this instant's truth
            return g[2][self.index]
        return self.human.true_boxes(t)[self.index].T_wl

    def geometry(self) -> BoxGeometry:
        """``("box", size)`` of this part."""
        return self._geometry
