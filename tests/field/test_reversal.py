"""gradient_reversal_speed against an independent scan of eq. 1 integrated by quadrature.

The reference never uses the moment form: it averages the elementary field (eq. 1) over
the mesh with Radon's degree-5 rule, takes the radial derivative by central differences
and locates its sign change over a scan of speeds.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from kssf_qp.errors import FieldInputError
from kssf_qp.field import SafetyField, elementary_field, gradient_reversal_speed

from .helpers import random_mesh
from .quadrature import mesh_average


def _radial_derivative(field, r, v, h=1e-5):
    """d/dt CSF(r + t u_hat, v) at t = 0 from quadrature of eq. 1 (no moment form)."""
    uh = (r - field.m1) / np.linalg.norm(r - field.m1)

    def csf(p):
        return mesh_average(field.vertices, field.faces, field.weighting,
                            lambda pts: elementary_field(pts, p, v, field.gamma))

    return (csf(r + h * uh) - csf(r - h * uh)) / (2 * h)


def _scan_threshold(field, r, w, s_max=40.0, n=81):
    """First speed where the radial derivative turns negative: grid scan, then bisection."""
    speeds = np.linspace(0.0, s_max, n)
    signs = [_radial_derivative(field, r, s * w) for s in speeds]
    assert signs[0] > 0
    k = next((i for i, g in enumerate(signs) if g < 0), None)
    if k is None:
        return math.inf
    lo, hi = speeds[k - 1], speeds[k]
    for _ in range(40):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if _radial_derivative(field, r, mid * w) > 0 else (lo, mid)
    return 0.5 * (lo + hi)


@pytest.mark.parametrize("weighting", ["triangle", "area"])
def test_threshold_matches_a_quadrature_scan_on_random_meshes(weighting):
    rng = np.random.default_rng(3)
    verts, faces = random_mesh(rng, 12, 16, scale=0.2)
    field = SafetyField.from_mesh(verts, faces, 0.7, weighting)
    found = 0
    for _ in range(6):
        r = field.m1 + rng.normal(size=3) * 0.6
        w = rng.normal(size=3)
        w /= np.linalg.norm(w)
        s_closed = gradient_reversal_speed(field, r, w)
        s_scan = _scan_threshold(field, r, w)
        if math.isinf(s_closed):
            assert math.isinf(s_scan)
            continue
        found += 1
        assert s_scan == pytest.approx(s_closed, rel=1e-6), (r, w)
    assert found >= 2  # the draw exercises finite thresholds, not only 'never'


def test_approach_line_closed_form_for_the_forearm_box():
    field = SafetyField.box([0.08, 0.08, 0.28], 2.75)
    C = np.asarray(field.cov)
    for r in ([0.3, 0.0, 0.0], [0.0, 0.5, 0.2], [0.1, -0.2, 0.9]):
        r = np.asarray(r)
        u = r - field.m1
        nu = np.linalg.norm(u)
        c_uu = u @ C @ u / nu**2
        expect = 2 * 2.75 * nu / (3 * nu**2 + np.trace(C) + 2 * c_uu)
        assert gradient_reversal_speed(field, r) == pytest.approx(expect, rel=1e-14)
        assert gradient_reversal_speed(field, r, -u * 7.0) == pytest.approx(expect, rel=1e-14)
        s = _scan_threshold(field, r, -u / nu)
        assert s == pytest.approx(expect, rel=1e-6)


def test_reversal_happens_where_eq2_holds():
    """The finding: gamma 2.75, |u| 0.8 m, 2.5 m/s toward the forearm box: CSF > 0, eq. 2
    satisfied on the whole surface, and yet the gradient points toward the box."""
    field = SafetyField.box([0.08, 0.08, 0.28], 2.75)
    r = np.array([0.8, 0.0, 0.0])
    v = np.array([-2.5, 0.0, 0.0])
    assert field.gamma_lower_bound(r, v) < field.gamma
    assert field.value(r, v) > 0
    assert _radial_derivative(field, r, v) < 0
    assert field.gradient(r, v)[0] < 0
    assert gradient_reversal_speed(field, r) < 2.5
    assert field.evasive_displacement(r, v)[0] < 0  # eq. 11 pushes toward the box


def test_moving_away_never_reverses_and_batches_broadcast():
    field = SafetyField.box([0.2, 0.3, 0.4], 1.0)
    R = np.array([[0.5, 0.0, 0.0], [0.0, 0.7, 0.0], [0.3, 0.3, 0.3]])
    away = gradient_reversal_speed(field, R, R - field.m1)
    assert np.isinf(away).all()
    both = gradient_reversal_speed(field, R, np.array([-1.0, 0.0, 0.0]))
    assert both.shape == (3,)
    assert both[0] == pytest.approx(gradient_reversal_speed(field, R[0]), rel=1e-14)
    assert math.isinf(both[1]) or both[1] > 0
    np.testing.assert_allclose(gradient_reversal_speed(field, R),
                               [gradient_reversal_speed(field, x) for x in R], rtol=1e-14)


@pytest.mark.parametrize(("r", "d", "match"), [
    ([0.0, 0.0, 0.0], None, "centroid"),
    ([1.0, 0.0, 0.0], [0.0, 0.0, 0.0], "non-zero"),
    ([1.0, 0.0], None, "shape"),
    ([1.0, np.nan, 0.0], None, "finite"),
    ([[1.0, 0.0, 0.0]] * 2, [[1.0, 0.0, 0.0]] * 3, "shape"),
    ([1.0, 0.0, 0.0], [[1.0, 0.0, 0.0]] * 2, "shape"),
])
def test_bad_input_is_a_typed_error(r, d, match):
    field = SafetyField.box([0.2, 0.2, 0.2], 1.0)
    with pytest.raises(FieldInputError, match=match):
        gradient_reversal_speed(field, r, d)
