"""The ``kssf-qp`` command line.

Each command group lives in its own module under ``kssf_qp.cli`` and exposes
``register(subparsers)``, which adds its parser(s) and sets ``func`` (a callable taking
the parsed ``argparse.Namespace`` and returning an exit code).

Exit codes: 0 on success, 2 on bad input (a :class:`~kssf_qp.errors.KssfError`, printed
on stderr), 1 on failure. A :class:`~kssf_qp.errors.KssfWarning` is one line on stderr
(``kssf-qp: warning: ...``) and does not change the exit code.
"""

from __future__ import annotations

import argparse
import importlib
import os
import sys
import warnings

# The control loop's linear algebra is on matrices of a few dozen rows: BLAS worker
# threads only add latency (see kssf_qp/controllers/blas_threads.py). Set before numpy loads.
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

from kssf_qp._jit import cache_is_cold
from kssf_qp.errors import KssfError, KssfWarning

#: Commands that run the compiled kernels (the first run compiles them: said on stderr).
COMPILING_COMMANDS = ("field", "validate", "run", "compare", "sweep", "bench", "reproduce")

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
    parser.add_argument("--version", action="version", version=f"%(prog)s {version()}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    sub.required = True
    for name in COMMAND_MODULES:
        importlib.import_module(name).register(sub)
    return parser


def version() -> str:
    """The installed distribution's version (the package's own in a bare checkout)."""
    from importlib.metadata import PackageNotFoundError
    from importlib.metadata import version as dist_version

    try:
        return dist_version("kssf-qp")
    except PackageNotFoundError:
        from kssf_qp import __version__

        return __version__


_shown: set[str] = set()


def _show_warning(message, category, filename, lineno, file=None, line=None,
                  _default=warnings.showwarning):
    """KssfWarnings as one line ``kssf-qp: warning: ...``, each text once per command (a
    comparison builds the same task once per controller); others as Python shows them."""
    if issubclass(category, KssfWarning):
        if str(message) not in _shown:
            _shown.add(str(message))
            print(f"kssf-qp: warning: {message}", file=file or sys.stderr)
    else:
        _default(message, category, filename, lineno, file, line)


def main(argv: list[str] | None = None) -> int:
    warnings.showwarning = _show_warning
    _shown.clear()
    parser = build_parser()
    args = parser.parse_args(argv)
    if args.command in COMPILING_COMMANDS and cache_is_cold():
        print("kssf-qp: compiling the numba kernels for this install (the first run after an "
              "install or an update; 1-3 minutes on a 2-core machine, cached afterwards)",
              file=sys.stderr)
    try:
        return int(args.func(args) or 0)
    except KssfError as exc:
        print(f"kssf-qp: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("kssf-qp: interrupted", file=sys.stderr)
        return 1
    except BrokenPipeError:  # the reader went away (``kssf-qp ... | head``): stop quietly
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())  # so that the exit's flush cannot fail again
        return 1
    except OSError as exc:  # a file that failed after the checks (disk full, ...)
        if not exc.filename:  # not about a file (a network timeout, ...): not ours to word
            raise
        print(f"kssf-qp: error: cannot write or read {exc.filename}: {exc.strerror or exc}",
              file=sys.stderr)
        return 1


if __name__ == "__main__":
    sys.exit(main())
