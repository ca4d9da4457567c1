"""``kssf-qp validate``, ``kssf-qp run`` and ``kssf-qp compare``."""

from __future__ import annotations

import argparse
import contextlib
import json
import signal
import sys
import time
import warnings
from pathlib import Path

from kssf_qp.cli.out_paths import check_out_dir, check_out_file, write_reported, write_text
from kssf_qp.cli.progress import ProgressBar
from kssf_qp.config_reader import comma_names
from kssf_qp.controllers.factory import CONTROLLER_TYPES
from kssf_qp.errors import ConfigError, KssfWarning
from kssf_qp.scenario.keypath import parse_assignment
from kssf_qp.scenario.task import load_task
from kssf_qp.sim.metrics import METRIC_NAMES


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("validate", help="check a task file and diagnose its scene",
                       description="Validate a task file (schema, robot, sources, every "
                                   "controller block) and diagnose its scene at t = 0: SF and "
                                   "m per arm, the distance to each source, and warnings "
                                   "(exit 0) for what is legal but probably not meant.")
    p.add_argument("task", type=Path, help="task YAML file (or a shipped task's name, "
                                           "e.g. panda_reach)")
    task_args(p)
    p.set_defaults(func=cmd_validate)

    p = sub.add_parser("run", help="run one controller on a task",
                       description="Run a task file with one controller; print its metrics.")
    p.add_argument("task", type=Path, help="task YAML file (or a shipped task's name, "
                                           "e.g. panda_reach)")
    p.add_argument("--controller", default=None, metavar="NAME",
                   help="controller: a type (none, pinv, hqp) or a variant named in the "
                        "task's controllers block (default: the task's default_controller)")
    p.add_argument("--duration", type=float, default=None, metavar="S",
                   help="override the task's duration [s]")
    p.add_argument("--out", type=Path, default=None, metavar="DIR",
                   help="write run.npz, metrics.json and plots into DIR")
    _budget_arg(p)
    p.add_argument("--record", type=Path, default=None, metavar="FILE.html",
                   help="write a self-contained HTML recording of the run")
    p.add_argument("--viz", action="store_true", help="stream the run live to meshcat")
    task_args(p)
    p.add_argument("--realtime", action="store_true",
                   help="pace the run to wall time (with --viz: watch it as it happens)")
    p.add_argument("--hold", action="store_true",
                   help="with --viz: keep the live view's server up after the run, until "
                        "Ctrl-C or SIGTERM")
    p.add_argument("--viz-host", default=None, metavar="HOST",
                   help="address the live view's server binds (default 127.0.0.1: this "
                        "machine only)")
    p.add_argument("--json", type=Path, default=None, metavar="FILE",
                   help="write the metrics as JSON")
    p.set_defaults(func=cmd_run)

    p = sub.add_parser("compare", help="run several controllers on tasks, side by side",
                       description="Run one or more tasks with several controllers and "
                                   "tabulate their metrics.")
    p.add_argument("task", type=Path, nargs="+", help="task YAML file(s) (or shipped task "
                                                      "names, e.g. panda_reach)")
    p.add_argument("--controllers", default=",".join(CONTROLLER_TYPES),
                   help="comma-separated controller names: types or variants named in the "
                        f"task's controllers block (default: {','.join(CONTROLLER_TYPES)})")
    p.add_argument("--duration", type=float, default=None, metavar="S",
                   help="override the task's duration [s]")
    p.add_argument("--json", type=Path, default=None, metavar="FILE",
                   help='write {"task": ..., "controllers": {NAME: {metric: value}}} '
                        '(several tasks: {"tasks": [that, ...]})')
    p.add_argument("--markdown", type=Path, default=None, metavar="FILE",
                   help="write the tables as Markdown (for the README)")
    p.add_argument("--out", type=Path, default=None, metavar="DIR",
                   help="write each run and the overlay plots into DIR (DIR/TASK/CTRL "
                        "with several tasks)")
    _budget_arg(p)
    task_args(p)
    p.set_defaults(func=cmd_compare)


