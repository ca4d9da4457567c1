"""Table 1 reproduction: the comparison machinery on cases with known answers."""

import numpy as np
import trimesh

from kssf_qp.reproduce.table1 import Table1Config, line_points, run_table1


def _rod(length, radius=0.03):
    m = trimesh.creation.cylinder(radius=radius, height=length, sections=24)
    return np.asarray(m.vertices), np.asarray(m.faces)


def test_tiny_link_has_no_error():
    """A link much smaller than its distance to the box: COM == resultant."""
    V, F = _rod(0.002, radius=0.0005)
    res = run_table1(V, F, np.zeros(3), Table1Config(n_draws=10))
    for rep in ("line", "mesh"):
        assert res["measured"][rep]["norm_err_max_pct"] < 0.1, res["measured"]
        assert res["measured"][rep]["angle_max_deg"] < 0.05, res["measured"]


def test_longer_link_has_larger_error():
    V, F = _rod(0.10)
    short = run_table1(V, F, np.zeros(3), Table1Config(n_draws=20))
    V, F = _rod(0.40)
    long = run_table1(V, F, np.zeros(3), Table1Config(n_draws=20))
    for rep in ("line", "mesh"):
        assert long["measured"][rep]["norm_err_mean_pct"] > short["measured"][rep][
            "norm_err_mean_pct"]
        assert short["measured"][rep]["norm_err_mean_pct"] > 0
    assert long["gamma_margin_min"] > 0    # the region keeps gamma above eq. 2's bound


def test_line_points_span_the_principal_axis():
    V, _ = _rod(0.5)
    pts = line_points(V, 11)
    np.testing.assert_allclose(pts[:, :2], 0, atol=1e-9)       # cylinder axis is z
    np.testing.assert_allclose(sorted([pts[0, 2], pts[-1, 2]]), [-0.25, 0.25], atol=1e-9)
