"""Fig. 5 of the paper: off-line coefficient time against N, and the constant on-line time.

The measurements are those of ``kssf-qp bench field`` (:mod:`kssf_qp.bench.field`):
:meth:`SafetyField.from_mesh` (validation + closed-form moments) for meshes from the
12-triangle box through subdivisions of it and of a real robot link to a
10^6-triangle torus, and one ``value(r, v)`` call of each field from Python; medians of
repeated runs. This module adds what fig. 5 shows: a straight-line fit ``t = a + b N``
of the off-line time (least squares over the meshes with ``N >= FIT_MIN_TRIANGLES``, where
the fixed per-call cost no longer dominates), the log-log slope over the same meshes
(1 for O(N)), and the spread of the on-line time over N, beside the paper's numbers
(:data:`PAPER`: 0.9 us on an Intel Core i7-4650U, N from 12 to 10,662; the off-line
times are only drawn in the paper's figure, not given as numbers).
"""

from __future__ import annotations

import argparse

import numpy as np

#: The paper's setup and numbers (sec. 2.3, Remark 1, fig. 5).
PAPER = {
    "online_us": 0.9,
    "triangles_range": [12, 10662],
    "machine": "Intel Core i7-4650U (1.7 GHz)",
    "offline": "approximately linear in N (fig. 5a; values only drawn, not stated)",
}
#: Meshes with at least this many triangles enter the linear fit and the slope.
FIT_MIN_TRIANGLES = 1000


def summarize(bench: dict) -> dict:
    """Fit and on-line spread from a :func:`kssf_qp.bench.field.run` result (see module
    docstring). Keys: ``offline`` (the bench rows), ``fit`` ``{a_s, b_s_per_triangle,
    loglog_slope, r2, min_triangles}``, ``online_us`` ``{min, median, max,
    max_over_min, loglog_slope}`` (the slope of log time against log N over all meshes:
    0 when the time does not depend on N, whatever the scatter), ``paper``, ``machine``,
    ``clock``, ``quick``."""
    rows = sorted(bench["offline"], key=lambda r: r["triangles"])
    n = np.array([r["triangles"] for r in rows], float)
    t = np.array([r["seconds"] for r in rows])
    big = n >= FIT_MIN_TRIANGLES
    if big.sum() < 2:
        big = np.ones_like(n, dtype=bool)
    b, a = np.polyfit(n[big], t[big], 1)
    pred = a + b * n[big]
    ss = float(((t[big] - t[big].mean()) ** 2).sum())
    r2 = 1.0 - float(((t[big] - pred) ** 2).sum()) / ss if ss > 0 else 1.0
    slope = float(np.polyfit(np.log(n[big]), np.log(t[big]), 1)[0])
    on = np.array([r["online_value_us"] for r in rows])
    return {
        "offline": rows,
        "fit": {"a_s": float(a), "b_s_per_triangle": float(b), "loglog_slope": slope,
                "r2": r2, "min_triangles": int(n[big].min())},
        "online_us": {"min": float(on.min()), "median": float(np.median(on)),
                      "max": float(on.max()), "max_over_min": float(on.max() / on.min()),
                      "loglog_slope": float(np.polyfit(np.log(n), np.log(on), 1)[0])},
        "paper": PAPER,
        "machine": bench.get("machine"),
        "clock": bench.get("clock"),
        "quick": bench.get("quick"),
    }


def run_fig5(quick: bool = False, clock: str = "wall") -> dict:
    """Run the field benchmark (it prints its own table) and :func:`summarize` it."""
    from kssf_qp.bench import field as bench_field

    bench = bench_field.run(argparse.Namespace(quick=quick, clock=clock))
    return summarize(bench)
