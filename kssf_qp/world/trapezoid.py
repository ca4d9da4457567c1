"""One-dimensional rest-to-rest trapezoidal (or triangular) velocity profile.

This is the single timing mechanism of the world layer: the straight-line motion of the
paper's experiment #2 (sec. 4.3, "a desired trapezoidal velocity profile [applied] to a
virtual box representing the human lower arm"), rigid waypoint motions and the scripted
human keypoints all move along their paths with this profile.

The profile travels ``distance`` [m, or any unit] starting at local time 0 at rest and
ending at ``duration`` at rest:

    s(tau) = a tau^2 / 2                                 0 <= tau < t_acc
           = a t_acc^2 / 2 + v_peak (tau - t_acc)        t_acc <= tau < t_acc + t_flat
           = distance - a (T - tau)^2 / 2                t_acc + t_flat <= tau < T
    s(tau) = 0 for tau < 0,  s(tau) = distance for tau >= T,       T = 2 t_acc + t_flat

with ``a = v_peak / t_acc``. ``t_flat = 0`` is the triangular case.
"""

from __future__ import annotations

import bisect
import functools
import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from kssf_qp.errors import ConfigError
from kssf_qp.world._checks import as_float


@dataclass(frozen=True)
class TrapezoidProfile:
    """A rest-to-rest profile. Build it with :meth:`from_limits` or :meth:`from_duration`.

    Attributes: ``distance`` (>= 0), ``v_peak`` [unit/s], ``accel`` [unit/s^2],
    ``t_acc`` and ``t_flat`` [s] (acceleration and cruise phase durations).
    """

    distance: float
    v_peak: float
    accel: float
    t_acc: float
    t_flat: float

    def __post_init__(self) -> None:
        # hot-path constants (not fields: equality and repr stay those of the five fields)
        object.__setattr__(self, "_T", 2.0 * self.t_acc + self.t_flat)
        object.__setattr__(self, "_t_cruise_end", self.t_acc + self.t_flat)
        object.__setattr__(self, "_s_acc", 0.5 * self.accel * self.t_acc * self.t_acc)

    @property
    def duration(self) -> float:
        """Total duration ``T = 2 t_acc + t_flat`` [s]."""
        return self._T

    @classmethod
    def from_limits(cls, distance: float, v_max: float, a_max: float) -> TrapezoidProfile:
        """Time-optimal profile under ``|v| <= v_max`` and ``|a| <= a_max``.

        Trapezoidal if ``distance >= v_max^2 / a_max`` (cruise at ``v_max``), otherwise
        triangular with ``v_peak = sqrt(distance a_max)``.
        """
        d = as_float(distance, "distance", nonneg=True)
        v_max = as_float(v_max, "v_max", positive=True)
        a_max = as_float(a_max, "a_max", positive=True)
        if d == 0.0:
            return cls(0.0, 0.0, 0.0, 0.0, 0.0)
        if d >= v_max * v_max / a_max:
            t_acc = v_max / a_max
            return cls(d, v_max, a_max, t_acc, (d - v_max * t_acc) / v_max)
        v_peak = math.sqrt(d * a_max)
        return cls(d, v_peak, a_max, v_peak / a_max, 0.0)

    @classmethod
    def from_duration(
        cls, distance: float, duration: float, accel_fraction: float = 0.25
    ) -> TrapezoidProfile:
        """Profile that covers ``distance`` in exactly ``duration`` [s].

        The acceleration and deceleration phases each last ``accel_fraction * duration``
        (``0 < accel_fraction <= 0.5``; 0.5 is triangular), so
        ``v_peak = distance / (duration (1 - accel_fraction))``.
        """
        d = as_float(distance, "distance", nonneg=True)
        T = as_float(duration, "duration", positive=True)
        f = as_float(accel_fraction, "accel_fraction", positive=True)
        if f > 0.5:
            raise ConfigError("accel_fraction", f"must be in (0, 0.5], got {f}")
        t_acc = f * T
        v_peak = d / (T - t_acc)
        return cls(d, v_peak, v_peak / t_acc, t_acc, T - 2.0 * t_acc)

    def position(self, tau: float | np.ndarray) -> float | np.ndarray:
        """``s(tau)`` (see module docstring); ``tau`` [s] local time, scalar or array."""
        if isinstance(tau, float | int):
            return self._position_scalar(float(tau))
        tau = np.asarray(tau, dtype=float)
        if self.duration == 0.0:
            return _out(np.zeros_like(tau))
        a, ta, tf, T, d = self.accel, self.t_acc, self.t_flat, self.duration, self.distance
        s = np.where(
            tau < ta,
            0.5 * a * np.square(tau),
            np.where(
                tau < ta + tf,
                0.5 * a * ta * ta + self.v_peak * (tau - ta),
                d - 0.5 * a * np.square(T - tau),
            ),
        )
        s = np.where(tau <= 0.0, 0.0, np.where(tau >= T, d, s))
        return _out(s)

    def velocity(self, tau: float | np.ndarray) -> float | np.ndarray:
        """``ds/dtau`` [unit/s]; 0 outside ``(0, T)``."""
        if isinstance(tau, float | int):
            return self._velocity_scalar(float(tau))
        tau = np.asarray(tau, dtype=float)
        if self.duration == 0.0:
            return _out(np.zeros_like(tau))
        a, ta, tf, T = self.accel, self.t_acc, self.t_flat, self.duration
        v = np.where(tau < ta, a * tau, np.where(tau < ta + tf, self.v_peak, a * (T - tau)))
        return _out(np.where((tau <= 0.0) | (tau >= T), 0.0, v))

    def _position_scalar(self, tau: float) -> float:
        return self.scalars(tau)[0]

    def _velocity_scalar(self, tau: float) -> float:
        return self.scalars(tau)[1]

    def scalars(self, tau: float) -> tuple[float, float]:
        """``(s(tau), ds/dtau)`` of a float ``tau`` [s] in one call (the per-tick path of
        the motions; same values as :meth:`position` and :meth:`velocity`)."""
        T = self._T
        if T == 0.0 or tau <= 0.0:
            return 0.0, 0.0
        if tau >= T:
            return self.distance, 0.0
        a, ta = self.accel, self.t_acc
        if tau < ta:
            return 0.5 * a * tau * tau, a * tau
        if tau < self._t_cruise_end:
            return self._s_acc + self.v_peak * (tau - ta), self.v_peak
        r = T - tau
        return self.distance - 0.5 * a * (r * r), a * r

    def acceleration(self, tau: float | np.ndarray) -> float | np.ndarray:
        """``d^2 s/dtau^2`` [unit/s^2]: ``+accel``, 0 or ``-accel`` by phase (0 outside)."""
        tau = np.asarray(tau, dtype=float)
        if self.duration == 0.0:
            return _out(np.zeros_like(tau))
        ta, tf, T = self.t_acc, self.t_flat, self.duration
        acc = np.where(tau < ta, self.accel, np.where(tau < ta + tf, 0.0, -self.accel))
        return _out(np.where((tau <= 0.0) | (tau >= T), 0.0, acc))


