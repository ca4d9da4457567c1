"""m(SF) of figs. 9-10 at its breakpoints, monotone and continuous."""

import numpy as np
import pytest

from kssf_qp.controllers.safety.relaxation import Relaxation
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


def test_auto_delta_is_set_per_arm_by_its_first_sf_and_forgotten_on_reset():
    from kssf_qp.controllers.safety.relaxation import AUTO_FACTOR, AUTO_FLOOR

    m = Relaxation("auto", 0.2)
    assert m(8.4, "arm") == 1.0                       # at rest: the task is kept
    assert m.delta_of("arm") == pytest.approx(AUTO_FACTOR * 8.4)
    d = AUTO_FACTOR * 8.4
    assert m((1 - 0.2) * d, "arm") == 1.0             # the ramp of a fixed delta = 16.8
    assert m(d, "arm") == pytest.approx(0.5, abs=1e-12)
    assert m((1 + 0.2) * d, "arm") == 0.0
    assert m(0.1, "other") == 1.0                     # another arm: its own threshold
    assert m.delta_of("other") == AUTO_FLOOR          # (the floor: almost no field at rest)
    assert m(1.2 * AUTO_FLOOR, "other") == 0.0
    fixed = Relaxation(d, 0.2)
    xs = np.linspace(0, 30, 301)
    assert [m(x, "arm") for x in xs] == [fixed(x) for x in xs]
    m.reset()
    assert m(30.0, "arm") == 1.0 and m.delta_of("arm") == pytest.approx(60.0)


def test_auto_is_the_default_and_the_only_string():
    from kssf_qp.controllers.config import RelaxationConfig

    assert RelaxationConfig.from_config({}).delta == "auto"
    assert RelaxationConfig.from_config({"delta": 3}).delta == 3.0
    with pytest.raises(ConfigError, match="must be a number > 0 or 'auto', got 'big'"):
        RelaxationConfig.from_config({"delta": "big"})
    with pytest.raises(ConfigError):
        Relaxation("big", 0.2)
