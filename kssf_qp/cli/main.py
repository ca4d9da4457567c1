"""The ``kssf-qp`` command line.

Each command group lives in its own module under ``kssf_qp.cli`` and exposes
``register(subparsers)``, which adds its parser(s) and sets ``func`` (a callable taking
the parsed ``argparse.Namespace`` and returning an exit code).

Exit codes: 0 on success, 2 on bad input (a :class:`~kssf_qp.errors.KssfError`, printed
on stderr), 1 on failure.
"""

from __future__ import annotations

import argparse
import importlib
import os
import sys

# The control loop's linear algebra is on matrices of a few dozen rows: BLAS worker
# threads only add latency (see kssf_qp/controllers/blas_threads.py). Set before numpy loads.
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

from kssf_qp.errors import KssfError

#: Command modules, in the order their commands appear in ``--help``.
COMMAND_MODULES = [
    "kssf_qp.cli.field_cmd",
    "kssf_qp.cli.run_cmd",
    "kssf_qp.cli.sweep_cmd",
    "kssf_qp.cli.bench_cmd",
    "kssf_qp.cli.reproduce_cmd",
    "kssf_qp.cli.schema_cmd",
]


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="kssf-qp",
        description="Kinetostatic safety field + task-priority QP control for redundant arms.",
    )
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    sub.required = True
    for name in COMMAND_MODULES:
        importlib.import_module(name).register(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except KssfError as exc:
        print(f"kssf-qp: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("kssf-qp: interrupted", file=sys.stderr)
        return 1


if __name__ == "__main__":
    sys.exit(main())
