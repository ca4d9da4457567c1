"""A sweep's statistics: per controller, per approach-speed band, per aimed link, per
escape class of the aimed point (can it outrun the source along its path?) and speed band,
forced or not (is the box in contact in every pose the joints can reach by then? then no
controller avoids the contact), per robot link in contact, per grid cell.

The clearance of a run is its smallest ground-truth distance to any danger source (human
boxes and obstacles, :mod:`kssf_qp.sim.metrics`); a *contact* is a run whose clearance is
negative (the collision models interpenetrated). Besides the safety block below, every
metric of :data:`~kssf_qp.sim.metrics.METRIC_NAMES` that the rows hold (including metrics
added later, e.g. a controller's slack counters) is summarised as mean / p50 / min / max
over the runs in which it applies. Rows whose scenario failed (``error``) are counted,
not summarised.
"""

from __future__ import annotations

import itertools
import math
import re
from typing import Any

import numpy as np

from kssf_qp.sim.metrics import METRIC_NAMES


def clearance(row: dict) -> float | None:
    """The run's smallest distance to a human box or obstacle [m] (None: no source)."""
    vals = [row.get("min_distance_human_m"), row.get("min_distance_obstacle_m")]
    vals = [v for v in vals if v is not None]
    return min(vals) if vals else None


def _pct(values: list[float], q: float) -> float | None:
    return float(np.percentile(values, q)) if values else None


def _count(rows: list[dict], key: str) -> dict:
    vals = [r[key] for r in rows if r.get(key) is not None]
    return {"runs_with": int(sum(1 for v in vals if v > 0)), "total": int(sum(vals))}


def _metric_names(rows: list[dict]) -> list[str]:
    present = {k for r in rows for k, v in r.items() if v is not None}
    return [m for m in METRIC_NAMES if m in present]


def safety(rows: list[dict]) -> dict[str, Any]:
    """The safety block of a group of runs (one controller)."""
    ok = [r for r in rows if not r.get("error")]
    cl = [c for c in (clearance(r) for r in ok) if c is not None]
    contacts = sum(1 for c in cl if c < 0)
    ee = [r["ee_position_error_max_m"] for r in ok if r.get("ee_position_error_max_m")
          is not None]
    out: dict[str, Any] = {
        "runs": len(ok), "errors": len(rows) - len(ok),
        "contacts": contacts, "contact_rate": contacts / len(cl) if cl else None,
        "clearance_m": {"p5": _pct(cl, 5), "p50": _pct(cl, 50), "p95": _pct(cl, 95),
                        "min": min(cl) if cl else None},
        "worst_penetration_m": max(0.0, -min(cl)) if cl else None,
        "ee_position_error_max_m": {"p50": _pct(ee, 50), "p95": _pct(ee, 95),
                                    "max": max(ee) if ee else None},
        "joint_position_violations": _count(ok, "joint_position_violations"),
        "joint_velocity_violations": _count(ok, "joint_velocity_violations"),
        "protective_stops": _count(ok, "protective_stops"),
        "nonfinite_commands": _count(ok, "nonfinite_commands"),
        "deadline_misses": _count(ok, "deadline_misses"),
    }
    for key in ("constraint_slack_ticks",):
        if any(r.get(key) is not None for r in ok):
            out[key] = _count(ok, key)
    if any(r.get("constraint_slack_max") is not None for r in ok):
        s = [r["constraint_slack_max"] for r in ok if r.get("constraint_slack_max") is not None]
        out["constraint_slack_max"] = {"p95": _pct(s, 95), "max": max(s)}
    tick = [r["tick_us_median"] for r in ok if r.get("tick_us_median") is not None]
    p99 = [r["tick_us_p99"] for r in ok if r.get("tick_us_p99") is not None]
    out["tick_us"] = {"median_of_medians": _pct(tick, 50), "median_of_p99": _pct(p99, 50),
                      "max_of_p99": max(p99) if p99 else None}
    return out


