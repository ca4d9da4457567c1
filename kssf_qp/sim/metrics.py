"""Per-run metrics, computed from the recorded time series of a run.

Every metric has a fixed name (the keys of :data:`METRIC_NAMES`); one that does not apply
to a run (no human in the scene, a controller without relaxation) is ``None`` -- never a
made-up number.

=============================  =============================================================
``min_distance_human_m``       smallest coal distance robot collision model <-> human boxes
``min_distance_obstacle_m``    same, against obstacles (boxes and meshes)
``min_distance_self_m``        smallest distance between the two arms (excluded pairs aside)
``ee_position_error_max_m``    largest |p_desired - p| over arms and ticks (desired = task)
``ee_position_error_rms_m``    root mean square of the same over all arms and ticks
``ee_orientation_error_max_rad`` largest rotation angle between desired and actual EE frames
``joint_position_violations``  ticks with any q outside [q_min, q_max]
``joint_velocity_violations``  ticks with any |qdot| above qdot_max
``tick_us_median/p99/max``     wall time of one control tick [us]: kinematics, sources, field,
                               controller (not the simulator's integration or ground truth)
``deadline_misses``            ticks whose compute time exceeded the control period
``relaxation_min_m``           smallest relaxation scalar m over arms and ticks (ticks with a
                               protective stop left out)
``relaxed_time_s``             time with m < 1 on any arm [s] (same ticks)
``protective_stops``           ticks on which the fail-safe commanded qdot = 0
``nonfinite_commands``         ticks on which the controller returned a non-finite qdot
``constraint_slack_ticks``     ticks on which the hard safety rows had to be softened (no
                               command in the box met them all; hqp with constraints)
``constraint_slack_max``       the largest softening of a row [m/s for distance rows]
``constraint_fallbacks``       ticks on which the solve with safety rows failed and the last
                               command scaled into the box was sent (not a stop)
``escape_ticks``               ticks on which hqp's escape planner sent its motion instead of
                               the command (hqp with escape enabled)
``ticks``, ``duration_s``      number of ticks and simulated time [s]
=============================  =============================================================
"""

from __future__ import annotations

import math

import numpy as np

METRIC_NAMES = (
    "min_distance_human_m",
    "min_distance_obstacle_m",
    "min_distance_self_m",
    "ee_position_error_max_m",
    "ee_position_error_rms_m",
    "ee_orientation_error_max_rad",
    "joint_position_violations",
    "joint_velocity_violations",
    "tick_us_median",
    "tick_us_p99",
    "tick_us_max",
    "deadline_misses",
    "relaxation_min_m",
    "relaxed_time_s",
    "protective_stops",
    "nonfinite_commands",
    "constraint_slack_ticks",
    "constraint_slack_max",
    "constraint_fallbacks",
    "escape_ticks",
    "ticks",
    "duration_s",
)

#: Relative slack on limit checks: floating-point round-off of q += qdot dt at a bound.
LIMIT_TOL = 1e-9


def _nanmin_or_none(x: np.ndarray) -> float | None:
    x = np.asarray(x, dtype=float)
    if x.size == 0 or not np.isfinite(x).any():
        return None
    return float(np.nanmin(x))


def compute_metrics(run: dict, *, q_min, q_max, qdot_max, period_s: float,
                    has_relaxation: bool, has_constraints: bool = False,
                    has_escape: bool = False) -> dict:
    """Metrics of one run from its arrays (the keys of a ``run.npz``, see recorder)."""
    q, qdot = run["q"], run["qdot"]
    ticks = int(q.shape[0])
    tick_us = np.asarray(run["tick_us"], dtype=float)
    span = (np.asarray(q_max) - np.asarray(q_min))
    tol_q = LIMIT_TOL * np.maximum(span, 1.0)
    pos_viol = ((q < q_min - tol_q) | (q > q_max + tol_q)).any(axis=1)
    vel_viol = (np.abs(qdot) > np.asarray(qdot_max) * (1 + LIMIT_TOL)).any(axis=1)
    pos_err = np.asarray(run["ee_pos_err"], dtype=float)
    rot_err = np.asarray(run["ee_rot_err"], dtype=float)
    # m of a protectively stopped tick is not the relaxation's: leave those ticks out
    m = np.asarray(run["m"], dtype=float)[~np.asarray(run["stopped"], dtype=bool)]
    # the constraint metrics apply to controllers with hard safety rows (hqp)
    cons = has_constraints and "slack" in run
    slack = np.asarray(run["slack"], dtype=float) if cons else None
    metrics = {
        "min_distance_human_m": _nanmin_or_none(run["d_human"]),
        "min_distance_obstacle_m": _nanmin_or_none(run["d_obstacle"]),
        "min_distance_self_m": _nanmin_or_none(run["d_self"]),
        "ee_position_error_max_m": float(pos_err.max()) if pos_err.size else None,
        "ee_position_error_rms_m": (
            float(math.sqrt(np.mean(pos_err**2))) if pos_err.size else None
        ),
        "ee_orientation_error_max_rad": float(rot_err.max()) if rot_err.size else None,
        "joint_position_violations": int(pos_viol.sum()),
        "joint_velocity_violations": int(vel_viol.sum()),
        "tick_us_median": float(np.median(tick_us)) if ticks else None,
        "tick_us_p99": float(np.percentile(tick_us, 99)) if ticks else None,
        "tick_us_max": float(tick_us.max()) if ticks else None,
        "deadline_misses": int((tick_us > period_s * 1e6).sum()),
        "relaxation_min_m": (float(m.min()) if has_relaxation and m.size else None),
        "relaxed_time_s": (
            float((m < 1.0).any(axis=1).sum() * period_s) if has_relaxation and m.size else None
        ),
        "protective_stops": int(np.asarray(run["stopped"]).sum()),
        "nonfinite_commands": int(np.asarray(run["nonfinite"]).sum()),
        "constraint_slack_ticks": (int((slack > 0.0).sum()) if slack is not None else None),
        "constraint_slack_max": (float(slack.max()) if slack is not None and slack.size
                                 else None),
        "constraint_fallbacks": (int(np.asarray(run["fallback"]).sum()) if cons else None),
        "escape_ticks": int(np.asarray(run["escape"]).sum()) if has_escape else None,
        "ticks": ticks,
        "duration_s": float(ticks * period_s),
    }
    return metrics
