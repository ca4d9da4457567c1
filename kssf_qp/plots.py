"""Plots of runs (matplotlib, PNG): what ``kssf-qp run`` / ``compare`` / ``reproduce`` write.

* :func:`plot_run`: ``distances.png`` (one curve per obstacle / human source, named in
  the legend, and the other-arm distance vs time), ``m_ee.png`` (m per arm and
  end-effector position vs time, as the paper's fig. 19), ``joint_velocities.png``
  (|qdot_i| / qdot_max_i vs time with the limit at 1, or qdot [rad/s] when no limits are
  known), ``safety_index.png`` (SF and ee errors vs time), ``tick_time.png`` (the control
  tick's wall time vs time and its histogram, with the period as deadline). Intervals in
  which the task of any arm is relaxed (m < 1, protective stops left out) are shaded in
  every time plot.
* :func:`plot_compare`: the controllers of one task overlaid: ``compare_distances.png``
  (smallest distance per source kind), ``compare_m.png``, ``compare_ee_error.png``,
  ``compare_joint_speed.png``, ``compare_tick_time.png`` (distribution of the tick time).
* :func:`plot_exp2`: increase of the minimum robot-obstacle distance vs approach speed,
  static (eq. 7) vs kinetostatic (eq. 6) field, beside the paper's numbers (sec. 4,
  experiment #2: +19.3 % kinetostatic vs +6.6 % static at the fast speed).

Figures are built with ``matplotlib.figure.Figure`` (no pyplot global state, no display
needed). Units: s, m, rad/s.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from kssf_qp.errors import ConfigError
from kssf_qp.sim.run_file import RunData, as_run

#: The paper's experiment #2 result at the fast speed [%] (sec. 4).
PAPER_EXP2_PCT = {"static": 6.6, "kinetostatic": 19.3}

DIST_KEYS = (
    ("d_human", "human"),
    ("d_obstacle", "obstacle"),
    ("d_self", "other arm"),
)
DPI = 110
#: colour of the shaded relaxed intervals (m < 1)
RELAXED_RGBA = (1.0, 0.55, 0.0, 0.15)


def _out_dir(out_dir: str | Path) -> Path:
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    return out


def _save(fig: Figure, path: Path) -> Path:
    fig.tight_layout()
    fig.savefig(path, dpi=DPI, bbox_inches="tight", pad_inches=0.1)
    return path


def _no_data(ax, what: str) -> None:
    ax.text(0.5, 0.5, f"no {what} in this run", ha="center", va="center", transform=ax.transAxes)


def _speed_ratio(run: RunData, qdot_max: np.ndarray | None) -> np.ndarray | None:
    lim = qdot_max if qdot_max is not None else run.qdot_max
    if lim is None:
        return None
    lim = np.asarray(lim, dtype=float).reshape(-1)
    if lim.shape != (run.qdot.shape[1],) or np.any(~np.isfinite(lim)) or np.any(lim <= 0):
        raise ConfigError(
            "qdot_max", f"must be {run.qdot.shape[1]} finite numbers > 0 [rad/s], got {lim}"
        )
    return np.abs(run.qdot) / lim


def relaxed_intervals(run: RunData) -> list[tuple[float, float]]:
    """``[(t_start, t_end), ...]`` [s] where m < 1 on any arm (ticks with a protective stop
    left out, as in the metrics); each interval spans its samples plus one period."""
    relaxed = (run.m < 1.0).any(axis=1) & ~run.stopped if run.m.size else np.zeros(0, bool)
    if not relaxed.any():
        return []
    t = run.t
    dt = run.period_s or (float(np.median(np.diff(t))) if t.size > 1 else 0.0)
    edges = np.diff(np.concatenate(([0], relaxed.astype(np.int8), [0])))
    starts, ends = np.flatnonzero(edges == 1), np.flatnonzero(edges == -1) - 1
    return [(float(t[a]), float(t[b] + dt)) for a, b in zip(starts, ends, strict=True)]


def _shade(axes, spans: list[tuple[float, float]]) -> None:
    """Shade the relaxed intervals on every axis; the first axis' legend names them."""
    for i, ax in enumerate(axes):
        for k, (a, b) in enumerate(spans):
            label = "relaxed (m < 1)" if (i == 0 and k == 0) else None
            ax.axvspan(a, b, color=RELAXED_RGBA, lw=0, label=label, zorder=0)


