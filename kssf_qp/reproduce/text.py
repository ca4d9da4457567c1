"""Plain-text tables of the reproductions beside the paper's numbers (what the CLI prints
and ``reproduce all`` writes as ``*.txt``). Each function takes the result dict(s) of its
module and returns the text, lines joined by newlines."""

from __future__ import annotations

_T1_ROWS = (
    ("Vector norm error (max abs.)", "norm_err_max_pct", None, "%"),
    ("Vector norm error (mean +- SD)", "norm_err_mean_pct", "norm_err_sd_pct", "%"),
    ("Angle deviation (max abs.)", "angle_max_deg", None, " deg"),
    ("Angle deviation (mean +- SD)", "angle_mean_deg", "angle_sd_deg", " deg"),
)


def _cell(d: dict, k: str, sd: str | None, unit: str) -> str:
    return f"{d[k]:.2f}{unit}" if sd is None else f"{d[k]:.2f}+-{d[sd]:.2f}{unit}"


def table1_text(results: dict[str, dict]) -> str:
    """``results``: setup name -> :func:`kssf_qp.reproduce.table1.run_setup` result."""
    first = next(iter(results.values()))
    out = [f"Table 1 -- link {first['link']} ({first['link_triangles']} triangles), "
           f"{first['draws']} random box poses and velocities, gamma {first['gamma']:g}",
           f"resultant = {first['resultant']}"]
    for name, res in results.items():
        out.append(f"setup '{name}': {res['setup_text']} (line {res['line_length_m']:.3f} m, "
                   f"its midpoint {res['line_mid_to_com_m'] * 100:.2f} cm from the COM, "
                   f"{res['line_points']} line points)")
    cols = [("paper", first["paper"])] + [(f"ours, {n}", r["measured"])
                                          for n, r in results.items()]
    for rep in ("line", "mesh"):
        out.append("")
        out.append(f"{rep + ' representation':32} " + " ".join(f"{c:>18}" for c, _ in cols))
        for label, k, sd, unit in _T1_ROWS:
            out.append(f"{label:32} " + " ".join(f"{_cell(d[rep], k, sd, unit):>18}"
                                                 for _, d in cols))
    for name, res in results.items():
        if "seed_range" in res:
            sr = res["seed_range"]
            out.append("")
            out.append(f"setup '{name}', means over seeds 0..{res['seeds'] - 1}: " + "; ".join(
                f"{rep} {sr[rep]['norm_err_mean_pct'][0]:.2f}-"
                f"{sr[rep]['norm_err_mean_pct'][1]:.2f} % / "
                f"{sr[rep]['angle_mean_deg'][0]:.2f}-{sr[rep]['angle_mean_deg'][1]:.2f} deg"
                for rep in ("line", "mesh")))
        if res["gamma_margin_min"] < 0:
            out.append(f"warning ({name}): gamma below eq. 2's bound on some draws "
                       f"(margin {res['gamma_margin_min']:.3g})")
    return "\n".join(out)


def exp2_text(res: dict) -> str:
    """One :func:`kssf_qp.reproduce.exp2.run_exp2` result."""
    gap = res["frozen_final_distance_m"]
    out = [f"experiment #2 ({res['controller']}) -- minimum robot-forearm distance; forearm "
           f"travel {res['travel_m']:.3f} m, trapezoid accelerating over "
           f"{res['accel_fraction'] if res['accel_fraction'] is not None else 'task a_max'} "
           f"of it; frozen robot's final distance {min(gap) * 100:.2f} cm",
           f"{'requested':>9} {'reached':>8} {'a_max':>7} {'frozen':>8} {'static':>8} "
           f"{'kinetic':>8} {'static':>8} {'kinetic':>8} {'kin/stat':>8} {'reversed':>8}",
           f"{'[m/s]':>9} {'[m/s]':>8} {'[m/s2]':>7} {'[cm]':>8} {'[cm]':>8} {'[cm]':>8} "
           f"{'[%]':>8} {'[%]':>8} {'[%]':>8} {'[ticks]':>8}"]
    d = res["min_distance_m"]
    for i, v in enumerate(res["speeds_mps"]):
        out.append(
            f"{v:9.2f} {res['reached_speeds_mps'][i]:8.3f} {res['accel_mps2'][i]:7.2f} "
            f"{d['frozen'][i] * 100:8.2f} {d['static'][i] * 100:8.2f} "
            f"{d['kinetostatic'][i] * 100:8.2f} {res['static_increase_pct'][i]:+8.1f} "
            f"{res['kinetostatic_increase_pct'][i]:+8.1f} "
            f"{res['kinetostatic_over_static_pct'][i]:+8.1f} "
            f"{res['reversed_gradient_ticks'][i]:8d}")
    fs = res["fast_over_slow_pct"]
    out.append(f"fastest over slowest run: static {fs['static']:+.1f} %, kinetostatic "
               f"{fs['kinetostatic']:+.1f} %")
    out.append(f"paper (fast speed, over an unstated reference): static "
               f"+{res['paper']['static_fast_pct']} %, kinetostatic "
               f"+{res['paper']['kinetostatic_fast_pct']} %")
    out.append("[%]: increase over the frozen robot; kin/stat: kinetostatic over static; "
               "reversed: ticks with the gradient toward the forearm at a control point")
    return "\n".join(out)