def task_args(p: argparse.ArgumentParser, *, seed: bool = True) -> None:
    """``--set KEY=VALUE`` (repeatable) and ``--seed N``."""
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", dest="sets",
                   help="override a task-file value by key path, e.g. "
                        "sources[0].motion.v_max=1.5 (on exp2_human_arm_speeds) or "
                        "controllers.hqp.evasion.k_v=0.1 (VALUE is YAML; repeatable)")
    if seed:
        p.add_argument("--seed", type=int, default=None, metavar="N",
                       help="reseed the task's random parts (the humans' tracker noise)")


def load_with_args(path: Path, args):
    """The task file with the command line's ``--set`` and ``--seed`` applied."""
    sets = [parse_assignment(s) for s in getattr(args, "sets", [])]
    return load_task(path, sets=sets, seed=getattr(args, "seed", None))


def _budget_arg(p: argparse.ArgumentParser) -> None:
    p.add_argument("--tick-budget-s", type=float, default=None, metavar="S",
                   help="compute time per tick before the fail-safe stops the robot [s] "
                        "(default: the task's tick_budget_s, itself the control period)")


def _duration(value: float | None) -> float | None:
    if value is not None and not value > 0:
        raise ConfigError("--duration", f"must be > 0, got {value:g}")
    return value


def cmd_validate(args) -> int:
    from kssf_qp.scenario.build import build_simulation
    from kssf_qp.scenario.diagnose import diagnose

    spec = load_with_args(args.task, args)
    with warnings.catch_warnings(record=True) as caught:   # listed below with the others
        warnings.simplefilter("always", KssfWarning)
        sim = build_simulation(spec, spec.default_controller,
                               duration_s=min(spec.duration_s, 0.1))
    for w in caught:
        if not issubclass(w.category, KssfWarning):
            warnings.warn_explicit(w.message, w.category, w.filename, w.lineno)
    diag = diagnose(spec, sim, [str(w.message) for w in caught
                                if issubclass(w.category, KssfWarning)])
    print(f"{args.task}: ok")
    print(f"  robot       {sim.robot.name} ({sim.robot.n} joints, arms: "
          f"{', '.join(a.name for a in sim.robot.arms)})")
    print(f"  duration    {spec.duration_s:g} s at {1 / spec.period_s:g} Hz "
          f"({round(spec.duration_s / spec.period_s)} ticks)")
    print(f"  field       gamma {spec.field.gamma:g}, weighting {spec.field.weighting}")
    print(f"  sources     {len(sim.sources)}: "
          + (", ".join(f"{s.name} ({s.kind})" for s in sim.sources) or "none"))
    print(f"  controllers {', '.join(spec.controllers) or '(defaults)'}; "
          f"default {spec.default_controller}")
    if sim.ground_truth is not None and sim.ground_truth.self_distance:
        excluded = list(sim.ground_truth.checker.excluded_pairs)
        print(f"  self-distance: {len(sim.ground_truth.checker.self_pairs)} arm-arm geometry "
              f"pairs measured, {len(excluded)} link pairs excluded (adjacent, touching at "
              "the neutral pose, or listed in the robot YAML)" + (":" if excluded else ""))
        for a, b in excluded:
            print(f"    {a} -- {b}")
    print_diagnosis(diag)
    return 0