def _brief(rows: list[dict]) -> dict[str, Any]:
    ok = [r for r in rows if not r.get("error")]
    cl = [c for c in (clearance(r) for r in ok) if c is not None]
    ee = [r["ee_position_error_max_m"] for r in ok if r.get("ee_position_error_max_m")
          is not None]
    contacts = sum(1 for c in cl if c < 0)
    return {"runs": len(ok), "contacts": contacts,
            "contact_rate": contacts / len(cl) if cl else None,
            "clearance_p5_m": _pct(cl, 5), "clearance_p50_m": _pct(cl, 50),
            "ee_position_error_max_p50_m": _pct(ee, 50)}


def _by(rows: list[dict], controllers, key_of) -> dict[str, dict]:
    groups: dict[str, list[dict]] = {}
    for r in rows:
        k = key_of(r)
        if k is not None:
            groups.setdefault(k, []).append(r)
    return {k: {n: _brief([r for r in g if r["controller"] == n]) for n in controllers}
            for k, g in groups.items()}


def _contacts_by_closest_link(rows: list[dict], names, spec) -> dict[str, dict]:
    """Per robot link in contact (``closest_link`` of the contact runs) and controller: the
    contacts, and with approach speeds, the contacts per speed band."""
    order = band_order(spec.speed_bands)
    speeds = any(r.get("family.speed_mps") is not None for r in rows)

    def empty() -> dict:
        return {"contacts": 0, **({"by_speed_band": dict.fromkeys(order, 0)} if speeds else {})}

    out: dict[str, dict] = {}
    for r in rows:
        c = None if r.get("error") else clearance(r)
        link = r.get("closest_link")
        if c is None or c >= 0 or link is None:
            continue
        cell = out.setdefault(link, {n: empty() for n in names})[r["controller"]]
        cell["contacts"] += 1
        if r.get("family.speed_mps") is not None:
            cell["by_speed_band"][band_label(r["family.speed_mps"], spec.speed_bands)] += 1
    return dict(sorted(out.items()))


#: the two classes of :func:`escape_label`
OUTRUN = ("aimed point can outrun the box", "aimed point cannot outrun it")


def escape_label(row: dict, bands) -> str | None:
    """``"<class>, <speed band>"``: whether the aimed point can move along the source's
    path faster than its peak speed (``family.escape_mps >= family.speed_mps``, at the
    initial posture within the joint speed limits), and the speed band; None without
    those columns."""
    e, v = row.get("family.escape_mps"), row.get("family.speed_mps")
    if e is None or v is None:
        return None
    return f"{OUTRUN[0] if e >= v else OUTRUN[1]}, {band_label(v, bands)}"


#: the two classes of :func:`forced_label`
FORCED = ("forced: the box is in contact in every pose the joints can reach by then",
          "not shown forced")


def forced_label(row: dict) -> str | None:
    """Whether the draw's contact is forced (``family.forced_link`` names a link that the
    box meets in every pose its joints can reach by then, :mod:`kssf_qp.sweep.forced`: no
    controller within the joint limits avoids it) or not
    shown so; None for rows without the column."""
    if "family.forced_link" not in row:
        return None
    return FORCED[0] if row["family.forced_link"] else FORCED[1]


def band_order(bands) -> list[str]:
    """The labels of the speed bands of ``bands`` (edges [m/s]), slowest first."""
    return [band_label(b - 1e-9, bands) for b in bands] + [band_label(bands[-1], bands)]


def band_label(speed: float, bands) -> str:
    """The speed band of ``speed`` [m/s]: ``"<0.5"``, ``"0.5-1"``, ..., ``">=1.5"``."""
    edges = list(bands)
    if speed < edges[0]:
        return f"<{edges[0]:g}"
    for lo, hi in itertools.pairwise(edges):
        if lo <= speed < hi:
            return f"{lo:g}-{hi:g}"
    return f">={edges[-1]:g}"


