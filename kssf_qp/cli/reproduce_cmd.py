"""``kssf-qp reproduce {fig5,table1,exp2,gradient,all}``: the paper's results on this machine.

Each command prints its table beside the paper's numbers and, with ``--json``, writes the
result (without the bulky figure arrays); ``--out DIR`` writes the figures. ``all`` runs
every reproduction and writes ``REPRODUCTION.md`` (:mod:`kssf_qp.reproduce.report`).
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from kssf_qp.errors import ConfigError


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "reproduce",
        help="reproduce a figure or table of the paper",
        description="Reproduce fig. 5, Table 1, experiment #2 or the gradient study, "
        "or all of them with a side-by-side report.",
    )
    rsub = p.add_subparsers(dest="what", metavar="WHAT")
    rsub.required = True

    q = rsub.add_parser(
        "fig5",
        help="fig. 5: off-line time vs triangles, on-line time",
        description="Runs `kssf-qp bench field` and fits the off-line times (fig. 5).",
    )
    q.add_argument("--json", type=Path, default=None, metavar="FILE")
    q.add_argument("--out", type=Path, default=None, metavar="DIR", help="write fig5.png into DIR")
    q.add_argument("--quick", action="store_true", help="small meshes (smoke test, not figures)")
    q.add_argument("--clock", choices=("wall", "cpu"), default="wall")
    q.set_defaults(func=cmd_fig5)

    q = rsub.add_parser(
        "table1",
        help="Table 1: COM vs line / mesh resultant displacement",
        description="Evasive displacement at a Baxter forearm link's COM against the "
        "resultant over points of the link. Setups: 'paper' (joint-to-joint line, as many "
        "line points as mesh triangles, box 0.5-1.0 m away; default), 'axis' (the mesh's "
        "principal axis, 20 points, box 0.3-1.0 m), 'both'.",
    )
    q.add_argument("--json", type=Path, default=None, metavar="FILE")
    q.add_argument("--setup", choices=("paper", "axis", "both"), default="paper")
    q.add_argument("--draws", type=int, default=100, help="random draws (default 100)")
    q.add_argument("--seed", type=int, default=0)
    q.add_argument("--seeds", type=int, default=1,
                   help="repeat with seeds seed..seed+K-1 and report the range (default 1)")
    q.set_defaults(func=cmd_table1)

    q = rsub.add_parser(
        "exp2",
        help="experiment #2: min distance vs human arm speed",
        description="Static vs kinetostatic field against a virtual forearm approaching "
        "at peak speeds 0.25 to 2.5 m/s, each reached (fig. 16).",
    )
    q.add_argument("--json", type=Path, default=None, metavar="FILE")
    q.add_argument("--out", type=Path, default=None, metavar="DIR",
                   help="write exp2.png and exp2_fig16.png into DIR")
    q.add_argument("--controller", default="pinv", choices=("pinv", "hqp"))
    q.add_argument("--speeds", default=None, metavar="V,V,...",
                   help="peak speeds [m/s] (default 0.25,0.5,1,1.5,2,2.5)")
    q.add_argument("--travel-m", type=float, default=None, metavar="M",
                   help="forearm travel [m] (default: the task's 0.6; 0.55 leaves 8 cm)")
    q.add_argument("--accel-fraction", type=float, default=None, metavar="F",
                   help="fraction of the travel spent accelerating (default 0.25)")
    q.add_argument("--task-accel", action="store_true",
                   help="keep the task file's a_max (peak speeds above ~1.1 m/s not reached)")
    q.add_argument("--settle-s", type=float, default=0.5, metavar="S")
    q.set_defaults(func=cmd_exp2)

    q = rsub.add_parser(
        "gradient",
        help="where the kinetostatic gradient points toward the source",
        description="Closed-form reversal speed of the gradient on the approach line "
        "against a scan of the field, for a forearm box at gamma 2.75.",
    )
    q.add_argument("--json", type=Path, default=None, metavar="FILE")
    q.add_argument("--out", type=Path, default=None, metavar="DIR",
                   help="write gradient_reversal.png into DIR")
    q.add_argument("--quick", action="store_true", help="coarse grid (smoke test)")
    q.set_defaults(func=cmd_gradient)

    q = rsub.add_parser(
        "all",
        help="every reproduction and REPRODUCTION.md",
        description="Table 1, experiment #2, gradient, fig. 5; writes their JSON, text, "
        "figures and REPRODUCTION.md (paper value, ours, setup, verdict) into DIR.",
    )
    q.add_argument("--out", type=Path, default=Path("docs/results"), metavar="DIR")
    q.add_argument("--controller", default="pinv", choices=("pinv", "hqp"))
    q.add_argument("--quick", action="store_true",
                   help="tiny runs (smoke test; the numbers mean nothing)")
    q.add_argument("--clock", choices=("wall", "cpu"), default="wall",
                   help="fig. 5 timing clock (cpu: this process's CPU time, shared machines)")
    q.set_defaults(func=cmd_all)


def _dump(obj: dict, path: Path | None) -> None:
    from kssf_qp.reproduce.report import json_ready

    if path is not None:
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(json.dumps(json_ready(obj), indent=2))
        print(f"wrote {path}")


def cmd_fig5(args) -> int:
    from kssf_qp.reproduce.fig5 import run_fig5
    from kssf_qp.reproduce.figures import plot_fig5
    from kssf_qp.reproduce.text import fig5_text

    res = run_fig5(quick=args.quick, clock=args.clock)
    print(fig5_text(res))
    if args.out is not None:
        res["plot"] = str(plot_fig5(res, args.out / "fig5.png"))
        print(f"wrote {res['plot']}")
    _dump(res, args.json)
    return 0


def cmd_table1(args) -> int:
    from kssf_qp.reproduce.table1 import SETUPS, baxter_forearm, run_setup
    from kssf_qp.reproduce.text import table1_text

    if args.draws < 1:
        raise ConfigError("--draws", f"must be >= 1, got {args.draws}")
    if args.seeds < 1:
        raise ConfigError("--seeds", f"must be >= 1, got {args.seeds}")
    link = baxter_forearm()
    names = list(SETUPS) if args.setup == "both" else [args.setup]
    res = {n: run_setup(link, n, n_draws=args.draws, seed=args.seed, seeds=args.seeds)
           for n in names}
    print(table1_text(res))
    _dump(res, args.json)
    return 0


def _speeds(text: str | None):
    from kssf_qp.reproduce.exp2 import SPEEDS_MPS

    if text is None:
        return SPEEDS_MPS
    try:
        return tuple(float(x) for x in text.split(",") if x.strip())
    except ValueError:
        raise ConfigError("--speeds", f"must be numbers separated by commas, got {text!r}") \
            from None


def cmd_exp2(args) -> int:
    from kssf_qp.reproduce.exp2 import ACCEL_FRACTION, run_exp2
    from kssf_qp.reproduce.text import exp2_text

    if args.task_accel and args.accel_fraction is not None:
        raise ConfigError("--accel-fraction", "give either --accel-fraction or --task-accel")
    frac = None if args.task_accel else (args.accel_fraction or ACCEL_FRACTION)
    res = run_exp2(controller=args.controller, out_dir=args.out, speeds_mps=_speeds(args.speeds),
                   settle_s=args.settle_s, accel_fraction=frac, travel_m=args.travel_m,
                   progress=print)
    print(exp2_text(res))
    _dump(res, args.json)
    return 0


def cmd_gradient(args) -> int:
    from kssf_qp.reproduce.figures import plot_gradient_reversal
    from kssf_qp.reproduce.gradient import GradientConfig, run_gradient
    from kssf_qp.reproduce.text import gradient_text

    cfg = GradientConfig(n_distances=6, grid=(20, 15)) if args.quick else GradientConfig()
    res = run_gradient(cfg)
    print(gradient_text(res))
    if args.out is not None:
        res["plot"] = str(plot_gradient_reversal(res, args.out / "gradient_reversal.png"))
        print(f"wrote {res['plot']}")
    _dump(res, args.json)
    return 0


def cmd_all(args) -> int:
    from kssf_qp.reproduce.report import run_all

    run_all(args.out, controller=args.controller, quick=args.quick, clock=args.clock)
    return 0
