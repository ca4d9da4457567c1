"""m(SF) of figs. 9-10 at its breakpoints, monotone and continuous."""

import numpy as np
import pytest

from kssf_qp.controllers.relaxation import Relaxation
from kssf_qp.errors import ConfigError


@pytest.mark.parametrize("delta,eps", [(1.0, 0.1), (2.5, 0.5), (0.3, 0.9)])
def test_breakpoints(delta, eps):
    m = Relaxation(delta, eps)
    d1, d2 = (1 + eps) * delta, (1 - eps) * delta
    assert m(0.0) == 1.0
    assert m(d2) == 1.0
    assert m(d2 * (1 - 1e-12)) == 1.0
    assert m(delta) == pytest.approx(0.5, abs=1e-12)
    assert m(d1) == 0.0
    assert m(10 * d1) == 0.0
    assert m(d2 + 0.25 * (d1 - d2)) == pytest.approx(0.75, abs=1e-12)
    xs = np.linspace(0, 2 * d1, 2001)
    ms = np.array([m(x) for x in xs])
    assert np.all(np.diff(ms) <= 1e-15)  # non-increasing
    assert np.max(np.abs(np.diff(ms))) <= (xs[1] - xs[0]) / (d1 - d2) + 1e-12  # Lipschitz


def test_disabled_and_nonfinite():
    assert Relaxation(1.0, 0.1, enabled=False)(1e9) == 1.0
    assert Relaxation(1.0, 0.1)(float("nan")) == 0.0


@pytest.mark.parametrize("delta,eps", [(0.0, 0.1), (-1.0, 0.1), (1.0, 0.0), (1.0, 1.0)])
def test_bad_parameters(delta, eps):
    with pytest.raises(ConfigError):
        Relaxation(delta, eps)