def summarize(spec, rows: list[dict]) -> dict[str, Any]:
    """The summary of a sweep's rows (``summary.json``)."""
    names = list(spec.controllers)
    per = {n: [r for r in rows if r["controller"] == n] for n in names}
    out: dict[str, Any] = {
        "sweep": spec.name, "sweep_file": str(spec.path), "seed": spec.seed,
        "scenarios": len({r["index"] for r in rows}), "scenarios_planned": spec.total,
        "controllers": {n: safety(per[n]) for n in names},
    }
    for n in names:
        ok = [r for r in per[n] if not r.get("error")]
        stats = {}
        for m in _metric_names(ok):
            v = [float(r[m]) for r in ok if r.get(m) is not None]
            stats[m] = {"mean": float(np.mean(v)), "p50": _pct(v, 50),
                        "min": float(min(v)), "max": float(max(v)), "runs": len(v)}
        out["controllers"][n]["metrics"] = stats
    if any(r.get("family.speed_mps") is not None for r in rows):
        bands = spec.speed_bands
        order = band_order(bands)
        got = _by(rows, names, lambda r: None if r.get("family.speed_mps") is None
                  else band_label(r["family.speed_mps"], bands))
        out["by_speed_band"] = {k: got[k] for k in order if k in got}
    if any(r.get("family.link") is not None for r in rows):
        out["by_link"] = dict(sorted(_by(rows, names, lambda r: r.get("family.link")).items()))
    if any(r.get("family.escape_mps") is not None and r.get("family.speed_mps") is not None
           for r in rows):
        got = _by(rows, names, lambda r: escape_label(r, spec.speed_bands))
        order = [f"{w}, {b}" for w in OUTRUN for b in band_order(spec.speed_bands)]
        out["by_escape"] = {k: got[k] for k in order if k in got}
    if any("family.forced_link" in r for r in rows):
        got = _by(rows, names, forced_label)
        out["by_forced"] = {k: got[k] for k in FORCED if k in got}
    if any(r.get("closest_link") is not None for r in rows):
        out["by_closest_link"] = _contacts_by_closest_link(rows, names, spec)
    if spec.grid:
        keys = list(spec.grid)
        out["by_grid_cell"] = _by(rows, names, lambda r: ", ".join(
            f"{k}={r.get(k)}" for k in keys))
    first = [r for r in per[names[0]] if "family.rejected" in r]
    if first:
        reasons = sorted({k for r in first for k in r if k.startswith("family.rejected.")})
        out["rejected_draws"] = {"total": int(sum(r["family.rejected"] for r in first)),
                                 **{k.split(".")[-1]: int(sum(r.get(k, 0) for r in first))
                                    for k in reasons}}
    errors = [r["error"] for r in rows if r.get("error")]
    out["errors"] = {"count": len(errors), "first": errors[0] if errors else None}
    return _finite(out)


def _finite(x: Any) -> Any:
    if isinstance(x, dict):
        return {k: _finite(v) for k, v in x.items()}
    if isinstance(x, list):
        return [_finite(v) for v in x]
    if isinstance(x, float) and not math.isfinite(x):
        return None
    return x


def _f(v: Any, scale: float = 1.0, digits: int = 1) -> str:
    if v is None:
        return "-"
    return f"{v * scale:.{digits}f}"


def _short_cell(cell: str) -> str:
    """``a.b.xi=0.5, a.b.d_s=0.03`` -> ``xi=0.5, d_s=0.03`` (each key path by its last
    part, where those are distinct; the JSON keeps the full key paths). Only the key paths
    before ``=`` are matched, so values with commas or dots stay as they are."""
    last = [m.group(1) for m in _KEY_PATH.finditer(cell)]
    return cell if len(set(last)) < len(last) else _KEY_PATH.sub(r"\1=", cell)


#: a dotted key path (``[i]`` indices allowed) ending in ``=``, its last part captured
_KEY_PATH = re.compile(r"(?:\w+(?:\[\d+\])*\.)+(\w+)=")


