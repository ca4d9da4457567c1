"""``kssf-qp bench NAME [--json PATH]``: run a benchmark, print it, optionally save JSON.

Benchmarks are discovered from :mod:`kssf_qp.bench`: every module there that defines
``BENCH_NAME``, ``BENCH_HELP``, ``add_arguments(parser)`` and ``run(args) -> dict``
becomes a subcommand (see :mod:`kssf_qp.bench`). :data:`BENCHES` maps each name to its
``(add_arguments, run)`` pair after :func:`register` has run.
"""

from __future__ import annotations

import argparse
import importlib
import json
import pkgutil
from collections.abc import Callable
from pathlib import Path

import kssf_qp.bench

#: name -> (add_arguments, run), filled by :func:`discover`.
BENCHES: dict[str, tuple[Callable, Callable]] = {}


def discover() -> dict[str, tuple[Callable, Callable]]:
    """Import every module of :mod:`kssf_qp.bench` that declares ``BENCH_NAME``.

    A module that fails to import is listed under its module name and exits with its
    error when run, so the other commands keep working.
    """
    found: dict[str, tuple[Callable, Callable, str]] = {}
    for info in sorted(pkgutil.iter_modules(kssf_qp.bench.__path__), key=lambda i: i.name):
        try:
            mod = importlib.import_module(f"kssf_qp.bench.{info.name}")
        except Exception as exc:  # one broken benchmark must not break the whole CLI
            found[info.name] = (_no_args, _broken(info.name, exc), f"(unavailable: {exc})")
            continue
        name = getattr(mod, "BENCH_NAME", None)
        if name:
            found[name] = (mod.add_arguments, mod.run, getattr(mod, "BENCH_HELP", ""))
    return found


def _no_args(parser: argparse.ArgumentParser) -> None:
    pass


def _broken(name: str, exc: Exception) -> Callable[[argparse.Namespace], dict]:
    def run(args: argparse.Namespace) -> dict:
        raise SystemExit(f"kssf-qp: bench {name} is unavailable: {type(exc).__name__}: {exc}")

    return run


def register(subparsers) -> None:
    """Add the ``bench`` group with one subcommand per discovered benchmark."""
    p = subparsers.add_parser("bench", help="run a benchmark (timings as JSON, never asserted)")
    sub = p.add_subparsers(dest="bench_name", metavar="BENCH")
    sub.required = True
    for name, (add_args, run, help_text) in discover().items():
        BENCHES[name] = (add_args, run)
        b = sub.add_parser(name, help=help_text, description=help_text)
        b.add_argument("--json", metavar="PATH", default=None, help="also write the results here")
        add_args(b)
        b.set_defaults(func=_runner(run))


def _runner(run: Callable[[argparse.Namespace], dict]) -> Callable[[argparse.Namespace], int]:
    def func(args: argparse.Namespace) -> int:
        result = run(args)
        if args.json:
            path = Path(args.json)
            if path.parent and not path.parent.exists():
                path.parent.mkdir(parents=True, exist_ok=True)
            path.write_text(json.dumps(result, indent=2) + "\n")
            print(f"wrote {path}")
        return 0

    return func
