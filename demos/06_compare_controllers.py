"""06 -- The same task under three controllers: none vs pinv (eq. 13) vs hqp.

Runs ``tasks/panda_moving_obstacle.yaml`` (a box sweeps past the Panda's elbow) with

* ``none``: plain closed-loop inverse kinematics, the hand task only: the box hits the arm;
* ``pinv``: the paper's controller, ``qdot = m qdot_T + (I - m J^+ J) qdot0`` (eq. 13),
  qdot0 from the evasive displacements of eq. 11 and m(SF) of figs. 9-10;
* ``hqp``: the task-priority QP (proxsuite) with the same evasion, relaxation and the
  joint limits as hard constraints;

and prints one row per controller: smallest coal distance to the box, hand errors, the
smallest relaxation m, the time spent relaxed, protective stops and limit violations.
The default duration ends just after the box's closest approach (t = 3.5 s).

Run: ``python demos/06_compare_controllers.py [--duration S] [--tick-budget-s S]``.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from kssf_qp.scenario.build import build_simulation, load_task

ROOT = Path(__file__).resolve().parents[1]

#: (metric key, column title, scale to the shown unit)
COLUMNS = (
    ("min_distance_obstacle_m", "d_min [cm]", 100.0),
    ("ee_position_error_max_m", "e_max [mm]", 1000.0),
    ("ee_position_error_rms_m", "e_rms [mm]", 1000.0),
    ("relaxation_min_m", "m_min", 1.0),
    ("relaxed_time_s", "relaxed [s]", 1.0),
    ("protective_stops", "stops", 1.0),
    ("joint_position_violations", "q viol.", 1.0),
    ("tick_us_median", "tick [us]", 1.0),
)


def main(argv=None) -> dict[str, dict]:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--task", type=Path, default=ROOT / "tasks" / "panda_moving_obstacle.yaml")
    ap.add_argument("--controllers", default="none,pinv,hqp", help="comma-separated names")
    ap.add_argument("--duration", type=float, default=3.5, help="simulated time [s]")
    ap.add_argument("--tick-budget-s", type=float, default=None,
                    help="fail-safe tick budget [s] (default: the task file's tick_budget_s)")
    args = ap.parse_args(argv)
    names = [n.strip() for n in args.controllers.split(",") if n.strip()]
    table: dict[str, dict] = {}
    for name in names:
        spec = load_task(args.task)  # fresh spec per run: the budget override is per controller
        if args.tick_budget_s is not None:
            cfg = dict(spec.controllers.get(name, {}))
            cfg["failsafe"] = {**cfg.get("failsafe", {}), "max_tick_s": args.tick_budget_s}
            spec.controllers[name] = cfg
        table[name] = build_simulation(spec, name, duration_s=args.duration).run().metrics
        print(f"ran {name} ({args.duration:g} s)")
    print(f"{'controller':10s}" + "".join(f"{title:>13s}" for _, title, _ in COLUMNS))
    for name, metrics in table.items():
        cells = []
        for key, _, scale in COLUMNS:
            value = metrics[key]
            cells.append(f"{'n/a':>13s}" if value is None else f"{value * scale:13.4g}")
        print(f"{name:10s}" + "".join(cells))
    return table


if __name__ == "__main__":
    main()