def markdown(summary: dict[str, Any]) -> str:
    """The summary as Markdown tables (for a README)."""
    names = list(summary["controllers"])
    lines = [f"**{summary['sweep']}**: {summary['scenarios']} scenarios x {len(names)} "
             f"controllers (seed {summary['seed']})", "",
             "| | " + " | ".join(f"`{n}`" for n in names) + " |",
             "|---|" + "---:|" * len(names)]

    def row(label, fn):
        lines.append(f"| {label} | " + " | ".join(fn(summary["controllers"][n])
                                                  for n in names) + " |")

    row("contacts", lambda s: f"{s['contacts']} / {s['runs']}")
    row("clearance p5 / p50 / p95 [cm]", lambda s: " / ".join(
        _f(s["clearance_m"][k], 100) for k in ("p5", "p50", "p95")))
    row("worst penetration [cm]", lambda s: _f(s["worst_penetration_m"], 100))
    row("EE error max, p50 / p95 [cm]", lambda s: " / ".join(
        _f(s["ee_position_error_max_m"][k], 100) for k in ("p50", "p95")))
    row("runs with joint limit violations", lambda s: str(
        s["joint_position_violations"]["runs_with"] + s["joint_velocity_violations"][
            "runs_with"]))
    row("runs with protective stops", lambda s: str(s["protective_stops"]["runs_with"]))
    if any("constraint_slack_ticks" in summary["controllers"][n] for n in names):
        row("runs with constraint slack", lambda s: str(
            s.get("constraint_slack_ticks", {}).get("runs_with", "-")))
    row("tick median [us]", lambda s: _f(s["tick_us"]["median_of_medians"]))
    for title, key in (("approach speed [m/s]", "by_speed_band"),
                       ("aimed link", "by_link"),
                       ("escape speed of the aimed point along the path, and approach speed "
                        "[m/s]", "by_escape"),
                       ("whether any motion could avoid them", "by_forced")):
        if key not in summary:
            continue
        lines += ["", f"| contacts by {title} | " + " | ".join(f"`{n}`" for n in names)
                  + " |", "|---|" + "---:|" * len(names)]
        for k, per in summary[key].items():
            lines.append(f"| {k} | " + " | ".join(
                f"{per[n]['contacts']} / {per[n]['runs']}" for n in names) + " |")
    links = summary.get("by_closest_link")
    if links:
        bands = next((c["by_speed_band"] for per in links.values() for c in per.values()
                      if "by_speed_band" in c), None)
        what = (" (per approach speed band " + " / ".join(bands) + " m/s)") if bands else ""
        lines += ["", f"| contacts by link in contact{what} | "
                  + " | ".join(f"`{n}`" for n in names) + " |", "|---|" + "---:|" * len(names)]
        for link, per in links.items():
            lines.append(f"| {link} | " + " | ".join(
                " / ".join(str(v) for v in per[n]["by_speed_band"].values())
                if "by_speed_band" in per[n] else str(per[n]["contacts"]) for n in names)
                + " |")
    cells = summary.get("by_grid_cell")
    if cells:
        lines += ["", "| grid cell | controller | contacts | clearance p5 / p50 [cm] "
                      "| EE error max p50 [cm] |", "|---|---|---:|---:|---:|"]
        for cell, per in cells.items():
            for n in names:
                c = per[n]
                lines.append(f"| {_short_cell(cell)} | `{n}` | {c['contacts']} / {c['runs']} | "
                             f"{_f(c['clearance_p5_m'], 100)} / {_f(c['clearance_p50_m'], 100)}"
                             f" | {_f(c['ee_position_error_max_p50_m'], 100)} |")
    rej = summary.get("rejected_draws")
    if rej:
        lines += ["", "Rejected draws: " + ", ".join(f"{k} {v}" for k, v in rej.items())]
    t = summary.get("throughput")
    if t:
        how = (f"on {t['workers']} worker(s)" if t["workers"] else "serially in this process")
        lines += ["", f"Ran {t['scenarios']} scenarios ({t['runs']} runs) {how} in "
                      f"{t['wall_s']:.1f} s wall ({t['startup_s']:.1f} s start-up)."]
    return "\n".join(lines) + "\n"
