"""Figures of the paper reproductions (matplotlib, PNG), drawn from their JSON results.

* :func:`plot_gradient_reversal`: the reversal region over (distance, approach speed)
  for the forearm box (:mod:`kssf_qp.reproduce.gradient`);
* :func:`plot_exp2_profiles`: experiment #2 like the paper's fig. 16 -- the forearm's
  speed, the end effector's speed and the robot-forearm distance over time, per peak
  speed, static field beside kinetostatic (:mod:`kssf_qp.reproduce.exp2`);
* :func:`plot_fig5`: off-line time against the number of triangles and the on-line time
  of one evaluation, beside the paper's 0.9 us (:mod:`kssf_qp.reproduce.fig5`).

Each takes the result dict its module returns and an output path; returns the path.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib.colors import ListedColormap
from matplotlib.figure import Figure

from kssf_qp.plots import _save


def _out(path: str | Path) -> Path:
    p = Path(path)
    p.parent.mkdir(parents=True, exist_ok=True)
    return p


def plot_gradient_reversal(res: dict, out_path: str | Path) -> Path:
    """Two panels (approach across / along the forearm): where the radial gradient is
    negative with CSF > 0 (red), where CSF <= 0 (grey), the closed-form threshold (black),
    the scanned thresholds (dots), eq. 2's speed limit and the controllers' cap."""
    fig = Figure(figsize=(11, 4.6))
    cmap = ListedColormap(["white", "#f4a6a6", "#bdbdbd"])
    for i, key in enumerate(("across", "along")):
        ax = fig.add_subplot(1, 2, i + 1)
        g, ln = res["grids"][key], res["lines"][key]
        d, s = np.asarray(g["distance_m"]), np.asarray(g["speed_mps"])
        radial, csf = np.asarray(g["radial_gradient"]), np.asarray(g["csf"])
        cls = np.where(csf <= 0, 2, np.where(radial < 0, 1, 0))
        ax.pcolormesh(d, s, cls.T, cmap=cmap, vmin=0, vmax=2, shading="nearest",
                      rasterized=True)
        ld = np.asarray(ln["distance_m"])
        ax.plot(ld, ln["closed_form_mps"], "k-", lw=2, label="closed form s* (reversal)")
        ax.plot(ld, ln["scan_mps"], "o", ms=4, mfc="none", color="C3",
                label="scan of the field (sign change)")
        ax.plot(ld, ln["eq2_mps"], "--", color="C0", label="eq. 2: gamma / max |r_s - r|")
        ax.plot(ld, ln["evasion_cap_mps"], ":", color="C2", lw=2,
                label="controllers' cap gamma / (|u| + R)")
        ax.axhline(2.5, color="0.4", lw=0.8)
        ax.text(d[-1], 2.55, "2.5 m/s (sec. 4.1)", ha="right", va="bottom", fontsize=8)
        ax.set_xlim(0.0, d[-1])
        ax.set_ylim(s[0], s[-1])
        half = d[0] - (d[1] - d[0]) / 2
        ax.axvspan(0.0, half, color="0.85")
        ax.set_xlabel("distance |u| of the point from the box centre [m]")
        ax.set_ylabel("approach speed [m/s]")
        axis = "x, across the forearm" if key == "across" else "z, along the forearm"
        ax.set_title(f"approach along box {axis}", fontsize=10)
        if i == 0:
            ax.legend(loc="upper right", fontsize=7.5, framealpha=0.9)
    box = "x".join(f"{x:g}" for x in res["box_size_m"])
    fig.suptitle(f"forearm box {box} m, gamma {res['gamma']:g}: red = gradient points toward "
                 f"the box although CSF > 0; grey = CSF <= 0", fontsize=10)
    return _save(fig, _out(out_path))


def plot_exp2_profiles(res: dict, out_path: str | Path) -> Path:
    """3 x 2 panels like fig. 16: rows forearm speed, end-effector speed, distance;
    columns static field (eq. 7) and kinetostatic field (eq. 6); one colour per peak
    speed; the frozen robot's distance dotted grey."""
    prof = res["profiles"]
    fig = Figure(figsize=(11, 8.5))
    axes = [[fig.add_subplot(3, 2, 2 * r + c + 1) for c in range(2)] for r in range(3)]
    for i in range(len(res["speeds_mps"])):
        color = f"C{i}"
        for c, mode in enumerate(("static", "kinetostatic")):
            p = prof[mode][i]
            t = np.asarray(p["t"])
            axes[0][c].plot(t, p["box_speed_mps"], color=color,
                            label=f"{res['reached_speeds_mps'][i]:.2f} m/s")
            axes[1][c].plot(t, p["ee_speed_mps"], color=color)
            axes[2][c].plot(t, np.asarray(p["distance_m"]) * 100, color=color)
            f = prof["frozen"][i]
            axes[2][c].plot(f["t"], np.asarray(f["distance_m"]) * 100, ":", color=color,
                            lw=1)
    titles = {0: "static field (eq. 7)", 1: "kinetostatic field (eq. 6)"}
    for c in range(2):
        axes[0][c].set_title(titles[c])
        axes[0][c].set_ylabel("forearm speed [m/s]")
        axes[1][c].set_ylabel("right end-effector speed [m/s]")
        axes[2][c].set_ylabel("robot-forearm distance [cm]")
        axes[2][c].set_xlabel("t [s]")
        axes[2][c].set_ylim(bottom=0.0, top=min(40.0, axes[2][c].get_ylim()[1]))
        for r in range(3):
            axes[r][c].grid(True, alpha=0.3)
    axes[0][0].legend(loc="upper right", fontsize=8, title="peak speed reached")
    axes[2][0].text(0.02, 0.03, "dotted: robot frozen (no evasion)", fontsize=8,
                    transform=axes[2][0].transAxes)
    fig.suptitle(f"experiment #2 ({res['controller']}), like the paper's fig. 16", fontsize=11)
    return _save(fig, _out(out_path))


