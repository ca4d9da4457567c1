"""The packing of a compiled cascade program, declared once.

A program (``cascade._Program``, read by ``_cascade_kernels.run_levels``) is three flat
arrays, ``ints`` (int64), ``flts`` and ``buf`` (float64): every array argument of a
compiled call costs dispatch time, so everything the kernel reads lives in three. Each
array is a sequence of sections, declared in the tables below by name and shape, in the
program's dimensions :data:`DIMS` (n joints, K levels, T tasks, R general rows and M
identity tasks per level at most, V task-vector length; ``nn`` = n^2, ``work`` = the
size of :data:`WORK`). ``buf``'s section ``work`` is itself laid out by :data:`WORK`
(the level's H, g, Hz, gz, N, lo, hi, x; Hz and N hold (d, d) and (n, d) for the level's
d <= n).

:func:`layout` turns the tables into section boundaries; the program writes the
dimensions and all boundaries into the head of ``ints`` (:data:`HEADER` entries: at
:data:`H_DIMS`, :data:`H_INTS`, :data:`H_FLTS`, :data:`H_BUF`, :data:`H_WORK`), and the
kernel reads them from there by the section constants (``I_*``, ``F_*``, ``B_*``,
``W_*``, the position of the section in its table), so no offset is computed in two
places. :meth:`Layout.views` gives the Python side its named, shaped views.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from kssf_qp._sections import indices, tile

#: the dimensions of a program, in the order of the header
DIMS = ("n", "K", "T", "R", "M", "V")

INTS = (("tint", ("T", 5)),  # per task: level, code, arm, slot, rows
        ("levint", (3, "K")),  # per level: general rows, identity tasks, free dims d
        ("info", (1,)))  # the level a NEED_SOLVE / NONFINITE return concerns
FLTS = (("par", (3,)),  # lam, relax, shortcut on (1) / off (0)
        ("tflt", ("T", 2)),  # per task: weight, gain
        ("tvec", ("T", "V")))  # per task: its vector (Task.kernel_params)
BUF = (("A", ("K", "R", "n")), ("b", ("K", "R")), ("w", ("K", "R")),  # general rows
       ("Ib", ("K", "M", "n")), ("Iw", ("K", "M", "n")),  # A = I tasks: targets, weights
       ("work", ("work",)),  # one level's work space (WORK)
       ("Nprev", ("K", "nn")),  # each level's null-space basis of the last tick
       ("xs", ("K", "n")),  # each level's solution
       ("z", ("n",)))  # a solver's answer in the level's variable
WORK = (("H", ("n", "n")), ("g", ("n",)), ("Hz", ("nn",)), ("gz", ("n",)), ("N", ("nn",)),
        ("lo", ("n",)), ("hi", ("n",)), ("x", ("n",)))


I_TINT, I_LEVINT, I_INFO = indices(INTS, "tint", "levint", "info")
F_PAR, F_TFLT, F_TVEC = indices(FLTS, "par", "tflt", "tvec")
B_A, B_B, B_W, B_IB, B_IW, B_WORK, B_NPREV, B_XS, B_Z = indices(
    BUF, "A", "b", "w", "Ib", "Iw", "work", "Nprev", "xs", "z")
W_H, W_G, W_HZ, W_GZ, W_N, W_LO, W_HI, W_X = indices(
    WORK, "H", "g", "Hz", "gz", "N", "lo", "hi", "x")

#: where the header of ``ints`` keeps the dimensions and each table's boundaries
H_DIMS = 0
H_INTS = H_DIMS + len(DIMS)
H_FLTS = H_INTS + len(INTS) + 1
H_BUF = H_FLTS + len(FLTS) + 1
H_WORK = H_BUF + len(BUF) + 1
HEADER = H_WORK + len(WORK) + 1


class Layout(NamedTuple):
    """Section shapes and boundaries of one program (``bounds[t][i]`` .. ``[i + 1]`` is
    section i of table t; ``ints`` boundaries count from its first section, after the
    header)."""

    dims: dict[str, int]
    shapes: dict[str, tuple[int, ...]]
    bounds: tuple[tuple[int, ...], ...]  # INTS, FLTS, BUF, WORK

    def header(self) -> np.ndarray:
        """The :data:`HEADER` entries of ``ints``: dimensions, then each table's boundaries
        (those of INTS shifted past the header, so they index ``ints`` itself)."""
        oi = tuple(HEADER + o for o in self.bounds[0])
        return np.array([*(self.dims[d] for d in DIMS), *oi, *self.bounds[1], *self.bounds[2],
                         *self.bounds[3]], dtype=np.int64)

    def allocate(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Zeroed ``ints`` (header written), ``flts``, ``buf``."""
        ints = np.zeros(HEADER + self.bounds[0][-1], dtype=np.int64)
        ints[:HEADER] = self.header()
        return ints, np.zeros(self.bounds[1][-1]), np.zeros(self.bounds[2][-1])

    def views(self, ints: np.ndarray, flts: np.ndarray, buf: np.ndarray) -> dict[str, np.ndarray]:
        """Every section of every table as a view of its array, shaped as declared."""
        out = {}
        work = None
        for t, (table, arr, base) in enumerate(((INTS, ints, HEADER), (FLTS, flts, 0),
                                                 (BUF, buf, 0), (WORK, None, 0))):
            if arr is None:
                arr = work
            b = self.bounds[t]
            for i, (name, _) in enumerate(table):
                out[name] = arr[base + b[i]:base + b[i + 1]].reshape(self.shapes[name])
            if t == 2:
                work = out["work"]
        return out


def layout(n: int, K: int, T: int, R: int, M: int, V: int) -> Layout:
    """The :class:`Layout` of a program of these dimensions (see the module docstring)."""
    dims = {"n": n, "K": K, "T": T, "R": R, "M": M, "V": V, "nn": n * n}
    shapes = {}
    bounds = []
    for table in (WORK, INTS, FLTS, BUF):  # WORK first: BUF's "work" is its size
        s, b = tile(table, dims)
        shapes.update(s)
        bounds.append(b)
        if table is WORK:
            dims["work"] = b[-1]
    return Layout(dims, shapes, (bounds[1], bounds[2], bounds[3], bounds[0]))
