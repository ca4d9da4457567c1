"""``kssf-qp reproduce all``: every reproduction in one run and the side-by-side report.

:func:`run_all` runs Table 1 (both setups, several seeds), experiment #2 (every speed, at
the task's travel and at a shorter one that leaves the frozen robot
:data:`SECOND_TRAVEL_M` short of the wrist), the gradient reversal study and fig. 5, and
writes per reproduction ``NAME.json`` / ``NAME.txt`` (and figures) plus
``REPRODUCTION.md``: one table of paper value, ours, setup and verdict. The verdicts come
from stated rules (:func:`verdict_rows`), not from hand edits, so a re-run that changes a
number changes its verdict too.
"""

from __future__ import annotations

import json
from collections.abc import Callable
from pathlib import Path

#: The second forearm travel of experiment #2 [m] (the task's is 0.60 m, gap 3.0 cm).
SECOND_TRAVEL_M = 0.55
#: Table 1 seeds in ``all`` (the seed range shows how much a 100-draw mean moves).
TABLE1_SEEDS = 5
#: Large arrays kept out of the JSON files (they only feed the figures).
_BULKY = ("profiles", "grids")


def json_ready(res: dict) -> dict:
    """``res`` without the bulky figure arrays (:data:`_BULKY`)."""
    return {k: v for k, v in res.items() if k not in _BULKY}


def _pm(d: dict, k: str, sd: str, unit: str) -> str:
    return f"{d[k]:.2f} +- {d[sd]:.2f}{unit}"


def _versus(ours: float, paper: float, sd: float) -> str:
    if abs(ours - paper) <= sd:
        return "agrees (within the paper's SD)"
    side = "larger" if ours > paper else "smaller"
    return f"{side} by {abs(ours - paper) / sd:.1f} of the paper's SDs"


def _table1_rows(t1: dict[str, dict]) -> list[tuple[str, str, str, str, str]]:
    rows = []
    stats = (("norm error", "norm_err_mean_pct", "norm_err_sd_pct", " %"),
             ("angle", "angle_mean_deg", "angle_sd_deg", " deg"))
    for res in t1.values():
        for rep in ("line", "mesh"):
            for what, k, sd, unit in stats:
                p, o = res["paper"][rep], res["measured"][rep]
                extra = ""
                if "seed_range" in res:
                    lo, hi = res["seed_range"][rep][k]
                    extra = f" (seeds 0-{res['seeds'] - 1}: means {lo:.2f}-{hi:.2f})"
                rows.append((f"Table 1, {rep}: {what} mean +- SD", _pm(p, k, sd, unit),
                             _pm(o, k, sd, unit) + extra, f"{res['setup']} setup",
                             _versus(o[k], p[k], p[sd])))
        m = res["measured"]
        below = [k for k in m["line"] if m["line"][k] < m["mesh"][k]]
        rows.append(("Table 1: line below mesh", "in all 6 statistics",
                     f"in {len(below)} of 6", f"{res['setup']} setup",
                     "same ordering" if len(below) == 6 else
                     "ordering differs in " + ", ".join(k for k in m["line"] if k not in below)))
    return rows