def plot_fig5(res: dict, out_path: str | Path) -> Path:
    """(a) off-line time [s] vs triangles N (log-log, with a + b N over the fitted range), the
    paper's range of N shaded; (b) on-line time of one ``value(r, v)`` [us] vs N with
    the paper's 0.9 us."""
    rows = res["offline"]
    n = np.array([r["triangles"] for r in rows], float)
    t = np.array([r["seconds"] for r in rows])
    on = np.array([r["online_value_us"] for r in rows])
    fig = Figure(figsize=(11, 4.2))
    ax = fig.add_subplot(1, 2, 1)
    ax.loglog(n, t, "o-", color="C3", label="off-line: SafetyField.from_mesh (median)")
    fit = res["fit"]
    nn = np.logspace(np.log10(fit["min_triangles"]), np.log10(n.max()), 50)  # fitted range
    ax.loglog(nn, fit["a_s"] + fit["b_s_per_triangle"] * nn, "--", color="C0",
              label=f"linear fit a + b N (b = {fit['b_s_per_triangle'] * 1e9:.1f} ns)")
    lo, hi = res["paper"]["triangles_range"]
    ax.axvspan(lo, hi, color="0.9", label="paper's range of N (12 to 10,662)")
    ax.set_xlabel("triangles N")
    ax.set_ylabel("off-line time [s]")
    ax.set_title("(a) off-line coefficients, O(N)")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8, loc="upper left")
    ax = fig.add_subplot(1, 2, 2)
    ax.semilogx(n, on, "o", color="C3", label="this machine: value(r, v), one point")
    ax.axhline(res["paper"]["online_us"], color="k", ls="--",
               label=f"paper: approx. {res['paper']['online_us']} us (i7-4650U)")
    ax.set_ylim(0.0, max(2.0, 1.3 * float(on.max())))
    ax.set_xlabel("triangles N")
    ax.set_ylabel("on-line time [us]")
    ax.set_title("(b) on-line evaluation, independent of N")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8, loc="lower right")
    fig.suptitle("fig. 5: field computation times (medians; shared machine)", fontsize=11)
    return _save(fig, _out(out_path))
