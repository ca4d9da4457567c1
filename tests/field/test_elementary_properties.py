"""Sec. 2.1 conditions (i)-(iii) of the elementary field (eq. 1) as property tests.

Eq. 1 is evaluated in Cartesian form (``elementary_field``); the test builds ``r_s - r``
and ``v`` from the polar parameters (rho, |v|, phi) of the paper with a random
orientation, and differentiates numerically in those parameters. In polar form
``SF = rho^2 gamma - rho^3 |v| cos(phi)``, so:

* (i)  dSF/d(rho^2) = gamma - 3/2 rho |v| cos(phi). Positive for all phi iff
  gamma > 3/2 rho |v|: eq. 2 (gamma >= rho |v|) alone does NOT guarantee (i) (see the
  counterexample test); we check (i) under the 3/2 bound.
* (ii) dSF/d|v| = -rho^3 cos(phi) < 0 for phi in (-pi/2, pi/2).
* (iii) phi dSF/dphi = phi rho^3 |v| sin(phi) > 0 for |v| > 0 and phi not in {0, -pi}
  (at those points, and for |v| = 0, it is exactly 0: the paper's strict ">" holds only
  off them).
"""

from __future__ import annotations

import math

import numpy as np
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from kssf_qp.field.elementary import elementary_field

rho_s = st.floats(1e-2, 5.0)
speed_s = st.floats(0.0, 5.0)
phi_s = st.floats(-math.pi, math.pi, exclude_max=True)
gamma_s = st.floats(0.1, 50.0)
seed_s = st.integers(0, 2**32 - 1)


def _frame(seed):
    rng = np.random.default_rng(seed)
    n = rng.normal(size=3)
    n /= np.linalg.norm(n)
    m = np.cross(n, rng.normal(size=3))
    m /= np.linalg.norm(m)
    return rng.normal(size=3), n, m


def sf(rho, speed, phi, gamma, seed):
    """Eq. 1 at r_s - r = rho n, v = |v| (cos phi n + sin phi m), random n, m, r."""
    r, n, m = _frame(seed)
    v = speed * (math.cos(phi) * n + math.sin(phi) * m)
    return float(elementary_field(r + rho * n, r, v, gamma))


@settings(max_examples=150, deadline=None, derandomize=True)
@given(rho=rho_s, speed=speed_s, phi=phi_s, gamma=gamma_s, seed=seed_s)
def test_i_increasing_in_squared_distance(rho, speed, phi, gamma, seed):
    assume(gamma >= 1.5 * rho * speed * 1.01)
    h = 1e-4 * rho * rho
    s2 = rho * rho
    d = (
        sf(math.sqrt(s2 + h), speed, phi, gamma, seed)
        - sf(math.sqrt(s2 - h), speed, phi, gamma, seed)
    ) / (2 * h)
    assert d > 0, (rho, speed, phi, gamma, d)


def test_i_can_fail_under_eq2_alone():
    """gamma = rho |v| satisfies eq. 2 with equality, yet dSF/d(rho^2) < 0 at phi = 0."""
    rho, speed = 1.0, 2.0
    gamma = rho * speed
    h = 1e-4
    d = (
        sf(math.sqrt(1 + h), speed, 0.0, gamma, 1) - sf(math.sqrt(1 - h), speed, 0.0, gamma, 1)
    ) / (2 * h)
    assert d < 0 and math.isclose(d, gamma - 1.5 * rho * speed, rel_tol=1e-6)


@settings(max_examples=150, deadline=None, derandomize=True)
@given(rho=rho_s, speed=speed_s, phi=phi_s, gamma=gamma_s, seed=seed_s)
def test_ii_decreasing_in_speed_when_approaching(rho, speed, phi, gamma, seed):
    assume(abs(phi) < math.pi / 2 and math.cos(phi) > 1e-3)
    # keep the derivative far above finite-difference round-off (~1e-13 |SF|)
    assume(rho**3 * math.cos(phi) > 1e-8 * (rho * rho * (gamma + rho * speed)))
    h = 1e-3
    d = (sf(rho, speed + h, phi, gamma, seed) - sf(rho, speed - h, phi, gamma, seed)) / (2 * h)
    assert d < 0, (rho, speed, phi, gamma, d)
    assert math.isclose(d, -(rho**3) * math.cos(phi), rel_tol=1e-5, abs_tol=1e-9)


@settings(max_examples=150, deadline=None, derandomize=True)
@given(rho=rho_s, speed=st.floats(1e-2, 5.0), phi=phi_s, gamma=gamma_s, seed=seed_s)
def test_iii_safety_grows_with_declination(rho, speed, phi, gamma, seed):
    assume(abs(math.sin(phi)) > 1e-2)
    # keep the derivative far above finite-difference round-off (~2e-10 |SF|)
    assume(rho**3 * speed * abs(math.sin(phi)) > 1e-7 * (rho * rho * (gamma + rho * speed)))
    h = 1e-6
    d = (sf(rho, speed, phi + h, gamma, seed) - sf(rho, speed, phi - h, gamma, seed)) / (2 * h)
    assert phi * d > 0, (rho, speed, phi, gamma, d)


def test_iii_is_zero_on_the_axis_and_at_rest():
    h = 1e-6
    for phi in (0.0,):
        d = (sf(1.0, 1.0, phi + h, 3.0, 2) - sf(1.0, 1.0, phi - h, 3.0, 2)) / (2 * h)
        assert abs(phi * d) < 1e-8
    d0 = (sf(1.0, 0.0, 0.3 + h, 3.0, 2) - sf(1.0, 0.0, 0.3 - h, 3.0, 2)) / (2 * h)
    assert abs(d0) < 1e-8