def _exp2_rows(runs: list[dict]) -> list[tuple[str, str, str, str, str]]:
    main = runs[0]
    i = len(main["speeds_mps"]) - 1
    v = main["reached_speeds_mps"][i]

    def at(res, key):
        return (f"{res[key][i]:+.1f} % at {res['reached_speeds_mps'][i]:.2f} m/s, frozen gap "
                f"{res['frozen_final_distance_m'][i] * 100:.1f} cm")

    def setup(res):
        return f"exp. 2 setup, {res['controller']}"

    rows = []
    for mode, paper in (("static", main["paper"]["static_fast_pct"]),
                        ("kinetostatic", main["paper"]["kinetostatic_fast_pct"])):
        ours = [r[f"{mode}_increase_pct"][i] for r in runs]
        same = all(x > 0 for x in ours)
        rows.append((f"Exp. 2: {mode} increase of d_min, fast arm", f"+{paper} %",
                     "; ".join(at(r, f"{mode}_increase_pct") for r in runs), setup(main),
                     ("same sign; " if same else "sign differs; ")
                     + "the value scales with 1 / frozen gap, which the paper does not state"))
    gain_paper = main["paper"]["kinetostatic_fast_pct"] - main["paper"]["static_fast_pct"]
    gains = [r["kinetostatic_increase_pct"][i] - r["static_increase_pct"][i] for r in runs]
    over = [r["kinetostatic_over_static_pct"][i] for r in runs]
    ok = all(g > 0 for g in gains)
    rows.append(("Exp. 2: kinetostatic ahead of static, fast arm", f"+{gain_paper:.1f} points",
                 "; ".join(f"{g:+.1f} points (d_min {o:+.1f} % over static)"
                           for g, o in zip(gains, over, strict=True)) + f" at {v:.2f} m/s",
                 setup(main),
                 (f"same ordering, {gain_paper / max(gains):.0f} x smaller gain" if ok else
                  "not reproduced (kinetostatic not ahead)")))
    ee = main["ee_speed_at_arrival_mps"]
    grows = all(ee[m][-1] > ee[m][0] for m in ("static", "kinetostatic"))
    rows.append(("Exp. 2: faster arm, faster evasion (fig. 16 b, e)", "yes",
                 f"end-effector speed when the forearm stops {ee['static'][0]:.3f} -> "
                 f"{ee['static'][-1]:.3f} m/s (static), {ee['kinetostatic'][0]:.3f} -> "
                 f"{ee['kinetostatic'][-1]:.3f} m/s (kinetostatic), slowest -> fastest arm",
                 setup(main), "reproduced" if grows else "not reproduced"))
    rev = main["reversed_gradient_ticks"]
    rows.append(("Exp. 2: gradient toward the forearm during kinetostatic runs", "(not discussed)",
                 ", ".join(f"{n} ticks at {s:g} m/s" for n, s in
                           zip(rev, main["speeds_mps"], strict=True)),
                 setup(main) + "; post hoc from the recorded poses",
                 "occurs in the fast runs" if rev[-1] > 0 else "does not occur"))
    return rows


def _gradient_rows(g: dict) -> list[tuple[str, str, str, str, str]]:
    ex = g["example"]
    across, along = g["lines"]["across"], g["lines"]["along"]
    box = "x".join(f"{x:g}" for x in g["box_size_m"])
    setup = f"box {box} m, gamma {g['gamma']:g}, approach line through the box centre"
    holds_eq2 = across["reversal_within_eq2_from_m"] is not None
    return [
        ("Sec. 3.2: eq. 11 'ensures a repulsive motion'", "claimed",
         f"gradient toward the box above s* = 2 gamma |u| / (3 |u|^2 + tr C + 2 C_uu); at "
         f"|u| {ex['distance_m']} m: s* {ex['reversal_speed_mps']:.2f} m/s, and at "
         f"{ex['speed_mps']} m/s CSF {ex['csf']:.3f} > 0, radial gradient "
         f"{ex['radial_gradient']:+.3f}; below eq. 2's speed limit from |u| "
         f"{_m(across['reversal_within_eq2_from_m'])} (across) / "
         f"{_m(along['reversal_within_eq2_from_m'])} (along), below the controllers' cap from "
         f"{_m(across['reversal_within_cap_from_m'])} / {_m(along['reversal_within_cap_from_m'])}",
         setup, "does not hold for fast approaches, even with eq. 2 satisfied"
         if holds_eq2 else "holds wherever eq. 2 does"),
        ("Reversal threshold: closed form vs scan of the field", "-",
         f"max relative difference {g['max_rel_diff']:.1e} over "
         f"{len(across['distance_m']) + len(along['distance_m'])} distances",
         setup + "; scan: sign change of central differences of CSF",
         "confirmed" if g["max_rel_diff"] is not None and g["max_rel_diff"] < 1e-6
         else "not confirmed"),
    ]


def _m(x) -> str:
    return "never" if x is None else f"{x:.2f} m"


