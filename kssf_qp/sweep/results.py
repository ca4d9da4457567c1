"""A sweep's row files: the append-only log, and the Parquet and CSV tables made from it.

``rows.jsonl`` gets one JSON object per (scenario, controller) the moment its scenario
finishes (flushed, so an interruption keeps every finished row); it is what a resumed
sweep reads. ``rows.parquet`` (pyarrow) and ``rows.csv`` are written from it at the end,
sorted by scenario index and the sweep's controller order, one column per parameter and
metric (a column whose values are not all numbers, booleans or empty is text).
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

from kssf_qp.errors import KssfError

LOG = "rows.jsonl"


class RowLog:
    """Appends rows to ``out/rows.jsonl`` (a context manager; one line per row). A torn
    last line left by an interruption is cut off first, so the next row starts a line."""

    def __init__(self, out: Path):
        self.path = Path(out) / LOG

    def __enter__(self) -> RowLog:
        if self.path.is_file():
            data = self.path.read_bytes()
            if data and not data.endswith(b"\n"):
                with self.path.open("r+b") as f:
                    f.truncate(data.rfind(b"\n") + 1)
        self._f = self.path.open("a", encoding="utf-8")
        return self

    def write(self, rows: list[dict]) -> None:
        for r in rows:
            self._f.write(json.dumps(_jsonable(r), allow_nan=False) + "\n")
        self._f.flush()

    def __exit__(self, *exc) -> None:
        self._f.close()


def _jsonable(row: dict) -> dict:
    out = {}
    for k, v in row.items():
        if hasattr(v, "item"):
            v = v.item()
        if isinstance(v, float) and not math.isfinite(v):
            v = None
        out[k] = v
    return out


def read_rows(out: Path) -> list[dict]:
    """Every row logged in ``out`` (a torn last line from an interruption is dropped)."""
    path = Path(out) / LOG
    if not path.is_file():
        return []
    rows = []
    lines = path.read_text(encoding="utf-8").splitlines()
    for k, line in enumerate(lines):
        if not line.strip():
            continue
        try:
            rows.append(json.loads(line))
        except json.JSONDecodeError:
            if k == len(lines) - 1:
                continue
            raise KssfError(f"{path}: line {k + 1} is not a JSON row") from None
    return rows


def done_indices(rows: list[dict], controllers) -> set[int]:
    """Scenarios whose rows for every controller are present."""
    seen: dict[int, set[str]] = {}
    for r in rows:
        seen.setdefault(int(r["index"]), set()).add(r["controller"])
    need = set(controllers)
    return {i for i, names in seen.items() if need <= names}


def table_rows(rows: list[dict], controllers) -> list[dict]:
    """One row per (scenario, controller) of the sweep (the last logged one wins),
    sorted by index, then the sweep's controller order."""
    order = {n: k for k, n in enumerate(controllers)}
    latest: dict[tuple[int, str], dict] = {}
    for r in rows:
        if r["controller"] in order:
            latest[(int(r["index"]), r["controller"])] = r
    return [latest[k] for k in sorted(latest, key=lambda k: (k[0], order[k[1]]))]


def columns(rows: list[dict]) -> list[str]:
    """Column names in first-seen order."""
    return list(dict.fromkeys(k for r in rows for k in r))


def write_tables(rows: list[dict], out: Path) -> list[Path]:
    """``rows.parquet`` and ``rows.csv`` of ``rows``."""
    import pyarrow as pa
    import pyarrow.csv as pacsv
    import pyarrow.parquet as pq

    cols = columns(rows)
    data = {}
    for c in cols:
        vals = [r.get(c) for r in rows]
        kinds = {type(v) for v in vals if v is not None}
        if kinds <= {bool} or kinds <= {int} or kinds <= {int, float}:
            data[c] = vals
        else:
            data[c] = [None if v is None else (v if isinstance(v, str) else json.dumps(v))
                       for v in vals]
    table = pa.table(data) if cols else pa.table({})
    out = Path(out)
    pq.write_table(table, out / "rows.parquet")
    pacsv.write_csv(table, out / "rows.csv")
    return [out / "rows.parquet", out / "rows.csv"]


def read_table(out: Path) -> list[dict]:
    """``rows.parquet`` back as a list of row dicts."""
    import pyarrow.parquet as pq

    return pq.read_table(Path(out) / "rows.parquet").to_pylist()


def finish(spec, out: Path, throughput: dict[str, Any]) -> dict:
    """Write the tables, ``summary.json``, ``summary.md`` and the plots of ``out``."""
    from kssf_qp.sweep.plots import plot_sweep
    from kssf_qp.sweep.summary import markdown, summarize

    rows = table_rows(read_rows(out), spec.controllers)
    write_tables(rows, out)
    summary = summarize(spec, rows)
    summary["throughput"] = throughput
    (Path(out) / "summary.json").write_text(json.dumps(summary, indent=2, allow_nan=False))
    (Path(out) / "summary.md").write_text(markdown(summary))
    summary["plots"] = [str(p) for p in plot_sweep(spec, rows, out)]
    return summary
