"""Where the kinetostatic gradient points toward the source: closed form against a scan.

Eq. 11 moves a control point along ``grad CSF``; the paper says this "ensures a
repulsive motion". On the line through the source's centroid, for a point approaching at
speed ``s`` (relative velocity ``-s u_hat``), the gradient's component away from the
source is ``2 gamma |u| - s (3 |u|^2 + tr C + 2 C_uu)``
(:mod:`kssf_qp.field.reversal`; derivation in ``docs/REPRODUCTION.md``): it points
toward the source above ``s* = 2 gamma |u| / (3 |u|^2 + tr C + 2 C_uu)``, also where
eq. 2 holds and the field is positive.

For a forearm-sized box (gamma 2.75, the value of sec. 4.1) and two approach lines
(across the forearm, box x; along it, box z) this module computes, per distance ``|u|``
from the box centre:

* ``closed_form_mps``: :func:`~kssf_qp.field.gradient_reversal_speed`;
* ``scan_mps``: the speed where the radial derivative of the field -- central
  differences of :meth:`SafetyField.value`, not the gradient formula -- changes sign,
  found on a speed grid and refined by bisection (independent of the algebra of ``s*``);
* ``eq2_mps``: the largest speed eq. 2 admits, ``gamma / max_s |r_s - r|``;
* ``evasion_cap_mps``: the speed the controllers scale relative velocities to,
  ``gamma / (|u| + R)`` (R the bounding radius), a sufficient form of eq. 2;
* ``csf_zero_mps``: the speed at which the field itself reaches 0 (CSF is linear in s).

It also evaluates a grid over (distance, speed) of the sign of the radial gradient and of
CSF for the figure, and one worked point (``|u|`` 0.8 m across the forearm, 2.5 m/s, the
walking speed of sec. 4.1).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from kssf_qp.field import SafetyField, gradient_reversal_speed

#: Approach lines in the box frame: across the forearm (x) and along it (z, the long axis).
DIRECTIONS = {"across": np.array([1.0, 0.0, 0.0]), "along": np.array([0.0, 0.0, 1.0])}


@dataclass(frozen=True)
class GradientConfig:
    box_size: tuple[float, float, float] = (0.08, 0.08, 0.28)  # the exp2 forearm [m]
    gamma: float = 2.75                                          # sec. 4.1 [m^2/s]
    distance_max_m: float = 1.5
    n_distances: int = 30          # checked points per line (closed form vs scan)
    speed_max_mps: float = 5.0
    grid: tuple[int, int] = (150, 120)   # (distances, speeds) of the figure's grid
    example_distance_m: float = 0.8
    example_speed_mps: float = 2.5


def radial_derivative(field: SafetyField, r: np.ndarray, v: np.ndarray,
                      h: float = 1e-5) -> float:
    """``d/dt CSF(r + t u_hat, v)`` at 0 by central differences of the field's value."""
    u = r - field.m1
    uh = u / np.linalg.norm(u)
    return (field.value(r + h * uh, v) - field.value(r - h * uh, v)) / (2.0 * h)


def scan_reversal_speed(field: SafetyField, r: np.ndarray, w: np.ndarray,
                        speed_max: float, n: int = 101, iters: int = 50) -> float:
    """First speed on ``[0, speed_max]`` where the radial derivative at ``r`` for the
    velocity ``s w`` turns negative (grid of ``n`` speeds, then bisection); inf if none."""
    speeds = np.linspace(0.0, speed_max, n)
    prev = speeds[0]
    for s in speeds[1:]:
        if radial_derivative(field, r, s * w) < 0.0:
            lo, hi = prev, s
            for _ in range(iters):
                mid = 0.5 * (lo + hi)
                if radial_derivative(field, r, mid * w) < 0.0:
                    hi = mid
                else:
                    lo = mid
            return 0.5 * (lo + hi)
        prev = s
    return math.inf


def _from_on(d: np.ndarray, mask: np.ndarray) -> float | None:
    """The smallest ``d[i]`` with ``mask`` true from ``i`` to the end; None if the last is
    false."""
    if not mask[-1]:
        return None
    off = np.flatnonzero(~mask)
    return float(d[0] if off.size == 0 else d[off[-1] + 1])