def _source_curves(run: RunData) -> list[tuple[str, np.ndarray]]:
    """``(label, d (T,))`` per obstacle / human source measured in the run, then the
    other-arm distance."""
    out = []
    for j, src in enumerate(run.sources):
        d = run.d_source[:, j]
        if src.kind in ("obstacle", "human") and np.any(np.isfinite(d)):
            out.append((f"{src.name} ({src.kind})", d))
    if np.any(np.isfinite(run.d_self)):
        out.append(("other arm", run.d_self))
    return out


def _joint_names(run: RunData) -> list[str]:
    names = run.meta.get("joint_names")
    n = run.qdot.shape[1]
    if isinstance(names, list) and len(names) == n:
        return [str(x) for x in names]
    return [f"q{i}" for i in range(n)]


def plot_run(
    run: RunData | dict | str | Path,
    out_dir: str | Path,
    *,
    qdot_max: np.ndarray | None = None,
    prefix: str = "",
) -> list[Path]:
    """Write the PNGs of one run into ``out_dir``; returns their paths.

    ``run``: a RunData, a ``run.npz`` path or a dict of its arrays and ``meta``.
    ``qdot_max`` (n,) [rad/s] overrides the run meta's ``qdot_max``.
    """
    run = as_run(run)
    out = _out_dir(out_dir)
    t = run.t
    title = f"{run.meta.get('task', '')} [{run.label}]".strip()
    paths = []

    spans = relaxed_intervals(run)
    paths.append(_save(distance_figure(run, title, spans), out / f"{prefix}distances.png"))

    arms = [a.name for a in run.arms]
    fig = Figure(figsize=(8, 3 + 2.5 * len(arms)))
    ax = fig.add_subplot(1 + len(arms), 1, 1)
    for ai, name in enumerate(arms):
        ax.plot(t, run.m[:, ai], label=name)
    ax.set_ylim(-0.05, 1.05)
    ax.set_ylabel("m")
    ax.set_title(f"relaxation m and end-effector position (cf. fig. 19) -- {title}")
    ax.grid(True, alpha=0.3)
    for ai, name in enumerate(arms):
        axe = fig.add_subplot(1 + len(arms), 1, 2 + ai, sharex=ax)
        for c, lab in enumerate("xyz"):
            axe.plot(t, run.ee_pos[:, ai, c], label=lab)
        axe.set_ylabel(f"{name} EE [m]")
        axe.legend(loc="best", ncol=3)
        axe.grid(True, alpha=0.3)
    _shade(fig.axes, spans)
    fig.axes[0].legend(loc="best")
    fig.axes[-1].set_xlabel("t [s]")
    paths.append(_save(fig, out / f"{prefix}m_ee.png"))

    fig = Figure(figsize=(10, 4.5))
    ax = fig.add_subplot(1, 1, 1)
    ratio = _speed_ratio(run, qdot_max)
    names = _joint_names(run)
    y = ratio if ratio is not None else run.qdot
    for j in range(y.shape[1]):
        ax.plot(t, y[:, j], lw=0.9, label=names[j])
    if ratio is not None:
        ax.axhline(1.0, color="r", ls="--", lw=1.2, label="limit")
        ax.set_ylabel("|qdot| / qdot_max")
    else:
        ax.set_ylabel("qdot [rad/s]  (no limits in the run)")
    ax.set_xlabel("t [s]")
    ax.set_title(f"joint velocities -- {title}")
    ax.grid(True, alpha=0.3)
    _shade([ax], spans)
    ax.legend(loc="center left", bbox_to_anchor=(1.01, 0.5), ncol=1 + y.shape[1] // 12, fontsize=7)
    paths.append(_save(fig, out / f"{prefix}joint_velocities.png"))

    fig = Figure(figsize=(8, 5))
    ax = fig.add_subplot(2, 1, 1)
    for ai, name in enumerate(arms):
        ax.plot(t, run.sf[:, ai], label=name)
    ax.set_ylabel("SF = sum |dp0|")
    ax.set_title(f"safety index and task errors -- {title}")
    ax.legend(loc="best")
    ax.grid(True, alpha=0.3)
    ax2 = fig.add_subplot(2, 1, 2, sharex=ax)
    for ai, name in enumerate(arms):
        ax2.plot(t, 1e3 * run.ee_pos_err[:, ai], label=f"{name} position [mm]")
        ax2.plot(t, np.degrees(run.ee_rot_err[:, ai]), ls="--", label=f"{name} orientation [deg]")
    ax2.set_xlabel("t [s]")
    ax2.set_ylabel("EE error")
    ax2.grid(True, alpha=0.3)
    _shade([ax, ax2], spans)
    ax.legend(loc="best")
    ax2.legend(loc="best", fontsize=7)
    paths.append(_save(fig, out / f"{prefix}safety_index.png"))
    paths.append(_save(tick_time_figure(run, title, spans), out / f"{prefix}tick_time.png"))
    return paths


def distance_figure(run: RunData, title: str, spans) -> Figure:
    """Distance to each obstacle / human source (legend: name, kind, minimum) and to the
    other arm vs t, relaxed intervals ``spans`` shaded."""
    fig = Figure(figsize=(8, 4))
    ax = fig.add_subplot(1, 1, 1)
    curves = _source_curves(run)
    _shade([ax], spans)
    for label, d in curves:
        ok = np.isfinite(d)
        ax.plot(run.t[ok], d[ok], label=f"{label}: min {np.nanmin(d):.3f} m")
    if curves:
        ax.legend(loc="center left", bbox_to_anchor=(1.01, 0.5), fontsize=8)
        ax.axhline(0.0, color="k", lw=0.8)
    else:
        _no_data(ax, "distances")
    ax.set_xlabel("t [s]")
    ax.set_ylabel("distance [m]")
    ax.set_title(f"robot distances -- {title}")
    ax.grid(True, alpha=0.3)
    return fig


def tick_time_figure(run: RunData, title: str, spans) -> Figure:
    """Tick wall time vs t (deadline = the period) above its histogram."""
    fig = Figure(figsize=(8, 5.5))
    ax = fig.add_subplot(2, 1, 1)
    ax2 = fig.add_subplot(2, 1, 2)
    us = run.tick_us
    ok = np.isfinite(us)
    if not ok.any():
        _no_data(ax, "tick times")
        return fig
    period_us = 1e6 * run.period_s if run.period_s else None
    _shade([ax], spans)
    ax.plot(run.t[ok], us[ok], lw=0.6, color="C0", label="tick")
    med, p99 = float(np.median(us[ok])), float(np.percentile(us[ok], 99))
    ax.axhline(med, color="C2", lw=1.0, label=f"median {med:.0f} us")
    ax.axhline(p99, color="C1", lw=1.0, ls="--", label=f"p99 {p99:.0f} us")
    if period_us is not None:
        late = ok & (us > period_us)
        ax.axhline(period_us, color="r", lw=1.2, label=f"period {period_us:.0f} us")
        if late.any():
            ax.plot(run.t[late], us[late], "rx", ms=4, label=f"over the period: {late.sum()}")
    ax.set_yscale("log")
    ax.set_xlabel("t [s]")
    ax.set_ylabel("tick wall time [us]")
    ax.set_title(f"control tick time -- {title}")
    ax.grid(True, alpha=0.3, which="both")
    ax.legend(loc="center left", bbox_to_anchor=(1.01, 0.5), fontsize=8)
    hi = max(float(us[ok].max()), period_us or 0.0)
    bins = np.geomspace(max(float(us[ok].min()), 1e-3), hi * 1.05, 60)
    ax2.hist(us[ok], bins=bins, color="C0")
    if period_us is not None:
        ax2.axvline(period_us, color="r", lw=1.2, label="period")
        ax2.legend(loc="best", fontsize=8)
    ax2.set_xscale("log")
    ax2.set_yscale("log")
    ax2.set_xlabel("tick wall time [us]")
    ax2.set_ylabel("ticks")
    ax2.grid(True, alpha=0.3, which="both")
    return fig


#: line styles of the compared controllers, in order: later ones dashed and thinner, so a
#: controller whose curve coincides with an earlier one's stays visible on top of it
_COMPARE_STYLES = ({"ls": "-", "lw": 2.4}, {"ls": "--", "lw": 1.6}, {"ls": ":", "lw": 1.8},
                   {"ls": "-.", "lw": 1.3})


def _style(i: int) -> dict:
    return _COMPARE_STYLES[i % len(_COMPARE_STYLES)]


def plot_compare(
    runs: Mapping[str, RunData | dict | str | Path],
    out_dir: str | Path,
    *,
    qdot_max: np.ndarray | None = None,
) -> list[Path]:
    """Overlay several controllers' runs of one task (name -> run); returns the PNG paths."""
    if not runs:
        raise ConfigError("runs", "must hold at least one named run")
    rr = {str(k): as_run(v) for k, v in runs.items()}
    out = _out_dir(out_dir)
    first = next(iter(rr.values()))
    task = first.meta.get("task", "")
    paths = []

    kinds = [
        (k, lab)
        for k, lab in DIST_KEYS
        if any(np.any(np.isfinite(getattr(r, k))) for r in rr.values())
    ]
    fig = Figure(figsize=(8, 2.2 + 2.3 * max(1, len(kinds))))
    if not kinds:
        _no_data(fig.add_subplot(1, 1, 1), "distances")
    for i, (key, label) in enumerate(kinds):
        ax = fig.add_subplot(len(kinds), 1, i + 1)
        for ci, (name, r) in enumerate(rr.items()):
            d = getattr(r, key)
            if np.any(np.isfinite(d)):
                ax.plot(r.t, d, label=f"{name} (min {np.nanmin(d):.3f} m)", **_style(ci))
        ax.axhline(0.0, color="k", lw=0.8)
        ax.set_ylabel(f"{label} [m]")
        ax.legend(loc="best", fontsize=8)
        ax.grid(True, alpha=0.3)
        if i == 0:
            ax.set_title(f"distances, controllers compared -- {task}")
    fig.axes[-1].set_xlabel("t [s]")
    paths.append(_save(fig, out / "compare_distances.png"))

    arms = [a.name for a in first.arms]
    for fname, attr, ylabel, scale in (
        ("compare_m.png", "m", "m", 1.0),
        ("compare_ee_error.png", "ee_pos_err", "EE position error [mm]", 1e3),
    ):
        fig = Figure(figsize=(8, 1.5 + 2.5 * len(arms)))
        for ai, arm in enumerate(arms):
            ax = fig.add_subplot(len(arms), 1, ai + 1)
            for ci, (name, r) in enumerate(rr.items()):
                arr = getattr(r, attr)
                if ai < arr.shape[1]:
                    ax.plot(r.t, scale * arr[:, ai], label=name, **_style(ci))
            ax.set_ylabel(f"{arm}: {ylabel}")
            ax.legend(loc="best", fontsize=8)
            ax.grid(True, alpha=0.3)
            if ai == 0:
                ax.set_title(f"{ylabel}, controllers compared -- {task}")
        fig.axes[-1].set_xlabel("t [s]")
        paths.append(_save(fig, out / fname))

    fig = Figure(figsize=(8, 4))
    ax = fig.add_subplot(1, 1, 1)
    any_lim = False
    for ci, (name, r) in enumerate(rr.items()):
        ratio = _speed_ratio(r, qdot_max)
        if ratio is not None:
            any_lim = True
            ax.plot(r.t, ratio.max(axis=1), label=name, **_style(ci))
        else:
            ax.plot(r.t, np.abs(r.qdot).max(axis=1), label=f"{name} [rad/s]", **_style(ci))
    if any_lim:
        ax.axhline(1.0, color="r", ls="--", lw=1.2, label="limit")
    ax.set_ylabel("max_i |qdot_i| / qdot_max_i" if any_lim else "max_i |qdot_i| [rad/s]")
    ax.set_xlabel("t [s]")
    ax.set_title(f"joint speed vs limits, controllers compared -- {task}")
    ax.legend(loc="best", fontsize=8)
    ax.grid(True, alpha=0.3)
    paths.append(_save(fig, out / "compare_joint_speed.png"))

    fig = Figure(figsize=(8, 4))
    ax = fig.add_subplot(1, 1, 1)
    for ci, (name, r) in enumerate(rr.items()):
        us = np.sort(r.tick_us[np.isfinite(r.tick_us)])
        if us.size:
            frac = np.arange(1, us.size + 1) / us.size
            ax.plot(us, frac, label=f"{name}: median {np.median(us):.0f} us", **_style(ci))
    if first.period_s:
        ax.axvline(1e6 * first.period_s, color="r", lw=1.2, label="period")
    ax.set_xscale("log")
    ax.set_xlabel("tick wall time [us]")
    ax.set_ylabel("fraction of ticks <= x")
    ax.set_title(f"control tick time, controllers compared -- {task}")
    ax.legend(loc="best", fontsize=8)
    ax.grid(True, alpha=0.3, which="both")
    paths.append(_save(fig, out / "compare_tick_time.png"))
    return paths


def plot_exp2(
    speeds_mps: Sequence[float],
    static_increase_pct: Sequence[float],
    kinetostatic_increase_pct: Sequence[float],
    out_path: str | Path,
) -> Path:
    """Increase of the minimum robot-obstacle distance [%] vs approach speed [m/s].

    One entry per speed in each list; the paper's fast-speed result is drawn at the
    fastest speed for comparison. Returns the PNG path.
    """
    v = np.asarray(speeds_mps, dtype=float).reshape(-1)
    s = np.asarray(static_increase_pct, dtype=float).reshape(-1)
    k = np.asarray(kinetostatic_increase_pct, dtype=float).reshape(-1)
    if v.size == 0 or s.shape != v.shape or k.shape != v.shape:
        raise ConfigError(
            "exp2",
            f"speeds, static and kinetostatic must be equal-length non-empty lists, got "
            f"{v.size}, {s.size}, {k.size}",
        )
    if not (np.all(np.isfinite(v)) and np.all(np.isfinite(s)) and np.all(np.isfinite(k))):
        raise ConfigError("exp2", "speeds and increases must be finite numbers")
    out = Path(out_path)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig = Figure(figsize=(7, 4.2))
    ax = fig.add_subplot(1, 1, 1)
    ax.plot(v, s, "o-", label="static field (eq. 7), this simulation")
    ax.plot(v, k, "s-", label="kinetostatic field (eq. 6), this simulation")
    vf = float(v.max())
    ax.plot(
        [vf],
        [PAPER_EXP2_PCT["static"]],
        "o",
        mfc="none",
        ms=11,
        mew=2,
        color="C0",
        label=f"paper, static (+{PAPER_EXP2_PCT['static']} %)",
    )
    ax.plot(
        [vf],
        [PAPER_EXP2_PCT["kinetostatic"]],
        "s",
        mfc="none",
        ms=11,
        mew=2,
        color="C1",
        label=f"paper, kinetostatic (+{PAPER_EXP2_PCT['kinetostatic']} %)",
    )
    ax.set_xlabel("peak approach speed [m/s]")
    ax.set_ylabel("increase of min robot-obstacle distance [%]")
    ax.set_title("experiment #2: faster human arm, static vs kinetostatic field")
    ax.grid(True, alpha=0.3)
    ax.legend(loc="best", fontsize=8)
    return _save(fig, out)