def print_diagnosis(diag, stream=None) -> None:
    """The scene at t = 0 and the warnings of :func:`~kssf_qp.scenario.diagnose.diagnose`."""
    stream = stream or sys.stdout
    stream.write(f"  checked     every controller block: {', '.join(diag.controllers)}\n")
    stream.write("  at t = 0    (initial posture, one tick per controller)\n")
    width = max([5, *(len(r.controller) for r in diag.at_rest)])  # the longest name
    for r in diag.at_rest:
        delta = ("relaxation off" if r.delta is None else
                 f"delta {r.delta:.3g}{' (auto: 2 x SF at rest, >= 2)' if r.delta_auto else ''}"
                 f", eps {r.eps:g}")
        stream.write(f"    {r.controller:<{width}} {r.arm:<8} SF {r.sf:9.4g}   m {r.m:.2f}   "
                     f"{delta}\n")
    for name, d in diag.distances.items():
        link = diag.closest_links.get(name)
        stream.write(f"    distance to {name}: {d:.4g} m" + (f" (closest link {link})" if link
                                                              else "") + "\n")
    if diag.warnings:
        stream.write(f"WARNINGS ({len(diag.warnings)}; the task runs, but check these):\n")
        for w in diag.warnings:
            stream.write(f"  warning: {w}\n")
    else:
        stream.write("  no warnings\n")


def run_one(spec, controller: str, duration_s: float | None, *, label: str | None = None,
            viz=None, tick_budget_s: float | None = None, realtime: bool = False):
    from kssf_qp.scenario.build import build_simulation
    from kssf_qp.sim.pacing import WallClockPacer

    sim = build_simulation(spec, controller, duration_s=duration_s,
                           tick_budget_s=tick_budget_s)
    hooks = [viz.update] if viz is not None else []
    if realtime:
        pacer = WallClockPacer(sim.period_s)
        hooks.append(lambda frame: pacer(frame.t))
    if hooks:
        def on_tick(frame):
            for hook in hooks:
                hook(frame)

        sim.on_tick = on_tick
    return sim, sim.run(progress=ProgressBar(label or f"{spec.name} [{controller}]"))


@contextlib.contextmanager
def _sigterm_exits():
    """Within the block SIGTERM raises SystemExit(143) (Python's default kills at once),
    so that ``finally`` blocks stop the live view's server and remove its shared memory.
    SIGINT already raises KeyboardInterrupt."""
    try:
        previous = signal.signal(signal.SIGTERM, _raise_exit)
        installed = True
    except ValueError:  # not the main thread: leave signals alone
        installed = False
    try:
        yield
    finally:
        if installed:
            signal.signal(signal.SIGTERM, previous)


def _raise_exit(signum, _frame):
    raise SystemExit(128 + signum)


def _hold(viz) -> None:
    """Keep the live view up until Ctrl-C / SIGTERM (or until its server stops)."""
    print(f"holding the live view at {viz.web_url}; Ctrl-C or SIGTERM stops it", flush=True)
    try:
        while viz.running:
            time.sleep(0.2)
    except KeyboardInterrupt:
        pass


def _write_run(sim, result, out: Path) -> list[Path]:
    from kssf_qp.plots import plot_run
    from kssf_qp.sim.run_file import load_run

    out.mkdir(parents=True, exist_ok=True)
    result.save(out / "run.npz")
    (out / "metrics.json").write_text(json.dumps(
        {**result.metrics, "provenance": result.meta.get("provenance")}, indent=2))
    return plot_run(load_run(out / "run.npz"), out)


def cmd_run(args) -> int:
    if (args.hold or args.viz_host) and not args.viz:
        flag = "--hold" if args.hold else "--viz-host"
        raise ConfigError(flag, "needs --viz (it is about the live view)")
    check_out_dir(args.out, "--out")
    check_out_file(args.record, "--record")
    check_out_file(args.json, "--json")
    spec = load_with_args(args.task, args)
    name = args.controller or spec.default_controller
    spec.controller_type(name, "--controller")
    with _sigterm_exits():
        viz = None
        try:
            if args.viz:
                from kssf_qp.scenario.build import make_live_viewer

                viz = make_live_viewer(spec, host=args.viz_host)
            sim, result = run_one(spec, name, _duration(args.duration), viz=viz,
                                  tick_budget_s=args.tick_budget_s, realtime=args.realtime)
            _report_run(args, spec, name, sim, result)
            if viz is not None and args.hold:
                _hold(viz)
        finally:
            if viz is not None:
                viz.close()
    return 0


