"""A skeletal-tracker model: what a controller receives instead of the true keypoints.

The tracker (the paper's Kinect, sec. 4.3) captures frame k at ``t_k = k / rate_hz``
(k = 0, 1, ...; with ``running_before_start`` also k < 0: the tracker was
already running before the run began and saw the motion's pose at t <= 0, so the first
ticks have data instead of a latency-long protective stop), adds zero-mean gaussian
noise of standard deviation ``noise_std_m`` [m] per coordinate (seeded by ``(seed, k)``,
so the same frame always gets the same noise) and delivers it ``latency_s`` later, at
``t_k + latency_s``.

Exact semantics of :meth:`Tracker.read` at control time t:

* a frame is **valid** when it has been delivered by t and all its keypoints are finite
  (every box needs the torso reference, so one bad keypoint spoils the frame);
* ``latest`` is the newest valid frame, ``previous`` the valid frame before it (used for
  finite-difference velocities); frames older than ``history_s`` are not searched;
* the reading is **valid** iff ``latest`` exists and ``t - latest.t_arrival <=
  tracking_timeout_s`` (default 0.1 s): the last valid frame is held for up to the
  timeout after it arrived (so a single dropped 30 Hz frame is tolerated), after that the
  reading is invalid until a fresh valid frame arrives.

Faults for tests and scenarios (:class:`TrackerFault`): ``nan`` makes the listed keypoints
(all if none listed) non-finite in frames *captured* in ``[t_start, t_end)``; ``freeze``
stops delivery of frames that would *arrive* in ``[t_start, t_end)`` (the tracker stops
publishing; those frames are lost).
"""

from __future__ import annotations

import math
from collections import OrderedDict
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any, NamedTuple

import numpy as np

from kssf_qp.config_reader import join, rewrap
from kssf_qp.errors import ConfigError
from kssf_qp.world._checks import as_float, as_str, check_keys, readonly
from kssf_qp.world.human.keypoint_motion import KeypointMotion
from kssf_qp.world.human.skeleton import N_KEYPOINTS, keypoint_index

FAULT_KINDS = ("nan", "freeze")


@dataclass(frozen=True)
class TrackerFault:
    """A fault over ``[t_start, t_end)`` [s]: ``kind`` "nan" (``keypoints`` names, empty
    = all) or "freeze" (module docstring)."""

    kind: str
    t_start: float
    t_end: float
    keypoints: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        as_str(self.kind, "kind", FAULT_KINDS)
        t0 = as_float(self.t_start, "t_start")
        t1 = as_float(self.t_end, "t_end")
        if t1 <= t0:
            raise ConfigError("t_end", f"must be > t_start ({t0}), got {t1}")
        if self.kind == "freeze" and self.keypoints:
            raise ConfigError("keypoints", "only 'nan' faults take keypoints")
        for i, name in enumerate(self.keypoints):
            keypoint_index(name, join("keypoints", i))

    def covers(self, t: float) -> bool:
        """Whether ``t`` [s] lies in ``[t_start, t_end)``."""
        return self.t_start <= t < self.t_end


@dataclass(frozen=True)
class TrackerSettings:
    """Tracker parameters: ``rate_hz`` [Hz] > 0, ``latency_s`` [s] >= 0, ``noise_std_m``
    [m] >= 0, ``seed`` int, ``tracking_timeout_s`` [s] > 0, ``faults``, ``history_s`` [s]
    (how far back a valid frame is searched, >= tracking_timeout_s),
    ``running_before_start``: frames k < 0 exist (captured before the run began)."""

    rate_hz: float = 30.0
    latency_s: float = 0.0
    noise_std_m: float = 0.0
    seed: int = 0
    tracking_timeout_s: float = 0.1
    faults: tuple[TrackerFault, ...] = ()
    history_s: float = 2.0
    running_before_start: bool = False

    def __post_init__(self) -> None:
        as_float(self.rate_hz, "rate_hz", positive=True)
        as_float(self.latency_s, "latency_s", nonneg=True)
        as_float(self.noise_std_m, "noise_std_m", nonneg=True)
        if isinstance(self.seed, bool) or not isinstance(self.seed, int | np.integer):
            raise ConfigError("seed", f"must be an integer, got {self.seed!r}")
        if self.seed < 0:
            raise ConfigError("seed", f"must be >= 0, got {self.seed}")
        timeout = as_float(self.tracking_timeout_s, "tracking_timeout_s", positive=True)
        if not isinstance(self.running_before_start, bool):
            raise ConfigError("running_before_start",
                              f"must be true or false, got {self.running_before_start!r}")
        if as_float(self.history_s, "history_s", positive=True) < timeout:
            raise ConfigError("history_s", f"must be >= tracking_timeout_s ({timeout})")
        for i, f in enumerate(self.faults):
            if not isinstance(f, TrackerFault):
                raise ConfigError(join("faults", i), f"must be a TrackerFault, got {f!r}")

    @classmethod
    def from_config(cls, cfg: Mapping[str, Any] | None, path: str) -> TrackerSettings:
        """From ``{rate_hz: 30, latency_s: 0, noise_std_m: 0, seed: 0,
        tracking_timeout_s: 0.1, history_s: 2, running_before_start: false, faults: [{kind:
        nan|freeze, t_start: s, t_end: s, keypoints: [names]}]}`` (all optional)."""
        keys = ("rate_hz", "latency_s", "noise_std_m", "seed", "tracking_timeout_s",
                "history_s", "running_before_start", "faults")  # fmt: skip
        cfg = check_keys(cfg if cfg is not None else {}, path, keys)
        faults_cfg = cfg.get("faults", [])
        if not isinstance(faults_cfg, Sequence) or isinstance(faults_cfg, str):
            raise ConfigError(join(path, "faults"), f"must be a list of faults, got {faults_cfg!r}")
        faults = []
        for i, fc in enumerate(faults_cfg):
            where = join(join(path, "faults"), i)
            check_keys(fc, where, ("kind", "t_start", "t_end", "keypoints"),
                       required=("kind", "t_start", "t_end"))  # fmt: skip
            kps = fc.get("keypoints", [])
            if not isinstance(kps, Sequence) or isinstance(kps, str):
                raise ConfigError(join(where, "keypoints"), f"must be a list of names, got {kps!r}")
            try:
                faults.append(TrackerFault(fc["kind"], fc["t_start"], fc["t_end"], tuple(kps)))
            except ConfigError as exc:
                raise rewrap(exc, where) from None
        kwargs = {k: cfg[k] for k in keys[:-1] if k in cfg}
        try:
            return cls(**kwargs, faults=tuple(faults))
        except ConfigError as exc:
            raise rewrap(exc, path) from None