def gradient_text(res: dict) -> str:
    """One :func:`kssf_qp.reproduce.gradient.run_gradient` result."""
    ex = res["example"]
    box = "x".join(f"{x:g}" for x in res["box_size_m"])
    out = [f"gradient reversal -- forearm box {box} m, gamma {res['gamma']:g}, "
           f"{res['weighting']} weighting",
           res["formula"],
           f"closed form vs scan of the field: max relative difference "
           f"{res['max_rel_diff']:.2e}"]
    for k, ln in res["lines"].items():
        out.append(f"approach {k}: reversal below eq. 2's speed from |u| = "
                   f"{_m(ln['reversal_within_eq2_from_m'])}, below the controllers' cap from "
                   f"|u| = {_m(ln['reversal_within_cap_from_m'])}")
        out.append(f"  {'|u| [m]':>8} {'s* [m/s]':>9} {'scan':>9} {'eq. 2':>9} {'cap':>9} "
                   f"{'CSF=0':>9}")
        n = len(ln["distance_m"])
        for i in range(0, n, max(1, n // 8)):
            out.append(f"  {ln['distance_m'][i]:8.3f} {ln['closed_form_mps'][i]:9.3f} "
                       f"{ln['scan_mps'][i]:9.3f} {ln['eq2_mps'][i]:9.3f} "
                       f"{ln['evasion_cap_mps'][i]:9.3f} {ln['csf_zero_mps'][i]:9.3f}")
    out.append(f"example: |u| {ex['distance_m']} m across, {ex['speed_mps']} m/s toward the "
               f"box: CSF {ex['csf']:.3f} > 0, eq. 2 bound {ex['eq2_bound']:.3f} < gamma, "
               f"radial gradient {ex['radial_gradient']:+.3f} (static "
               f"{ex['radial_gradient_static']:+.3f}), s* = {ex['reversal_speed_mps']:.3f} m/s")
    return "\n".join(out)


def _m(x) -> str:
    return "never" if x is None else f"{x:.3f} m"


def fig5_text(res: dict) -> str:
    """One :func:`kssf_qp.reproduce.fig5.summarize` result."""
    f, on, p = res["fit"], res["online_us"], res["paper"]
    out = ["fig. 5 -- off-line SafetyField.from_mesh and on-line value(r, v), medians",
           f"  {'N':>9} {'off-line [s]':>13} {'on-line [us]':>13}"]
    for r in res["offline"]:
        out.append(f"  {r['triangles']:9d} {r['seconds']:13.3e} {r['online_value_us']:13.2f}")
    out.append(f"off-line fit (N >= {f['min_triangles']}): t = {f['a_s']:.3e} s + "
               f"{f['b_s_per_triangle'] * 1e9:.2f} ns x N (r^2 {f['r2']:.4f}), log-log slope "
               f"{f['loglog_slope']:.3f}")
    out.append(f"on-line: {on['min']:.2f}-{on['max']:.2f} us over N (median {on['median']:.2f}, "
               f"max/min {on['max_over_min']:.2f}, log-log slope {on['loglog_slope']:+.3f})")
    out.append(f"paper: on-line approx. {p['online_us']} us, off-line {p['offline']}; "
               f"{p['machine']}, N {p['triangles_range'][0]} to {p['triangles_range'][1]:,}")
    return "\n".join(out)

