"""07 -- A self-contained HTML recording of a run (meshcat viewer + keyframe player).

Runs ``tasks/panda_moving_obstacle.yaml`` for a short time (default 3.5 s: the box's
approach to the elbow and the arm's evasion, sec. 3) and writes the run with the
scenario's ``write_recording`` helper: one HTML file that inlines the meshcat viewer, the
Panda's meshes, the box and the per-frame poses, the evasive displacements dp0 of eq. 11
as arrows and the links tinted by the relaxation m. It opens from ``file://`` with no
network. Also writes ``run.npz`` (the run file of docs/ARCHITECTURE.md) next to it.

Run: ``python demos/07_recording.py [--out FILE.html] [--duration S] [--tick-budget-s S]``;
without ``--out`` the file goes to a new temporary folder, whose path is printed.
"""

from __future__ import annotations

import argparse
import tempfile
from dataclasses import dataclass
from pathlib import Path

from kssf_qp.scenario.build import build_simulation, load_task, write_recording

ROOT = Path(__file__).resolve().parents[1]


@dataclass(frozen=True)
class RecordingDemo:
    """``html``/``run_file`` paths written, ``html_bytes`` size, ``ticks`` simulated, and
    the run's metrics."""

    html: Path
    run_file: Path
    html_bytes: int
    ticks: int
    metrics: dict


def main(argv=None) -> RecordingDemo:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--task", type=Path, default=ROOT / "tasks" / "panda_moving_obstacle.yaml")
    ap.add_argument("--controller", default="hqp", choices=("none", "pinv", "hqp"))
    ap.add_argument("--duration", type=float, default=3.5, help="simulated time [s]")
    ap.add_argument("--tick-budget-s", type=float, default=None,
                    help="fail-safe tick budget [s] (default: the task file's tick_budget_s)")
    ap.add_argument("--out", type=Path, default=None, help="HTML file (default: temp folder)")
    args = ap.parse_args(argv)
    out = args.out or Path(tempfile.mkdtemp(prefix="kssf_demo07_")) / "recording.html"
    out.parent.mkdir(parents=True, exist_ok=True)
    spec = load_task(args.task)
    if args.tick_budget_s is not None:
        cfg = dict(spec.controllers.get(args.controller, {}))
        cfg["failsafe"] = {**cfg.get("failsafe", {}), "max_tick_s": args.tick_budget_s}
        spec.controllers[args.controller] = cfg
    sim = build_simulation(spec, args.controller, duration_s=args.duration)
    result = sim.run()
    write_recording(out, sim, result)
    run_file = out.with_suffix(".npz")
    result.save(run_file)
    size = out.stat().st_size
    d = result.metrics["min_distance_obstacle_m"]
    print(f"{spec.name} with {args.controller}: {sim.n_ticks} ticks, closest approach "
          f"{'n/a' if d is None else f'{d * 100:.1f} cm'}")
    print(f"recording: {out} ({size / 1e6:.2f} MB); open it in a browser")
    print(f"run file:  {run_file} ({run_file.stat().st_size / 1e3:.0f} kB)")
    return RecordingDemo(out, run_file, size, sim.n_ticks, result.metrics)


if __name__ == "__main__":
    main()
