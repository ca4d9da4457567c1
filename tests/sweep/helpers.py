"""Small sweep files and row comparisons for the sweep tests."""

import math
from pathlib import Path

import yaml

ROOT = Path(__file__).resolve().parents[2]

#: Columns that depend on the machine's timing, not on the scenario.
TIMING = {"tick_us_median", "tick_us_p99", "tick_us_max", "deadline_misses", "sim_wall_s",
          "worker_pid"}


def write_sweep(tmp_path: Path, **changes) -> Path:
    """A 3-scenario Panda approach sweep (0.4 s runs) with ``changes`` to its keys."""
    cfg = {
        "name": "tiny", "seed": 5, "n": 3, "controllers": ["none", "hqp"],
        "task": str(ROOT / "tasks" / "panda_moving_obstacle.yaml"),
        "family": {"type": "approach", "speed_mps": [1.5, 2.0], "distance_m": [0.6, 0.7]},
        "duration_s": 0.4,
        "params": {"controllers.hqp.evasion.k_v": {"uniform": [0.03, 0.08]}},
    }
    for k, v in changes.items():
        if v is None:
            cfg.pop(k, None)
        else:
            cfg[k] = v
    p = tmp_path / "tiny.yaml"
    p.write_text(yaml.safe_dump(cfg, sort_keys=False))
    return p


def assert_same_rows(got: list[dict], want: list[dict]) -> None:
    """The same (index, controller) rows with the same values, timing columns aside; floats
    to 1e-4 relative (the QP solvers' tolerances: a worker process's single-threaded BLAS
    sums in another order, and DAQP's 1e-6 primal tolerance lets slack values move by
    that much)."""
    a, b = comparable(got), comparable(want)
    assert a.keys() == b.keys()
    for key in a:
        ra, rb = a[key], b[key]
        assert ra.keys() == rb.keys(), key
        for k in ra:
            x, y = ra[k], rb[k]
            if isinstance(x, float) and isinstance(y, float):
                assert math.isclose(x, y, rel_tol=1e-4, abs_tol=1e-6) or (
                    math.isnan(x) and math.isnan(y)), (key, k, x, y)
            else:
                assert x == y, (key, k, x, y)


def comparable(rows: list[dict]) -> dict:
    """Rows keyed by (index, controller) without the timing columns."""
    return {(r["index"], r["controller"]): {k: v for k, v in r.items() if k not in TIMING}
            for r in rows}
