"""The kinematics tables' layout: sections tile their arrays, the header the kernel reads
names the same starts as the Python views, and packing checks names and shapes."""

from __future__ import annotations

import numpy as np
import pytest

from kssf_qp.errors import KssfError
from kssf_qp.robot import _kinematics_layout as KL


def _packable(lay):
    ints = {name: np.arange(int(np.prod(lay.shapes[name]))).reshape(lay.shapes[name])
            for name, _ in KL.ITAB}
    flts = {name: np.random.default_rng(0).normal(size=lay.shapes[name]) for name, _ in KL.FTAB}
    return ints, flts


@pytest.mark.parametrize("dims", [(7, 9, 8, 1, 10, 8), (14, 0, 3, 2, 0, 5), (3, 1, 0, 0, 2, 2)])
def test_sections_tile_the_arrays_and_the_header_names_their_starts(dims):
    lay = KL.layout(*dims)
    ints, flts = _packable(lay)
    itab, ftab = lay.pack(ints, flts)
    assert itab.dtype == np.int64 and not itab.flags.writeable and not ftab.flags.writeable
    np.testing.assert_array_equal(itab[KL.H_DIMS:KL.H_ITAB], dims)
    views = lay.table_views(itab, ftab)
    for table, arr, h, end in ((KL.ITAB, itab, KL.H_ITAB, len(itab)),
                               (KL.FTAB, ftab, KL.H_FTAB, len(ftab))):
        start = KL.HEADER if arr is itab else 0
        for i, (name, _) in enumerate(table):  # contiguous, in table order, no gap
            v = views[name]
            assert np.shares_memory(v, arr) or v.size == 0, name
            assert itab[h + i] == start, name
            np.testing.assert_array_equal(arr[start:start + v.size].reshape(v.shape),
                                          (ints if arr is itab else flts)[name])
            start += v.size
        assert itab[h + len(table)] == start == end
    dt = lay.out_dtype()  # the structured fields sit where the header says OUT's sections do
    assert dt.names == tuple(name for name, _ in KL.OUT)
    for i, name in enumerate(dt.names):
        sub, off = dt.fields[name]
        assert sub.shape == lay.shapes[name] and off == 8 * itab[KL.H_OUT + i], name
    assert dt.itemsize == 8 * itab[KL.H_OUT + len(KL.OUT)] == 8 * lay.out_size


def test_section_constants_are_table_positions():
    for prefix, table in (("I_", KL.ITAB), ("F_", KL.FTAB), ("O_", KL.OUT)):
        for i, (name, _) in enumerate(table):
            assert getattr(KL, prefix + name.upper()) == i, name
    for i, d in enumerate(KL.DIMS):
        assert getattr(KL, "D_" + d.upper()) == i


def test_pack_rejects_a_wrong_shape_or_a_missing_table():
    lay = KL.layout(7, 2, 2, 1, 3, 4)
    ints, flts = _packable(lay)
    with pytest.raises(KssfError, match=r"cp_mask: shape \(2, 7\) expected, got \(2, 6\)"):
        lay.pack(ints, {**flts, "cp_mask": np.zeros((2, 6))})
    del ints["ee_u"]
    with pytest.raises(KssfError, match="kinematics tables: need"):
        lay.pack(ints, flts)


def test_a_plan_reads_its_views_from_the_packed_tables(robot):
    """The numpy reference reads the same tables as the kernel: views, not copies."""
    from kssf_qp.robot.kinematics import KinematicsPlan

    plan = KinematicsPlan(robot, use_numba=False)
    for name, _ in KL.ITAB[1:]:
        assert np.shares_memory(getattr(plan, name), plan._itab), name
    assert np.shares_memory(plan._joints_arr, plan._itab)
    np.testing.assert_array_equal(plan._joints_arr, plan.joints)
    for name, _ in KL.FTAB:
        assert np.shares_memory(getattr(plan, name), plan._ftab), name
    lay = plan._lay
    assert lay.dims == {"n": robot.n, "P": len(robot.control_points),
                        "L": len(robot.link_sources), "A": len(robot.arms),
                        "C": robot.capsules.C, "U": len(plan.joints)}
