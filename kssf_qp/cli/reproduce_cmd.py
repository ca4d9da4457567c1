"""``kssf-qp reproduce {fig5,table1,exp2}``: the paper's figures and tables on this machine."""

from __future__ import annotations

import argparse
import json
from pathlib import Path


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "reproduce",
        help="reproduce a figure or table of the paper",
        description="Reproduce fig. 5, Table 1 or experiment #2 of the paper.",
    )
    rsub = p.add_subparsers(dest="what", metavar="WHAT")
    rsub.required = True

    q = rsub.add_parser(
        "fig5",
        help="fig. 5: off-line and on-line field computation times",
        description="Same as `kssf-qp bench field`.",
    )
    q.add_argument("--json", type=Path, default=None, metavar="FILE")
    q.set_defaults(func=cmd_fig5)

    q = rsub.add_parser(
        "table1",
        help="Table 1: COM vs line / mesh resultant displacement",
        description="Evasive displacement at a Baxter forearm link's COM "
        "against the resultant over points of the link.",
    )
    q.add_argument("--json", type=Path, default=None, metavar="FILE")
    q.add_argument("--draws", type=int, default=100, help="random draws (default 100)")
    q.add_argument("--seed", type=int, default=0)
    q.set_defaults(func=cmd_table1)

    q = rsub.add_parser(
        "exp2",
        help="experiment #2: min distance vs human arm speed",
        description="Static vs kinetostatic field against a virtual forearm "
        "approaching at three speeds (fig. 16).",
    )
    q.add_argument("--json", type=Path, default=None, metavar="FILE")
    q.add_argument("--out", type=Path, default=None, metavar="DIR", help="write the plot into DIR")
    q.add_argument("--controller", default="pinv", choices=("pinv", "hqp"))
    q.set_defaults(func=cmd_exp2)


def _dump(obj: dict, path: Path | None) -> None:
    if path is not None:
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(json.dumps(obj, indent=2))
        print(f"wrote {path}")


def cmd_fig5(args) -> int:
    from kssf_qp.bench import field as bench_field

    parser = argparse.ArgumentParser()
    bench_field.add_arguments(parser)
    res = bench_field.run(parser.parse_args([]))
    _dump(res, args.json)
    return 0


def cmd_table1(args) -> int:
    from kssf_qp.errors import ConfigError
    from kssf_qp.reproduce.table1 import Table1Config, baxter_forearm, run_table1

    if args.draws < 1:
        raise ConfigError("--draws", f"must be >= 1, got {args.draws}")
    link = baxter_forearm()
    res = run_table1(
        link.vertices, link.faces, link.com, Table1Config(n_draws=args.draws, seed=args.seed)
    )
    res["link"] = link.name
    print(
        f"Table 1 -- link {link.name} ({res['link_triangles']} triangles), "
        f"{res['draws']} random box poses and velocities, gamma {res['gamma']:g}"
    )
    print(f"resultant = {res['resultant']}")
    rows = [
        ("Vector norm error (max abs.)", "norm_err_max_pct", None, "%"),
        ("Vector norm error (mean +- SD)", "norm_err_mean_pct", "norm_err_sd_pct", "%"),
        ("Angle deviation (max abs.)", "angle_max_deg", None, " deg"),
        ("Angle deviation (mean +- SD)", "angle_mean_deg", "angle_sd_deg", " deg"),
    ]
    print(
        f"{'':32} {'line (ours)':>18} {'line (paper)':>18} {'mesh (ours)':>18} {'mesh (paper)':>18}"
    )

    def cell(d, k, sd, unit):
        return f"{d[k]:.2f}{unit}" if sd is None else f"{d[k]:.2f}+-{d[sd]:.2f}{unit}"

    for label, k, sd, unit in rows:
        print(
            f"{label:32} "
            + " ".join(
                f"{cell(src[rep], k, sd, unit):>18}"
                for rep in ("line", "mesh")
                for src in (res["measured"], res["paper"])
            )
        )
    if res["gamma_margin_min"] < 0:
        print(
            f"warning: gamma below eq. 2's bound on some draws "
            f"(margin {res['gamma_margin_min']:.3g})"
        )
    _dump(res, args.json)
    return 0


def cmd_exp2(args) -> int:
    from kssf_qp.reproduce.exp2 import run_exp2

    res = run_exp2(controller=args.controller, out_dir=args.out)
    print("experiment #2 -- increase of the minimum robot-forearm distance over the no-safety run")
    print(f"{'speed [m/s]':>12} {'static [%]':>12} {'kinetostatic [%]':>18}")
    for v, s, k in zip(
        res["speeds_mps"], res["static_increase_pct"], res["kinetostatic_increase_pct"], strict=True
    ):
        print(f"{v:12.2f} {s:12.1f} {k:18.1f}")
    print("paper (fast speed): static +6.6 %, kinetostatic +19.3 %")
    _dump(res, args.json)
    return 0
