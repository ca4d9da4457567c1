"""The distributions of a sweep's params block."""

import numpy as np
import pytest

from kssf_qp.errors import ConfigError
from kssf_qp.sweep.draws import Distribution


def _draw(cfg, n=4000, seed=0):
    d = Distribution.from_config(cfg, "params.x")
    rng = np.random.default_rng(seed)
    return [d.sample(rng) for _ in range(n)]


def test_uniform_and_loguniform_stay_in_range_and_fill_it():
    u = np.array(_draw({"uniform": [0.25, 2.0]}))
    assert u.min() >= 0.25 and u.max() <= 2.0
    assert abs(u.mean() - 1.125) < 0.03           # mean of U(0.25, 2): 1.125
    lg = np.log(_draw({"loguniform": [0.01, 1.0]}))
    assert abs(lg.mean() - np.log(0.1)) < 0.05   # log-uniform: mean of the log in the middle


def test_normal_is_truncated_to_its_bounds():
    x = np.array(_draw({"normal": {"mean": 1.0, "std": 0.5, "min": 0.8, "max": 3.0}}))
    assert x.min() >= 0.8 and x.max() <= 3.0
    assert x.mean() > 1.0                        # cut below: the mean moves up


def test_choice_draws_every_value():
    assert {str(v) for v in _draw({"choice": ["a", 2, [1, 2]]}, n=200)} == {"a", "2", "[1, 2]"}


def test_same_seed_same_values():
    assert _draw({"uniform": [0, 1]}, n=5, seed=3) == _draw({"uniform": [0, 1]}, n=5, seed=3)


def test_loguniform_needs_positive_low():
    with pytest.raises(ConfigError, match="low > 0"):
        Distribution.from_config({"loguniform": [0.0, 1.0]}, "params.x")
