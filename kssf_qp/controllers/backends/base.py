"""The level-solver interface shared by the QP backends."""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple, Protocol

import numpy as np


class QPResult(NamedTuple):
    """``x`` (n,) the solution (None on failure); ``ok``; ``status`` backend text;
    ``iterations`` (-1 if unknown)."""

    x: np.ndarray | None
    ok: bool
    status: str
    iterations: int


@dataclass(frozen=True)
class SolverSettings:
    """``eps_abs`` absolute tolerance, ``max_iter`` iteration cap, ``warm_start``."""

    eps_abs: float = 1e-9
    max_iter: int = 1000
    warm_start: bool = True


class LevelSolver(Protocol):
    """Solves ``min 1/2 x'Hx + g'x s.t. l <= C x <= u, lb <= x <= ub`` with fixed sizes.

    ``H`` (n, n) symmetric PSD, ``g`` (n,), ``C`` (n_in, n), ``l``/``u`` (n_in,); a
    solver built with ``n_in == 0`` takes rows of any count per call (``C`` (m, n), or all
    three ``None`` for none: the cascade's levels with general rows), ``lb``/``ub`` (n,)
    (``None`` for a solver built without a box). Never raises on a failed solve: returns
    ``QPResult(None, False, status, it)``.
    A solver that keeps a warm start across calls also has ``reset()`` (drop it).
    """

    n: int
    n_in: int
    box: bool

    def solve(self, H: np.ndarray, g: np.ndarray, C: np.ndarray | None, l: np.ndarray | None,
              u: np.ndarray | None, lb: np.ndarray, ub: np.ndarray) -> QPResult: ...