def _fig5_rows(f: dict) -> list[tuple[str, str, str, str, str]]:
    on, fit, p = f["online_us"], f["fit"], f["paper"]
    n = [r["triangles"] for r in f["offline"]]
    load = f["machine"].get("load_average_1min")
    setup = (f"this machine ({f['machine']['cpu_count']} cores, shared"
             + (f", load average {load:.1f}" if load is not None else "")
             + f"), {f['clock']} clock, medians, N {min(n)} to {max(n):,}; paper: "
             f"{p['machine']}, N {p['triangles_range'][0]} to {p['triangles_range'][1]:,}")
    const = abs(on["loglog_slope"]) < 0.05
    linear = 0.85 < fit["loglog_slope"] < 1.15
    return [
        ("Fig. 5b: on-line time of one evaluation", f"approx. {p['online_us']} us, constant",
         f"{on['median']:.2f} us median over N ({on['min']:.2f}-{on['max']:.2f}), log-log "
         f"slope against N {on['loglog_slope']:+.3f}", setup,
         ("constant in N" if const else "not constant in N")
         + f", {on['median'] / p['online_us']:.1f} x the paper's"),
        ("Fig. 5a: off-line time O(N)", "approx. linear in N",
         f"{fit['b_s_per_triangle'] * 1e9:.1f} ns per triangle, log-log slope "
         f"{fit['loglog_slope']:.2f} (N >= {fit['min_triangles']}), r^2 {fit['r2']:.3f}", setup,
         "linear" if linear else "not linear"),
    ]


def verdict_rows(t1: dict, exp2_runs: list[dict], grad: dict, fig5: dict) -> list[tuple]:
    """Rows ``(what, paper, ours, setup, verdict)`` from the four results. Rules: Table 1
    means agree when within the paper's SD; exp. 2 compares signs and orderings (its
    percentages depend on the frozen gap); the gradient claim fails if the threshold falls
    below eq. 2's speed anywhere on the lines; fig. 5's on-line time is constant if the
    log-log slope of time against N is below 0.05 in magnitude (scatter from a shared
    machine is not a trend), its off-line time linear if that slope is within 0.85-1.15."""
    return (_table1_rows(t1) + _exp2_rows(exp2_runs) + _gradient_rows(grad)
            + _fig5_rows(fig5))


def setup_lines(t1: dict, exp2_runs: list[dict]) -> list[str]:
    """One line per setup named in the table's setup column."""
    out = [f"**{name} setup** (Table 1): {res['setup_text']}; {res['draws']} draws, "
           f"seeds 0-{res['seeds'] - 1}" for name, res in t1.items()]
    e = exp2_runs[0]
    out.append(
        f"**exp. 2 setup**: Baxter, controller {e['controller']}, virtual forearm box on a "
        f"straight line, travel " + " and ".join(f"{r['travel_m']:.2f} m (frozen gap "
                                                   f"{min(r['frozen_final_distance_m']) * 100:.1f}"
                                                   f" cm)" for r in exp2_runs)
        + f", trapezoid accelerating over {e['accel_fraction']} of it so that each peak "
        f"speed is reached, peak speeds {', '.join(f'{s:g}' for s in e['speeds_mps'])} m/s, "
        f"task relaxed (m = 0), increase over the frozen robot (`none`)")
    return out


def render_markdown(rows: list[tuple], texts: dict[str, str], figures: dict[str, str],
                    command: str, setups: list[str] = ()) -> str:
    """``REPRODUCTION.md``: the setups, the verdict table, then each reproduction's text
    and figure."""
    out = ["# Paper reproductions: side by side", "",
           f"Generated by `{command}`; the choices behind each setup are explained in "
           "[`docs/REPRODUCTION.md`](../REPRODUCTION.md). Verdict rules: Table 1 means agree "
           "when within the paper's SD; experiment #2 is compared in sign and ordering (its "
           "percentages scale with the frozen robot's gap, which the paper does not give); "
           "fig. 5's on-line time is constant when the log-log slope of time against N is "
           "below 0.05 in magnitude, its off-line time linear when that slope is 0.85-1.15.",
           ""]
    out += [f"- {line}" for line in setups]
    out += ["", "| what | paper | ours | setup | verdict |", "|---|---|---|---|---|"]
    for row in rows:
        out.append("| " + " | ".join(str(c).replace("|", "\\|") for c in row) + " |")
    for name, text in texts.items():
        out += ["", f"## {name}", "", "```", text, "```"]
        for fig in (figures.get(name) or []):
            out += ["", f"![{name}]({fig})"]
    return "\n".join(out) + "\n"


