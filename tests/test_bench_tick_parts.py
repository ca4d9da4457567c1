"""`kssf-qp bench tick-parts` accounts for the compiled parts of the tick and leaves numba
as it found it (no timing assertions: the figures are the benchmark's output)."""

from __future__ import annotations

import json

import pytest

from kssf_qp import _jit


@pytest.mark.skipif(not _jit.enabled(), reason="numba disabled (KSSF_QP_NO_NUMBA=1)")
def test_parts_are_the_kernels_of_the_tick_and_the_patch_is_undone(tmp_path):
    from numba.core.registry import CPUDispatcher

    from kssf_qp.bench.tick_parts import run_tick_parts
    from kssf_qp.cli.main import main

    res = run_tick_parts("baxter_full", "hqp", n_ticks=20, warmup=5, verbose=False)
    parts = res["parts_us"]
    # the cascade, the field's evasion, the distance rows, the kinematics kernel held as
    # an attribute, and Pinocchio: each seen, each a positive time per tick
    for name in ("run_levels", "evasion_tick", "damper_rows", "_derive_kernel",
                 "pinocchio.computeJointJacobians"):
        assert parts.get(name, 0.0) > 0.0, (name, parts)
    assert res["parts_sum_us"] == pytest.approx(sum(parts.values()), abs=0.2)
    assert 0.0 < res["parts_share"] < 1.0
    assert res["tick_us"]["timed_mean"] > 0.0 and res["tick_us"]["untimed_median"] > 0.0
    assert "__call__" not in vars(CPUDispatcher)  # numba as it was
    out = tmp_path / "parts.json"
    assert main(["bench", "tick-parts", "--ticks", "10", "--case", "panda_free",
                 "--json", str(out)]) in (0, None)
    got = json.loads(out.read_text())
    assert got["case"] == "panda_free" and "run_levels" in got["parts_us"]
