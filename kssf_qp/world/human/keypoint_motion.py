"""Ground-truth motions of the skeleton keypoints: scripted waypoints or a recorded CSV.

A keypoint motion gives, at time t [s], the true keypoints ``positions(t)`` (K,3) [m] and
their velocities ``velocities(t)`` (K,3) [m/s] in the world frame, rows in
:data:`~kssf_qp.world.human.skeleton.KEYPOINT_NAMES` order. What a controller sees is
what :class:`~kssf_qp.world.human.tracker.Tracker` makes of it.

* :class:`KeypointScript`: each scripted keypoint moves through ``(t, position)``
  waypoints, every segment rest-to-rest with the same trapezoidal profile as the rigid
  motions (:func:`~kssf_qp.world.trapezoid.waypoint_phase`); a whole-body translation
  (waypoints of an offset added to every keypoint) moves the person as a whole. Keypoints
  move independently: bone lengths are not enforced between waypoints.
* :class:`KeypointRecording`: keypoints sampled at a tracker rate (30 Hz by default),
  e.g. read from a CSV, linearly interpolated in time to any control rate.

CSV format (:meth:`KeypointRecording.to_csv` / :meth:`~KeypointRecording.from_csv`): a
header row ``t,head_x,head_y,head_z,neck_x,...,hand_right_z`` (keypoint columns in any
order, all 11 keypoints required; ``t`` [s] optional -- without it row i is at
``i / rate_hz``), one row per sample, values in m. The recording is the ground truth, so
every value must be finite; simulate tracker dropouts with tracker faults instead.
"""

from __future__ import annotations

import csv
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any, Protocol, runtime_checkable

import numpy as np

from kssf_qp._jit import enabled, njit
from kssf_qp.config_reader import array, join
from kssf_qp.errors import ConfigError
from kssf_qp.world._checks import as_float, as_pose, as_vec3, readonly
from kssf_qp.world.human.skeleton import KEYPOINT_NAMES, N_KEYPOINTS, keypoint_index
from kssf_qp.world.trapezoid import WaypointTimeline, check_times


@runtime_checkable
class KeypointMotion(Protocol):
    """True keypoint positions (K,3) [m] and velocities (K,3) [m/s] at time t [s]."""

    def positions(self, t: float) -> np.ndarray: ...

    def velocities(self, t: float) -> np.ndarray: ...


def fill_motion(motion: KeypointMotion, t: float, out: np.ndarray) -> None:
    """Write ``motion``'s positions (K,3) [m] at ``t`` [s] into ``out[0]`` and its
    velocities (K,3) [m/s] into ``out[1]`` (``out`` (2,K,3) float). One call of the
    motion's own ``fill`` when it has one (the built-in motions), else ``positions`` and
    ``velocities``. No checks: the per-tick path of :class:`HumanSource`."""
    fill = getattr(motion, "fill", None)
    if fill is not None:
        fill(t, out)
    else:
        out[0] = motion.positions(t)
        out[1] = motion.velocities(t)


class PointWaypoints:
    """A point through ``points`` (M,3) [m] at ``times`` (M,) [s], trapezoid per segment.

    ``p(t) = p_i + s (p_{i+1} - p_i)`` with ``s`` from
    :func:`~kssf_qp.world.trapezoid.waypoint_phase`; holds the first point before
    ``times[0]`` and the last after ``times[-1]``.
    """

    def __init__(self, times: Any, points: Any, accel_fraction: float = 0.25, where: str = ""):
        self.times = readonly(check_times(times, join(where, "times")))
        self.points = readonly(array(points, (len(self.times), 3), join(where, "points")))
        self.accel_fraction = as_float(accel_fraction, "accel_fraction", positive=True)
        if self.accel_fraction > 0.5:
            raise ConfigError("accel_fraction", f"must be in (0, 0.5], got {self.accel_fraction}")
        self.timeline = WaypointTimeline(self.times, self.accel_fraction)
        #: segment table: start points (S,3) and increments (S,3), S = max(M - 1, 1)
        if len(self.times) == 1:
            self.seg_p0, self.seg_d = readonly(self.points.copy()), readonly(np.zeros((1, 3)))
        else:
            self.seg_p0 = readonly(self.points[:-1].copy())
            self.seg_d = readonly(self.points[1:] - self.points[:-1])

    def position(self, t: float) -> np.ndarray:
        """Position (3,) [m] at ``t`` [s]."""
        ph = self.timeline.phase(t)
        if len(self.times) == 1:
            return self.points[0].copy()
        return self.seg_p0[ph.index] + ph.s * self.seg_d[ph.index]

    def velocity(self, t: float) -> np.ndarray:
        """Velocity (3,) [m/s] at ``t`` [s] (exact derivative of :meth:`position`)."""
        ph = self.timeline.phase(t)
        if len(self.times) == 1:
            return np.zeros(3)
        return ph.s_dot * self.seg_d[ph.index]