def _write(out: Path, name: str, res: dict, text: str) -> None:
    (out / f"{name}.json").write_text(json.dumps(json_ready(res), indent=2))
    (out / f"{name}.txt").write_text(text + "\n")


def run_all(out_dir: str | Path, controller: str = "pinv", quick: bool = False,
            clock: str = "wall", progress: Callable[[str], None] | None = print) -> dict:
    """Run every reproduction and write its files into ``out_dir`` (module docstring).

    ``quick``: a few draws, one exp. 2 speed at one travel, a coarse gradient grid and the
    quick benchmark -- for smoke tests, not for the numbers. ``clock``: the benchmark's
    clock (``wall`` or ``cpu``, this process's CPU time: steadier on a shared machine).
    Returns ``{table1, exp2,
    exp2_second, gradient, fig5, rows, report}`` (``exp2_second`` None when quick)."""
    from kssf_qp.reproduce import exp2, fig5, gradient, table1, text
    from kssf_qp.reproduce.figures import plot_fig5, plot_gradient_reversal

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)

    def say(msg: str) -> None:
        if progress is not None:
            progress(msg)

    say("table 1 ...")
    link = table1.baxter_forearm()
    draws, seeds = (5, 2) if quick else (100, TABLE1_SEEDS)
    t1 = {s: table1.run_setup(link, s, n_draws=draws, seeds=seeds) for s in table1.SETUPS}
    t1_text = text.table1_text(t1)
    (out / "table1.json").write_text(json.dumps(t1, indent=2))
    (out / "table1.txt").write_text(t1_text + "\n")

    say("experiment #2 ...")
    kw = {"speeds_mps": (2.5,), "settle_s": 0.2} if quick else {}
    e2 = exp2.run_exp2(controller, out, progress=progress, **kw)
    _write(out, "exp2", e2, text.exp2_text(e2))
    e2b = None
    if not quick:
        say(f"experiment #2, travel {SECOND_TRAVEL_M} m ...")
        e2b = exp2.run_exp2(controller, None, travel_m=SECOND_TRAVEL_M, progress=progress)
        _write(out, "exp2_travel_0.55", e2b, text.exp2_text(e2b))

    say("gradient reversal ...")
    gcfg = (gradient.GradientConfig(n_distances=6, grid=(20, 15)) if quick
            else gradient.GradientConfig())
    g = gradient.run_gradient(gcfg)
    plot_gradient_reversal(g, out / "gradient_reversal.png")
    _write(out, "gradient", g, text.gradient_text(g))

    say("fig. 5 (field benchmark) ...")
    f5 = fig5.run_fig5(quick=quick, clock=clock)
    plot_fig5(f5, out / "fig5.png")
    _write(out, "fig5", f5, text.fig5_text(f5))

    runs = [e2] if e2b is None else [e2, e2b]
    rows = verdict_rows(t1, runs, g, f5)
    texts = {"Table 1": t1_text, "Experiment #2": "\n\n".join(text.exp2_text(r) for r in runs),
             "Gradient reversal": text.gradient_text(g), "Fig. 5": text.fig5_text(f5)}
    figures = {"Experiment #2": ["exp2_fig16.png", "exp2.png"],
               "Gradient reversal": ["gradient_reversal.png"], "Fig. 5": ["fig5.png"]}
    cmd = f"kssf-qp reproduce all --out {out_dir}" + (" --quick" if quick else "") + (
        f" --controller {controller}" if controller != "pinv" else "") + (
        f" --clock {clock}" if clock != "wall" else "")
    report = out / "REPRODUCTION.md"
    report.write_text(render_markdown(rows, texts, figures, cmd, setup_lines(t1, runs)))
    say(f"wrote {report}")
    return {"table1": t1, "exp2": e2, "exp2_second": e2b, "gradient": g, "fig5": f5,
            "rows": rows, "report": str(report)}
