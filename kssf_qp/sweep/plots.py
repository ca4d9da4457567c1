"""A sweep's plots (matplotlib ``Figure``, PNG, no pyplot state).

* ``clearance.png``: the distribution of the runs' clearance per controller (empirical
  CDF; the fraction left of 0 is the contact rate);
* ``contact_rate_vs_speed.png``: contact rate per approach-speed band and controller
  (families with a speed);
* ``ee_error_vs_clearance.png``: each run's largest end-effector error against its
  clearance, per controller (what the safety costs the task).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from kssf_qp.sweep.summary import band_label, clearance

_STYLES = ("-", "--", "-.", ":")


def plot_sweep(spec, rows: list[dict], out: Path) -> list[Path]:
    """Write the sweep's plots into ``out``; returns their paths."""
    out = Path(out)
    names = list(spec.controllers)
    ok = [r for r in rows if not r.get("error") and clearance(r) is not None]
    if not ok:
        return []
    paths = []

    fig = Figure(figsize=(6.4, 4.0))
    ax = fig.add_subplot()
    for k, n in enumerate(names):
        c = np.sort([clearance(r) for r in ok if r["controller"] == n]) * 100
        if c.size:
            ax.step(c, np.arange(1, c.size + 1) / c.size, where="post", label=n,
                    linestyle=_STYLES[k % len(_STYLES)])
    ax.axvline(0.0, color="k", lw=0.8)
    ax.set_xlabel("clearance: smallest distance to the source [cm] (< 0: contact)")
    ax.set_ylabel("fraction of runs")
    ax.set_title(f"{spec.name}: clearance per controller")
    ax.legend()
    paths.append(_save(fig, out / "clearance.png"))

    if any(r.get("family.speed_mps") is not None for r in ok):
        bands = spec.speed_bands
        labels = [band_label(b - 1e-9, bands) for b in bands] + [band_label(bands[-1], bands)]
        fig = Figure(figsize=(6.4, 4.0))
        ax = fig.add_subplot()
        width = 0.8 / len(names)
        for k, n in enumerate(names):
            rates, counts = [], []
            for lab in labels:
                g = [r for r in ok if r["controller"] == n and r.get("family.speed_mps")
                     is not None and band_label(r["family.speed_mps"], bands) == lab]
                hit = sum(clearance(r) < 0 for r in g)
                rates.append(hit / len(g) if g else np.nan)
                counts.append(f"{hit}/{len(g)}" if g else "no runs")
            x = np.arange(len(labels)) + (k - (len(names) - 1) / 2) * width
            ax.bar(x, rates, width, label=n)
            for xi, rate, txt in zip(x, rates, counts, strict=True):  # 0 % vs an empty band
                ax.text(xi, (0.0 if np.isnan(rate) else rate) + 0.02, txt, rotation=90,
                        ha="center", va="bottom", fontsize=7)
        ax.set_xticks(np.arange(len(labels)), labels)
        ax.set_ylim(0, 1.4)
        ax.set_yticks(np.linspace(0.0, 1.0, 6))
        ax.set_xlabel("peak approach speed [m/s]")
        ax.set_ylabel("contact rate")
        ax.set_title(f"{spec.name}: contact rate vs approach speed (contacts/runs)")
        ax.legend(loc="upper left", ncols=len(names), fontsize=8)
        paths.append(_save(fig, out / "contact_rate_vs_speed.png"))

    fig = Figure(figsize=(6.4, 4.0))
    ax = fig.add_subplot()
    markers = ("o", "s", "^", "x")
    for k, n in enumerate(names):
        g = [r for r in ok if r["controller"] == n and r.get("ee_position_error_max_m")
             is not None]
        ax.scatter([clearance(r) * 100 for r in g],
                   [r["ee_position_error_max_m"] * 100 for r in g], s=8, alpha=0.6,
                   marker=markers[k % len(markers)], label=n)
    ax.axvline(0.0, color="k", lw=0.8)
    ax.set_xlabel("clearance [cm]")
    ax.set_ylabel("largest end-effector error [cm]")
    ax.set_title(f"{spec.name}: end-effector error vs clearance")
    ax.legend()
    paths.append(_save(fig, out / "ee_error_vs_clearance.png"))
    return paths


def _save(fig: Figure, path: Path) -> Path:
    fig.savefig(path, dpi=110, bbox_inches="tight")
    return path