class WaypointPhase(NamedTuple):
    """Where a waypoint timeline is at time t: segment ``index`` (from waypoint ``index`` to
    ``index + 1``), path fraction ``s`` in [0, 1] and its rate ``s_dot`` [1/s]."""

    index: int
    s: float
    s_dot: float


def check_times(times: object, where: str = "times") -> np.ndarray:
    """Waypoint times [s]: a finite, strictly increasing (M,) array with M >= 1."""
    try:
        t = np.array(times, dtype=float)
    except (TypeError, ValueError):
        raise ConfigError(where, f"must be a list of numbers [s], got {times!r}") from None
    if t.ndim != 1 or t.size < 1:
        raise ConfigError(where, f"must be a non-empty 1-D list of times [s], got shape {t.shape}")
    if not np.all(np.isfinite(t)):
        raise ConfigError(where, f"must be finite, got {t.tolist()}")
    if np.any(np.diff(t) <= 0.0):
        raise ConfigError(where, f"must be strictly increasing, got {t.tolist()}")
    return t


def waypoint_phase(times: np.ndarray, t: float, accel_fraction: float = 0.25) -> WaypointPhase:
    """Phase of a waypoint timeline at time ``t`` [s].

    Before ``times[0]`` the timeline holds waypoint 0 (``index 0, s 0``); after
    ``times[-1]`` it holds the last waypoint (``index M-2, s 1``; ``index 0, s 0`` when
    M = 1). Between ``times[i]`` and ``times[i+1]`` the fraction ``s`` follows
    ``TrapezoidProfile.from_duration(1, times[i+1] - times[i], accel_fraction)``: each
    segment starts and ends at rest. ``times`` must come from :func:`check_times`.
    """
    m = len(times)
    if m == 1 or t <= times[0]:
        return WaypointPhase(0, 0.0, 0.0)
    if t >= times[-1]:
        return WaypointPhase(m - 2, 1.0, 0.0)
    i = int(np.searchsorted(times, t, side="right")) - 1
    prof = _unit_profile(float(times[i + 1] - times[i]), float(accel_fraction))
    return WaypointPhase(i, *prof.scalars(float(t) - float(times[i])))


@functools.lru_cache(maxsize=256)
def _unit_profile(duration: float, accel_fraction: float) -> TrapezoidProfile:
    return TrapezoidProfile.from_duration(1.0, duration, accel_fraction)


def _out(a: np.ndarray) -> float | np.ndarray:
    return float(a) if a.ndim == 0 else a


class WaypointTimeline:
    """:func:`waypoint_phase` of one fixed ``times`` array, for the per-tick hot path.

    Same phases bit for bit: the times are held as Python floats and each segment's unit
    profile is built once, so :meth:`phase` does one bisection and a few float operations.
    ``times`` must come from :func:`check_times`; ``accel_fraction`` in (0, 0.5].
    """

    __slots__ = ("_first", "_last", "_m", "_profiles", "_times")

    def __init__(self, times: np.ndarray, accel_fraction: float = 0.25):
        self._times = [float(x) for x in times]
        self._m = len(self._times)
        self._first, self._last = self._times[0], self._times[-1]
        af = float(accel_fraction)
        self._profiles = [
            _unit_profile(float(times[i + 1] - times[i]), af) for i in range(self._m - 1)
        ]

    def phase(self, t: float) -> WaypointPhase:
        """The phase at time ``t`` [s] (as :func:`waypoint_phase`)."""
        m = self._m
        if m == 1 or t <= self._first:
            return WaypointPhase(0, 0.0, 0.0)
        if t >= self._last:
            return WaypointPhase(m - 2, 1.0, 0.0)
        i = bisect.bisect_right(self._times, t) - 1
        s, s_dot = self._profiles[i].scalars(float(t) - self._times[i])
        return _phase(WaypointPhase, (i, s, s_dot))


_phase = tuple.__new__  # WaypointPhase((i, s, s_dot)) without the NamedTuple __new__ call
