"""``kssf-qp sweep SPEC.yaml``: run a safety sweep (docs/SWEEPS.md)."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from kssf_qp.cli.out_paths import check_out_dir, check_out_file, write_reported, write_text
from kssf_qp.cli.progress import ProgressBar
from kssf_qp.cli.run_cmd import task_args
from kssf_qp.config_reader import comma_names
from kssf_qp.errors import ConfigError


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "sweep", help="run many randomized scenarios x controllers (dask)",
        description="Run a sweep file's scenarios with its controllers on a local dask "
                    "cluster (one worker process per core) or a running one; write one row "
                    "per (scenario, controller) as rows.parquet and rows.csv, summary.json, "
                    "summary.md and plots. Scenarios already in --out are skipped.")
    p.add_argument("spec", type=Path, help="sweep YAML file")
    p.add_argument("--n", type=int, default=None, metavar="N",
                   help="number of scenarios (per grid cell; default: the file's n)")
    p.add_argument("--controllers", default=None, metavar="A,B,...",
                   help="comma-separated controllers to run instead of the file's")
    p.add_argument("--seed", type=int, default=None, metavar="S",
                   help="the draws' seed instead of the file's (other scenarios of the same "
                        "family)")
    where = p.add_mutually_exclusive_group()
    where.add_argument("--workers", type=int, default=None, metavar="N",
                       help="local worker processes (default: one per core; 0: run serially "
                            "in this process)")
    where.add_argument("--scheduler", default=None, metavar="tcp://HOST:PORT",
                       help="use a running dask scheduler (dask scheduler + dask worker)")
    p.add_argument("--out", type=Path, default=None, metavar="DIR",
                   help="output directory (default: runs/sweeps/NAME)")
    p.add_argument("--only", type=int, default=None, metavar="INDEX",
                   help="run scenario INDEX alone in this process and print its metrics")
    p.add_argument("--record", type=Path, default=None, metavar="FILE.html",
                   help="with --only: write an HTML recording (FILE.CONTROLLER.html when the "
                        "sweep has several controllers)")
    p.add_argument("--task-out", type=Path, default=None, metavar="FILE.yaml",
                   help="with --only: write the scenario as a task file")
    task_args(p, seed=False)
    p.set_defaults(func=cmd_sweep)


def cmd_sweep(args) -> int:
    from kssf_qp.scenario.keypath import parse_assignment
    from kssf_qp.sweep import worker
    from kssf_qp.sweep.scenario import check_values
    from kssf_qp.sweep.spec import load_sweep

    names = comma_names(args.controllers)
    spec = load_sweep(args.spec, n=args.n, sets=[parse_assignment(s) for s in args.sets],
                      controllers=names, seed=args.seed)
    check_values(spec, worker.robot_for, worker.frozen_for)  # every grid cell, before any run
    if args.only is not None:
        check_out_file(args.record, "--record")
        check_out_file(args.task_out, "--task-out")
        return _only(spec, args)
    if args.record or args.task_out:
        raise ConfigError("--record" if args.record else "--task-out",
                          "needs --only INDEX (one scenario)")
    check_out_dir(args.out, "--out")
    from kssf_qp.sweep.runner import run_sweep

    out = args.out or Path("runs") / "sweeps" / spec.name
    bar = ProgressBar(f"sweep {spec.name}")
    t = run_sweep(spec, out, workers=args.workers, scheduler=args.scheduler, progress=bar)
    summary = json.loads((out / "summary.json").read_text())
    print((out / "summary.md").read_text())
    print(json.dumps({"throughput": t, "errors": summary["errors"]["count"]}, indent=2))
    print(f"wrote {out}/rows.parquet, rows.csv, summary.json, summary.md and plots")
    return 0


def _only(spec, args) -> int:
    import yaml

    from kssf_qp.cli.run_cmd import print_table
    from kssf_qp.scenario.build import build_simulation, write_recording
    from kssf_qp.sweep import worker
    from kssf_qp.sweep.scenario import make_scenario, scenario_task

    if not 0 <= args.only < spec.total:
        raise ConfigError("--only", f"must be a scenario index in [0, {spec.total}), "
                                    f"got {args.only}")
    sc = make_scenario(spec, args.only, worker.frozen_for)
    task = scenario_task(spec, sc)
    robot = worker.robot_for(task)
    # every controller is built (its settings checked) before anything is printed
    sims = {name: build_simulation(task, name, robot=robot, **worker.GROUND_TRUTH)
            for name in spec.controllers}
    print(f"scenario {sc.index} of {spec.name} (grid cell {sc.cell}, replicate "
          f"{sc.replicate}): " + ", ".join(f"{k}={v}" for k, v in sc.params.items()))
    if args.task_out:
        write_text(args.task_out, yaml.safe_dump(sc.raw, sort_keys=False))
    metrics = {}
    for name, sim in sims.items():
        result = sim.run(progress=ProgressBar(f"{task.name} [{name}]"))
        metrics[name] = result.metrics
        if args.record:
            path = args.record if len(spec.controllers) == 1 else args.record.with_suffix(
                f".{name}.html")
            # the recording shows distances over time: re-run with the full ground truth
            full = build_simulation(task, name, robot=robot)
            write_reported(path, write_recording, full, full.run())
    print_table(task.name, metrics, sys.stdout)
    return 0
