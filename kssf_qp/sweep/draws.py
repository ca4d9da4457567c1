"""Randomized sweep parameters: the distributions of a sweep file's ``params`` block.

Each entry maps a task-file key path to one distribution::

    sources[0].motion.v_max: {uniform: [0.25, 2.0]}           # low, high
    controllers.hqp.evasion.k_v: {choice: [0.05, 0.1, 0.2]}    # any YAML values
    controllers.hqp.relaxation.delta: {normal: {mean: 12, std: 3, min: 4, max: 20}}
    controllers.pinv.evasion.k_v: {loguniform: [0.02, 0.5]}

``normal`` with bounds is truncated by redrawing (at most 1000 times, then an error):
the value always lies in ``[min, max]``. Draws come from a ``numpy.random.Generator`` the
caller seeds, so a scenario's values follow from the sweep's seed and its index alone.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from kssf_qp import config_reader as cr
from kssf_qp.errors import ConfigError

KINDS = ("uniform", "loguniform", "choice", "normal")


@dataclass(frozen=True)
class Distribution:
    """One parameter's distribution: ``kind`` in :data:`KINDS` and its arguments."""

    kind: str
    low: float = 0.0
    high: float = 0.0
    mean: float = 0.0
    std: float = 0.0
    choices: tuple = ()

    def sample(self, rng: np.random.Generator) -> Any:
        if self.kind == "uniform":
            return float(rng.uniform(self.low, self.high))
        if self.kind == "loguniform":
            return float(math.exp(rng.uniform(math.log(self.low), math.log(self.high))))
        if self.kind == "choice":
            return self.choices[int(rng.integers(len(self.choices)))]
        for _ in range(1000):
            x = float(rng.normal(self.mean, self.std))
            if self.low <= x <= self.high:
                return x
        raise ConfigError("params", f"normal({self.mean:g}, {self.std:g}) drew nothing in "
                                    f"[{self.low:g}, {self.high:g}] in 1000 tries")

    def probes(self) -> tuple:
        """The values that stand for every draw when a sweep is checked before it runs:
        both ends of ``uniform`` and ``loguniform`` and of a bounded ``normal`` (an
        unbounded end: the mean), every ``choice``. The schemas check a number against an
        interval, so a value between two accepted ends is accepted too."""
        if self.kind == "choice":
            return self.choices
        if self.kind == "normal":
            lo = self.low if math.isfinite(self.low) else self.mean
            hi = self.high if math.isfinite(self.high) else self.mean
            return (lo,) if lo == hi else (lo, hi)
        return (self.low, self.high)

    @classmethod
    def from_config(cls, raw: Any, path: str) -> Distribution:
        d = cr.mapping(raw, path)
        if len(d) != 1:
            raise ConfigError(path, f"must name exactly one distribution ({', '.join(KINDS)}),"
                                    f" got {sorted(d) or 'none'}")
        kind = next(iter(d))
        cr.check_keys(d, path, KINDS)
        where = f"{path}.{kind}"
        arg = d[kind]
        if kind in ("uniform", "loguniform"):
            lo, hi = (float(x) for x in cr.vector(arg, where, 2))
            if not lo < hi:
                raise ConfigError(where, f"needs low < high, got [{lo:g}, {hi:g}]")
            if kind == "loguniform" and lo <= 0:
                raise ConfigError(where, f"needs low > 0, got {lo:g}")
            return cls(kind, low=lo, high=hi)
        if kind == "choice":
            if not isinstance(arg, list) or not arg:
                raise ConfigError(where, f"must be a non-empty list of values, got {arg!r}")
            return cls(kind, choices=tuple(arg))
        n = cr.mapping(arg, where)
        cr.check_keys(n, where, ("mean", "std", "min", "max"), required=("mean", "std"))
        mean = cr.get_float(n, "mean", where)
        std = cr.get_float(n, "std", where, gt=0)
        lo = cr.get_float(n, "min", where, -math.inf)
        hi = cr.get_float(n, "max", where, math.inf)
        if not lo < hi:
            raise ConfigError(where, f"needs min < max, got [{lo:g}, {hi:g}]")
        if not lo <= mean <= hi:
            raise ConfigError(f"{where}.mean", f"must lie in [min, max] = [{lo:g}, {hi:g}], "
                                               f"got {mean:g}")
        return cls(kind, low=lo, high=hi, mean=mean, std=std)
