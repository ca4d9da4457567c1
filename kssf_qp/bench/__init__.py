"""Benchmarks run by ``kssf-qp bench NAME [--json PATH]``.

Each benchmark is a module in this package that defines::

    BENCH_NAME: str                         # the subcommand name, e.g. "field"
    BENCH_HELP: str                         # one line for --help
    def add_arguments(parser) -> None       # its own options (``--json`` is added for it)
    def run(args) -> dict                   # measures; returns a JSON-serialisable dict

:mod:`kssf_qp.cli.bench_cmd` discovers these modules, so adding ``bench tick`` means adding
``kssf_qp/bench/tick.py``. Timings are medians of repeated runs (``timing.median_time``);
they are measurements, never assertions.
"""