class TrackedFrame(NamedTuple):
    """One tracker frame: ``index`` k, capture and arrival times [s], keypoints (K,3) [m]."""

    index: int
    t_capture: float
    t_arrival: float
    keypoints: np.ndarray


class TrackerReading(NamedTuple):
    """What the tracker offers at control time ``t`` [s] (module docstring semantics)."""

    t: float
    latest: TrackedFrame | None
    previous: TrackedFrame | None
    valid: bool


_reading = tuple.__new__  # TrackerReading((t, ...)) without the NamedTuple __new__ call


class Tracker:
    """Tracks ``motion`` (true keypoints) with ``settings`` (module docstring)."""

    _CACHE = 256

    def __init__(self, motion: KeypointMotion, settings: TrackerSettings | None = None):
        if not isinstance(motion, KeypointMotion):
            raise ConfigError("motion", f"must have positions(t) and velocities(t), got {motion!r}")
        self.motion = motion
        self.settings = settings if settings is not None else TrackerSettings()
        if not isinstance(self.settings, TrackerSettings):
            raise ConfigError("settings", f"must be TrackerSettings, got {self.settings!r}")
        self._frames: OrderedDict[int, TrackedFrame] = OrderedDict()
        self._finite: dict[int, bool] = {}  # frame k -> all its keypoints finite
        self._freezes = tuple(f for f in self.settings.faults if f.kind == "freeze")
        self._found_key: tuple[int, int] | None = None  # (k, k_min) of the last search
        self._found: tuple[TrackedFrame | None, TrackedFrame | None] = (None, None)

    def newest_index(self, t: float) -> int:
        """Index of the newest frame whose arrival time is <= t (-1 before the first)."""
        s = self.settings
        return math.floor((t - s.latency_s) * s.rate_hz + 1e-9)

    def delivered(self, k: int) -> bool:
        """Whether frame k is delivered at all (not lost to a freeze fault)."""
        if not self._freezes:
            return True
        t_arr = k / self.settings.rate_hz + self.settings.latency_s
        return not any(f.covers(t_arr) for f in self._freezes)

    def frame(self, k: int) -> TrackedFrame:
        """Frame k: truth at ``t_k`` plus seeded noise, with nan faults applied (cached)."""
        if k in self._frames:
            self._frames.move_to_end(k)
            return self._frames[k]
        s = self.settings
        tc = k / s.rate_hz
        kp = np.array(self.motion.positions(tc), dtype=float)
        if s.noise_std_m > 0.0:
            key = [s.seed, k] if k >= 0 else [s.seed, 1, -k]  # frames before the start
            kp += np.random.default_rng(key).normal(0.0, s.noise_std_m, kp.shape)
        for f in s.faults:
            if f.kind == "nan" and f.covers(tc):
                rows = [keypoint_index(n) for n in f.keypoints] or list(range(N_KEYPOINTS))
                kp[rows] = np.nan
        fr = TrackedFrame(k, tc, tc + s.latency_s, readonly(kp))
        self._frames[k] = fr
        if len(self._frames) > self._CACHE:
            self._frames.popitem(last=False)
        return fr

    def read(self, t: float) -> TrackerReading:
        """The tracker's output at control time ``t`` [s] (module docstring)."""
        if t.__class__ is not float or not math.isfinite(t):
            t = as_float(t, "t")
        s = self.settings
        k = math.floor((t - s.latency_s) * s.rate_hz + 1e-9)  # newest_index(t)
        k_min = math.floor((t - s.latency_s - s.history_s) * s.rate_hz)
        if not s.running_before_start:
            k_min = max(0, k_min)
        if self._found_key != (k, k_min):  # the frames found depend on t only through these
            self._found = self._search(k, k_min)
            self._found_key = (k, k_min)
        latest, previous = self._found
        valid = latest is not None and t - latest.t_arrival <= s.tracking_timeout_s + 1e-12
        return _reading(TrackerReading, (t, latest, previous, bool(valid)))

    def _search(self, k: int, k_min: int) -> tuple[TrackedFrame | None, TrackedFrame | None]:
        """The newest two valid frames with index in ``[k_min, k]`` (None where missing)."""
        found: list[TrackedFrame] = []
        finite = self._finite
        while k >= k_min and len(found) < 2:
            if self.delivered(k):
                fr = self.frame(k)
                ok = finite.get(k)
                if ok is None:
                    if len(finite) > 4 * self._CACHE:
                        finite.clear()
                    ok = finite[k] = bool(np.all(np.isfinite(fr.keypoints)))
                if ok:
                    found.append(fr)
            k -= 1
        latest = found[0] if found else None
        previous = found[1] if len(found) > 1 else None
        return latest, previous