def _report_run(args, spec, name: str, sim, result) -> None:
    """Print the metrics and write what ``run`` was asked to write."""
    print_table(spec.name, {name: result.metrics})
    if result.stop_log:
        print(f"protective stops: {len(result.stop_log)}; first: t={result.stop_log[0][0]:.3f}"
              f" s ({result.stop_log[0][1]})")
    if args.out:
        for p in _write_run(sim, result, args.out):
            print(f"wrote {p}")
        print(f"wrote {args.out / 'run.npz'}")
        print(f"wrote {args.out / 'metrics.json'}")
    if args.record:
        from kssf_qp.scenario.build import write_recording

        write_reported(args.record, write_recording, sim, result)
    if args.json:
        write_text(args.json, json.dumps({"task": spec.name, "controllers": {
            name: result.metrics}, "provenance": result.meta.get("provenance")}, indent=2))


def cmd_compare(args) -> int:
    names = comma_names(args.controllers) or []
    duration = _duration(args.duration)
    check_out_dir(args.out, "--out")
    check_out_file(args.json, "--json")
    check_out_file(args.markdown, "--markdown")
    specs = [load_with_args(t, args) for t in args.task]  # validate every file before running
    for spec in specs:
        for n in names:
            spec.controller_type(n, "--controllers")
    several = len(specs) > 1
    results = []
    for spec in specs:
        out = None
        if args.out:
            out = args.out / spec.name if several else args.out
        from kssf_qp.scenario.build import provenance

        results.append({"task": spec.name,
                        "controllers": _compare_one(spec, names, duration, out, args),
                        "provenance": provenance(spec)})
    if args.json:
        write_text(args.json, json.dumps({"tasks": results} if several else results[0],
                                         indent=2))
    if args.markdown:
        write_text(args.markdown, "\n".join(markdown_table(r["task"], r["controllers"])
                                            for r in results))
    return 0


def _compare_one(spec, names, duration, out, args) -> dict:
    metrics, runs = {}, {}
    for n in names:
        sim, result = run_one(spec, n, duration, tick_budget_s=args.tick_budget_s)
        metrics[n] = result.metrics
        if out:
            _write_run(sim, result, out / n)
            runs[n] = out / n / "run.npz"
    print_table(spec.name, metrics)
    if out and runs:
        from kssf_qp.plots import plot_compare
        from kssf_qp.sim.run_file import load_run

        for p in plot_compare({n: load_run(f) for n, f in runs.items()}, out):
            print(f"wrote {p}")
    return metrics


def markdown_table(task: str, metrics: dict[str, dict]) -> str:
    """The metrics of one task as a Markdown table (one column per controller)."""
    names = list(metrics)
    lines = [f"**{task}**", "", "| metric | " + " | ".join(names) + " |",
             "|---|" + "---:|" * len(names)]
    for key in METRIC_NAMES:
        lines.append(f"| `{key}` | " + " | ".join(_fmt(metrics[n].get(key)) for n in names)
                     + " |")
    return "\n".join(lines) + "\n"


def _fmt(v) -> str:
    if v is None:
        return "-"
    if isinstance(v, float):
        return f"{v:.4g}"
    return str(v)


def print_table(task: str, metrics: dict[str, dict], stream=None) -> None:
    """One column per controller, one row per metric ("-" where it does not apply)."""
    stream = stream or sys.stdout
    names = list(metrics)
    w0 = max(len(m) for m in METRIC_NAMES)
    cols = [max(10, len(n)) for n in names]
    stream.write(f"task: {task}\n")
    stream.write(f"{'metric':<{w0}}  " + "  ".join(f"{n:>{w}}" for n, w in zip(
        names, cols, strict=True)) + "\n")
    stream.write("-" * (w0 + sum(w + 2 for w in cols)) + "\n")
    for key in METRIC_NAMES:
        stream.write(f"{key:<{w0}}  " + "  ".join(
            f"{_fmt(metrics[n].get(key)):>{w}}" for n, w in zip(names, cols, strict=True))
            + "\n")