def _line(field: SafetyField, w_out: np.ndarray, half: float, cfg: GradientConfig) -> dict:
    """Thresholds along the approach line ``r = d w_out`` (approach velocity ``-s w_out``)."""
    d = np.linspace(half + 0.02, cfg.distance_max_m, cfg.n_distances)
    R = d[:, None] * w_out
    closed = gradient_reversal_speed(field, R)
    scan = np.array([scan_reversal_speed(field, r, -w_out, 4.0 * cfg.speed_max_mps, n=201)
                     for r in R])
    far = np.sqrt(((field.vertices[None] - R[:, None]) ** 2).sum(-1)).max(axis=1)
    # CSF(r, -s w) = CSF(r, 0) + s * (dCSF/ds), linear in s: exact zero from two values
    c0 = field.value(R)
    c1 = field.value(R, -w_out) - c0
    csf_zero = np.where(c1 < 0, c0 / np.where(c1 < 0, -c1, 1.0), math.inf)
    finite = np.isfinite(closed) & np.isfinite(scan)
    rel = np.abs(scan[finite] - closed[finite]) / closed[finite]
    eq2 = cfg.gamma / far
    cap = cfg.gamma / (d + field.bounding_radius)
    # where the threshold lies below eq. 2's limit / the cap: on a fine line (0.4 mm)
    fine = np.linspace(half + 1e-3, cfg.distance_max_m, 4000)
    Rf = fine[:, None] * w_out
    s_fine = gradient_reversal_speed(field, Rf)
    far_f = np.sqrt(((field.vertices[None] - Rf[:, None]) ** 2).sum(-1)).max(axis=1)
    below_eq2 = s_fine < cfg.gamma / far_f
    below_cap = s_fine < cfg.gamma / (fine + field.bounding_radius)
    return {
        "distance_m": d.tolist(),
        "closed_form_mps": closed.tolist(),
        "scan_mps": scan.tolist(),
        "max_rel_diff": float(rel.max()) if rel.size else None,
        "both_infinite": int((~np.isfinite(closed) & ~np.isfinite(scan)).sum()),
        "eq2_mps": eq2.tolist(),
        "evasion_cap_mps": cap.tolist(),
        "csf_zero_mps": csf_zero.tolist(),
        # the distance from which on the reversal sets in below eq. 2's speed limit ...
        "reversal_within_eq2_from_m": _from_on(fine, below_eq2),
        # ... and below the speed the controllers scale relative velocities to
        "reversal_within_cap_from_m": _from_on(fine, below_cap),
    }


def _grid(field: SafetyField, w_out: np.ndarray, half: float, cfg: GradientConfig) -> dict:
    nd, ns = cfg.grid
    d = np.linspace(half + 0.005, cfg.distance_max_m, nd)
    s = np.linspace(0.0, cfg.speed_max_mps, ns)
    D, S = np.meshgrid(d, s, indexing="ij")
    R = (D.reshape(-1, 1) * w_out)
    V = -(S.reshape(-1, 1) * w_out)
    g = field.gradient(R, V)
    radial = (g * w_out).sum(axis=1).reshape(D.shape)
    csf = field.value(R, V).reshape(D.shape)
    return {"distance_m": d.tolist(), "speed_mps": s.tolist(),
            "radial_gradient": radial.tolist(), "csf": csf.tolist()}


def run_gradient(cfg: GradientConfig = GradientConfig()) -> dict:
    """The reversal study (module docstring) as a JSON-ready dict.

    Keys: ``box_size_m``, ``gamma``, ``weighting``, ``trC``, ``lines`` (per direction:
    the threshold arrays, ``max_rel_diff`` of scan vs closed form,
    ``reversal_within_eq2_from_m``, ``reversal_within_cap_from_m``: the distance from
    which on, out to ``distance_max_m``, the threshold is below that speed limit, on a
    0.4 mm grid; None if not at ``distance_max_m``), ``grids`` (per direction),
    ``example`` (the worked point), ``max_rel_diff`` (over both lines), ``formula``.
    """
    field = SafetyField.box(np.asarray(cfg.box_size, float), cfg.gamma)
    half = {"across": cfg.box_size[0] / 2, "along": cfg.box_size[2] / 2}
    lines = {k: _line(field, w, half[k], cfg) for k, w in DIRECTIONS.items()}
    grids = {k: _grid(field, w, half[k], cfg) for k, w in DIRECTIONS.items()}
    r = cfg.example_distance_m * DIRECTIONS["across"]
    v = -cfg.example_speed_mps * DIRECTIONS["across"]
    g = field.gradient(r, v)
    example = {
        "direction": "across",
        "distance_m": cfg.example_distance_m,
        "speed_mps": cfg.example_speed_mps,
        "csf": field.value(r, v),
        "csf_static": field.value(r),
        "radial_gradient": float(g @ DIRECTIONS["across"]),
        "radial_gradient_static": float(field.gradient(r) @ DIRECTIONS["across"]),
        "eq2_bound": field.gamma_lower_bound(r, v),
        "reversal_speed_mps": gradient_reversal_speed(field, r),
        "evasive_displacement": field.evasive_displacement(r, v).tolist(),
    }
    diffs = [x["max_rel_diff"] for x in lines.values() if x["max_rel_diff"] is not None]
    return {
        "box_size_m": list(cfg.box_size),
        "gamma": cfg.gamma,
        "weighting": field.weighting,
        "trC": float(np.trace(field.cov)),
        "cov_diag": np.diag(field.cov).tolist(),
        "formula": "s* = 2 gamma |u| / (3 |u|^2 + tr C + 2 C_uu), u = r - m1, "
                   "C_uu = u_hat^T C u_hat (approach velocity -s u_hat)",
        "lines": lines,
        "grids": grids,
        "example": example,
        "max_rel_diff": max(diffs) if diffs else None,
    }
