"""The tick's box sources packed into one array for the compiled kernels that read them
(the distance rows, ``distance.py``; the escape planner, ``safety/escape.py``).

A row of :meth:`SourcePack.pack` is ``[T_wl (16), v_o (3), omega (3), box centre in l
(3), half extents (3), lookahead (1)]`` (:data:`SRC_COLS`): a source is the oriented box
of its field's vertices in its body frame l (the box itself for a box source, a
conservative box around a mesh obstacle), its tracked pose and twist, and the lookahead
time its distance rows use (``lookahead_s`` for a human, 0 for an obstacle).
"""

from __future__ import annotations

from collections.abc import Iterable

import numpy as np

from kssf_qp.controllers.limits._distance_rows import SRC_COLS
from kssf_qp.errors import KssfError


def box_of_vertices(vertices: np.ndarray) -> np.ndarray:
    """(6,) ``[centre (3), half extents (3)]`` in the body frame of the axis-aligned box
    around ``vertices`` (V,3) [m] (half extents at least 1e-9 m)."""
    V = np.asarray(vertices, dtype=float).reshape(-1, 3)
    if len(V) == 0 or not np.all(np.isfinite(V)):
        raise KssfError(f"a source needs finite vertices for its box, got shape {V.shape}")
    lo, hi = V.min(axis=0), V.max(axis=0)
    return np.concatenate([0.5 * (lo + hi), np.maximum(0.5 * (hi - lo), 1e-9)])


class SourcePack:
    """Packs the valid sources whose kind is in ``kinds`` ("obstacle", "human"); a human
    gets the lookahead ``lookahead_s`` [s]. A source's box is computed once per field."""

    def __init__(self, kinds: Iterable[str], lookahead_s: float = 0.0):
        self.kinds = frozenset(kinds)
        self.lookahead_s = float(lookahead_s)
        self._geo: dict[int, tuple[object, np.ndarray]] = {}  # id(field) -> (field, box)
        self._S = np.zeros((0, SRC_COLS))
        self._slot_field: list = []
        self._grow(16)

    def _box(self, field) -> np.ndarray:
        hit = self._geo.get(id(field))
        if hit is not None and hit[0] is field:
            return hit[1]
        box = box_of_vertices(field.vertices)
        self._geo[id(field)] = (field, box)
        return box

    def _grow(self, rows: int) -> None:
        S = np.zeros((max(rows, 2 * len(self._S)), SRC_COLS))
        S[: len(self._S)] = self._S
        self._S = S
        self._ST = S[:, :16].reshape(-1, 4, 4)  # views of the packed array
        self._SV, self._SW, self._SG = S[:, 16:19], S[:, 19:22], S[:, 22:28]
        self._SL = S[:, 28]
        self._slot_field += [None] * (len(S) - len(self._slot_field))

    def pack(self, sources, stacked: tuple | None = None) -> np.ndarray:
        """(B, SRC_COLS) rows of the valid sources whose kind counts, in the order given.
        ``stacked``: the sources' ``(T_wl (E,4,4), v_o (E,3), omega (E,3))`` if the caller
        has them (the fail-safe's screened stack), copied in three assignments when every
        source counts. The rows are a view of a buffer that the next call overwrites."""
        if not sources:
            return self._S[:0]
        kinds = self.kinds
        use = [s for s in sources if s.valid and s.kind in kinds]
        B = len(use)
        if B > len(self._slot_field):
            self._grow(B)
        if stacked is not None and B == len(sources) == len(stacked[0]):
            self._S[:B, :16] = stacked[0].reshape(B, 16)
            self._SV[:B] = stacked[1]
            self._SW[:B] = stacked[2]
        else:
            ST, SV, SW = self._ST, self._SV, self._SW
            for b, s in enumerate(use):
                ST[b] = s.T_wl
                SV[b] = s.v_o
                SW[b] = s.omega
        slot, SL, tau = self._slot_field, self._SL, self.lookahead_s
        for b, s in enumerate(use):
            SL[b] = tau if s.kind == "human" else 0.0
            if slot[b] is not s.field:  # box geometry: rewritten only when the field changes
                self._SG[b] = self._box(s.field)
                slot[b] = s.field
        return self._S[:B]