def _pairs(seq: Any, where: str) -> tuple[list[float], list[Any]]:
    if not isinstance(seq, Sequence) or isinstance(seq, str) or len(seq) == 0:
        raise ConfigError(where, f"must be a non-empty list of (t [s], [x, y, z] m), got {seq!r}")
    times, pts = [], []
    for i, item in enumerate(seq):
        if not isinstance(item, Sequence) or len(item) != 2:
            raise ConfigError(join(where, i), f"must be a pair (t, [x, y, z]), got {item!r}")
        times.append(as_float(item[0], join(where, i)))
        pts.append(as_vec3(item[1], join(where, i)))
    return times, pts


class KeypointScript:
    """Scripted keypoints (module docstring).

    ``initial`` (K,3) [m]: world keypoints at rest, e.g. ``HumanBody.neutral_keypoints(T)``.
    ``waypoints``: keypoint name -> list of ``(t [s], position (3,) [m, world])``; a
    keypoint rests at its initial position until it starts towards its first waypoint at
    t = 0 (if the first time is > 0; start later by repeating the initial position at the
    start time). ``translation``: list of ``(t, offset (3,) [m])`` added to every keypoint,
    starting from a zero offset at t = 0 in the same way. ``accel_fraction`` (0, 0.5]: the
    share of each segment spent accelerating (and again decelerating).
    """

    def __init__(
        self,
        initial: Any,
        waypoints: Mapping[str, Sequence[Any]] | None = None,
        translation: Sequence[Any] | None = None,
        accel_fraction: float = 0.25,
    ):
        self.initial = readonly(array(initial, (N_KEYPOINTS, 3), "initial"))
        self.accel_fraction = as_float(accel_fraction, "accel_fraction", positive=True)
        if self.accel_fraction > 0.5:
            raise ConfigError("accel_fraction", f"must be in (0, 0.5], got {self.accel_fraction}")
        self._paths: dict[int, PointWaypoints] = {}
        for name, seq in (waypoints or {}).items():
            k = keypoint_index(name, join("waypoints", str(name)))
            times, pts = _pairs(seq, join("waypoints", name))
            if times[0] > 0.0:
                times, pts = [0.0, *times], [self.initial[k], *pts]
            self._paths[k] = PointWaypoints(times, pts, accel_fraction, join("waypoints", name))
        self._translation: PointWaypoints | None = None
        if translation is not None:
            times, pts = _pairs(translation, "translation")
            if times[0] > 0.0:
                times, pts = [0.0, *times], [np.zeros(3), *pts]
            self._translation = PointWaypoints(times, pts, accel_fraction, "translation")
        # all scripted keypoints at once: rows, and the paths' segment tables stacked
        paths = list(self._paths.values())
        self._rows = np.array(list(self._paths), dtype=np.int64)
        self._offsets = np.cumsum([0] + [len(q.seg_p0) for q in paths])[:-1].tolist()
        self._seg_p0 = np.concatenate([q.seg_p0 for q in paths] or [np.zeros((0, 3))])
        self._seg_d = np.concatenate([q.seg_d for q in paths] or [np.zeros((0, 3))])
        self._phase_t: float | None = None
        self._phase = (np.zeros(0, dtype=np.int64), np.zeros((0, 1)), np.zeros((0, 1)))
        self._tables = _script_tables(self)

    def fill(self, t: float, out: np.ndarray) -> None:
        """Positions (K,3) [m] at ``t`` [s] into ``out[0]``, velocities (K,3) [m/s] into
        ``out[1]`` (``out`` (2,K,3) float64, C order; ``t`` a finite float): the values of
        :meth:`positions` and :meth:`velocities`, bit for bit, in one compiled call
        (:func:`script_fill`; numpy reference without numba)."""
        if _script_kernel is None:
            out[0] = self._positions_numpy(t)
            out[1] = self._velocities_numpy(t)
        else:
            _script_kernel(t, *self._tables, self.initial, out)

    def _phases(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Segment rows (S,), fractions s (S,1) and rates s_dot (S,1) of the scripted
        keypoints at ``t`` (memoised for the last t: positions and velocities share it)."""
        if self._phase_t != t:
            tab = np.array(
                [
                    (o + ph.index, ph.s, ph.s_dot)
                    for o, ph in zip(
                        self._offsets, (q.timeline.phase(t) for q in self._paths.values()),
                        strict=True,
                    )
                ]
            ).reshape(-1, 3)  # fmt: skip
            idx = tab[:, 0].astype(np.int64)
            self._phase, self._phase_t = (idx, tab[:, 1:2], tab[:, 2:3]), t
        return self._phase

    def positions(self, t: float) -> np.ndarray:
        """True keypoints (K,3) [m] at ``t`` [s]: ``p_i + s (p_{i+1} - p_i)`` per keypoint
        (a new array; one compiled :meth:`fill`, or the numpy reference without numba)."""
        if _script_kernel is None:
            return self._positions_numpy(t)
        return self._sample(t)[0]

    def velocities(self, t: float) -> np.ndarray:
        """True keypoint velocities (K,3) [m/s] at ``t`` [s]: ``s_dot (p_{i+1} - p_i)``
        (a new array, as :meth:`positions`)."""
        if _script_kernel is None:
            return self._velocities_numpy(t)
        return self._sample(t)[1]

    def _sample(self, t: float) -> np.ndarray:
        """Positions and velocities (2,K,3) at ``t`` in a new array (compiled kernel)."""
        out = np.empty((2, N_KEYPOINTS, 3))
        _script_kernel(float(t), *self._tables, self.initial, out)
        return out

    def _positions_numpy(self, t: float) -> np.ndarray:
        """:meth:`positions` in vectorised numpy (the reference of the compiled kernel)."""
        kp = self.initial.copy()
        if len(self._rows):
            idx, s, _ = self._phases(t)
            kp[self._rows] = self._seg_p0[idx] + s * self._seg_d[idx]
        if self._translation is not None:
            kp += self._translation.position(t)
        return kp

    def _velocities_numpy(self, t: float) -> np.ndarray:
        """:meth:`velocities` in vectorised numpy (the reference of the compiled kernel)."""
        v = np.zeros((N_KEYPOINTS, 3))
        if len(self._rows):
            idx, _, sd = self._phases(t)
            v[self._rows] = sd * self._seg_d[idx]
        if self._translation is not None:
            v += self._translation.velocity(t)
        return v


class KeypointRecording:
    """Keypoints sampled at ``times`` (M,) [s], ``keypoints`` (M,K,3) [m], world frame.

    ``positions(t)`` interpolates linearly between samples and holds the first/last
    sample outside ``[times[0], times[-1]]``; ``velocities(t)`` is the slope of the
    segment containing t (right-continuous at samples, 0 outside).
    """

    def __init__(self, times: Any, keypoints: Any):
        self.times = readonly(check_times(times, "times"))
        if len(self.times) < 2:
            raise ConfigError("times", "a recording needs at least 2 samples")
        shape = (len(self.times), N_KEYPOINTS, 3)
        self.keypoints = readonly(array(keypoints, shape, "keypoints"))

    def _segment(self, t: float) -> tuple[int, float]:
        i = int(np.clip(np.searchsorted(self.times, t, side="right") - 1, 0, len(self.times) - 2))
        h = self.times[i + 1] - self.times[i]
        return i, float(np.clip((t - self.times[i]) / h, 0.0, 1.0))

    def positions(self, t: float) -> np.ndarray:
        """Interpolated keypoints (K,3) [m] at ``t`` [s]."""
        i, a = self._segment(t)
        return (1.0 - a) * self.keypoints[i] + a * self.keypoints[i + 1]

    def fill(self, t: float, out: np.ndarray) -> None:
        """:meth:`positions` into ``out[0]`` and :meth:`velocities` into ``out[1]`` (``out``
        (2,K,3))."""
        out[0] = self.positions(t)
        out[1] = self.velocities(t)

    def velocities(self, t: float) -> np.ndarray:
        """Slope (K,3) [m/s] of the interpolation at ``t`` [s]."""
        if t < self.times[0] or t >= self.times[-1]:
            return np.zeros((N_KEYPOINTS, 3))
        i, _ = self._segment(t)
        return (self.keypoints[i + 1] - self.keypoints[i]) / (self.times[i + 1] - self.times[i])

    @classmethod
    def record(
        cls, motion: KeypointMotion, duration_s: float, rate_hz: float = 30.0
    ) -> KeypointRecording:
        """Sample ``motion`` at ``rate_hz`` [Hz] on ``[0, duration_s]`` (samples at i / rate)."""
        rate = as_float(rate_hz, "rate_hz", positive=True)
        dur = as_float(duration_s, "duration_s", positive=True)
        times = np.arange(int(np.floor(dur * rate + 1e-9)) + 1) / rate
        return cls(times, np.stack([motion.positions(float(t)) for t in times]))

    def to_csv(self, path: str | Path) -> None:
        """Write the CSV format of the module docstring (with the ``t`` column)."""
        header = ["t"] + [f"{n}_{c}" for n in KEYPOINT_NAMES for c in "xyz"]
        with open(path, "w", newline="") as fh:
            w = csv.writer(fh)
            w.writerow(header)
            for t, kp in zip(self.times, self.keypoints, strict=True):
                w.writerow([repr(float(t))] + [repr(float(x)) for x in kp.reshape(-1)])

    @classmethod
    def from_csv(
        cls, path: str | Path, rate_hz: float = 30.0, T_wh: Any = None, where: str = "file"
    ) -> KeypointRecording:
        """Read the CSV format of the module docstring; ``rate_hz`` [Hz] gives the times
        when there is no ``t`` column; ``T_wh`` (4,4) maps the file's frame to the world
        (default identity). Errors are ConfigError naming ``where`` and the row/column."""
        rate = as_float(rate_hz, "rate_hz", positive=True)
        T = np.eye(4) if T_wh is None else as_pose(T_wh, "T_wh")
        p = Path(path)
        if not p.is_file():
            raise ConfigError(where, f"no such keypoint CSV file: {p}")
        with open(p, newline="") as fh:
            rows = list(csv.reader(fh))
        if len(rows) < 3:
            raise ConfigError(where, f"{p}: needs a header row and at least 2 sample rows")
        header = [h.strip() for h in rows[0]]
        expected = {f"{n}_{c}" for n in KEYPOINT_NAMES for c in "xyz"}
        unknown = [h for h in header if h not in expected and h != "t"]
        if unknown:
            raise ConfigError(
                where,
                f"{p}: unknown column(s) {', '.join(unknown)}; columns are 't' and "
                f"<keypoint>_x|y|z with keypoints {', '.join(KEYPOINT_NAMES)}",
            )
        missing = sorted(expected - set(header))
        if missing:
            raise ConfigError(where, f"{p}: missing column(s) {', '.join(missing)}")
        col = {h: j for j, h in enumerate(header)}
        data = np.empty((len(rows) - 1, len(header)))
        for r, row in enumerate(rows[1:]):
            if len(row) != len(header):
                raise ConfigError(
                    where, f"{p}: row {r + 2} has {len(row)} values, expected {len(header)}"
                )
            for j, cell in enumerate(row):
                try:
                    data[r, j] = float(cell)
                except ValueError:
                    raise ConfigError(
                        where, f"{p}: row {r + 2}, column {header[j]}: not a number: {cell!r}"
                    ) from None
                if not np.isfinite(data[r, j]):
                    raise ConfigError(
                        where,
                        f"{p}: row {r + 2}, column {header[j]}: non-finite value {cell!r}; the "
                        "recording is ground truth (simulate dropouts with tracker faults)",
                    )
        times = data[:, col["t"]] if "t" in col else np.arange(len(data)) / rate
        kp = np.empty((len(data), N_KEYPOINTS, 3))
        for k, n in enumerate(KEYPOINT_NAMES):
            for c, axis in enumerate("xyz"):
                kp[:, k, c] = data[:, col[f"{n}_{axis}"]]
        kp = kp @ T[:3, :3].T + T[:3, 3]
        try:
            return cls(times, kp)
        except ConfigError as exc:
            raise ConfigError(where, f"{p}: {exc}") from None


# ---- the compiled script ---------------------------------------------------------------
def _script_tables(script: KeypointScript) -> tuple[np.ndarray, ...]:
    """Packed tables of ``script``'s paths for :func:`script_fill`: ``paths`` (J,4) int64
    rows ``(keypoint row or -1 for the translation, first time, time count M, first
    segment)``, the translation (if any) last; ``times`` (sum M,) [s]; ``profiles`` (S,7)
    per segment ``(T, distance, accel, t_acc, t_acc + t_flat, accel t_acc^2 / 2, v_peak)``
    of its unit trapezoid (zeros for a single-time path); ``segments`` (S,2,3): start point
    and increment [m]."""
    paths = list(script._paths.items())
    if script._translation is not None:
        paths.append((-1, script._translation))
    rows, times, profiles, segments = [], [], [], []
    n_t = n_s = 0
    for k, q in paths:
        m = len(q.times)
        rows.append((k, n_t, m, n_s))
        times.extend(float(x) for x in q.times)
        profs = q.timeline._profiles or [None]
        for pr, p0, d in zip(profs, q.seg_p0, q.seg_d, strict=True):
            if pr is None:
                profiles.append((0.0,) * 7)
            else:
                profiles.append((pr._T, pr.distance, pr.accel, pr.t_acc, pr._t_cruise_end,
                                 pr._s_acc, pr.v_peak))  # fmt: skip
            segments.append((p0, d))
        n_t += m
        n_s += len(q.seg_p0)
    return (
        np.array(rows, dtype=np.int64).reshape(-1, 4),
        np.array(times, dtype=float),
        np.array(profiles, dtype=float).reshape(-1, 7),
        np.array(segments, dtype=float).reshape(-1, 2, 3),
    )


def script_fill(t, paths, times, profiles, segments, initial, out):
    """Keypoints ``out[0]`` (K,3) [m] and velocities ``out[1]`` (K,3) [m/s] of a scripted
    motion at ``t`` [s] from its packed tables (:func:`_script_tables`).

    Per path the phase of :meth:`~kssf_qp.world.trapezoid.WaypointTimeline.phase` (hold
    before the first and after the last time; else bisection and the segment's unit
    trapezoid, :meth:`~kssf_qp.world.trapezoid.TrapezoidProfile.scalars`), then
    ``p = p0 + s d`` and ``v = s_dot d`` for a scripted keypoint, and the translation's
    ``p0 + s d`` and ``s_dot d`` added to every keypoint: the operations of
    :meth:`KeypointScript.positions` / :meth:`KeypointScript.velocities` in the same order
    (bit-identical results). Plain loops, compiled by numba.
    """
    K = initial.shape[0]
    for k in range(K):
        for c in range(3):
            out[0, k, c] = initial[k, c]
            out[1, k, c] = 0.0
    for j in range(paths.shape[0]):
        row, t0, m, g0 = paths[j, 0], paths[j, 1], paths[j, 2], paths[j, 3]
        i = 0
        s = 0.0
        sd = 0.0
        if m == 1 or t <= times[t0]:
            pass
        elif t >= times[t0 + m - 1]:
            i = m - 2
            s = 1.0
        else:
            lo, hi = 0, m  # bisect_right
            while lo < hi:
                mid = (lo + hi) // 2
                if t < times[t0 + mid]:
                    hi = mid
                else:
                    lo = mid + 1
            i = lo - 1
            tau = t - times[t0 + i]
            pr = profiles[g0 + i]
            T = pr[0]
            if T == 0.0 or tau <= 0.0:
                pass
            elif tau >= T:
                s = pr[1]
            elif tau < pr[3]:
                s = 0.5 * pr[2] * tau * tau
                sd = pr[2] * tau
            elif tau < pr[4]:
                s = pr[5] + pr[6] * (tau - pr[3])
                sd = pr[6]
            else:
                r = T - tau
                s = pr[1] - 0.5 * pr[2] * (r * r)
                sd = pr[2] * r
        g = g0 + i
        if row >= 0:
            for c in range(3):
                out[0, row, c] = segments[g, 0, c] + s * segments[g, 1, c]
                out[1, row, c] = sd * segments[g, 1, c]
        else:  # the translation (last path), added to every keypoint
            for c in range(3):
                if m == 1:  # PointWaypoints.position / velocity of a single point
                    tp = segments[g, 0, c]
                    tv = 0.0
                else:
                    tp = segments[g, 0, c] + s * segments[g, 1, c]
                    tv = sd * segments[g, 1, c]
                for k in range(K):
                    out[0, k, c] += tp
                    out[1, k, c] += tv


if enabled():
    _script_kernel = njit(script_fill)
else:  # KSSF_QP_NO_NUMBA=1: the numpy reference (KeypointScript._positions_numpy)
    _script_kernel = None
