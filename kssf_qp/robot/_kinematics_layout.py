"""The packing of the kinematics kernel's three arrays, declared once.

:func:`kssf_qp.robot.kinematics._derive_kernel` reads a robot's index table ``itab``
(int64) and float table ``ftab`` and writes one state into ``out`` (float64): every
array argument of a compiled call costs dispatch time, so the plan's tables live in two
flat arrays and a state in one. Each array is a sequence of C-ordered sections, declared
in the tables below by name and shape, in the plan's dimensions :data:`DIMS` (n joints
of the model, P control points, L link sources, A arms, C capsules, U the joints these
hang on, in increasing order). The sections of :data:`ITAB` index the joints: ``joints``
are the U Pinocchio joint ids, the others each item's position in ``joints``.

:func:`layout` turns the tables into section boundaries; the plan writes the dimensions
and all boundaries into the head of ``itab`` (:data:`HEADER` entries: at
:data:`H_DIMS`, :data:`H_ITAB`, :data:`H_FTAB`, :data:`H_OUT`), and the kernel reads
them from there by the section constants (``D_*`` a dimension, ``I_*``, ``F_*``, ``O_*``
the position of the section in its table), so no offset is computed in two places.
:meth:`Layout.pack` writes the tables, :meth:`Layout.table_views` gives the Python side
their named, shaped views and :meth:`Layout.out_dtype` the structured dtype whose fields
are the sections of ``out``.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import NamedTuple

import numpy as np

from kssf_qp._sections import indices, tile
from kssf_qp.errors import KssfError

#: the dimensions of a plan, in the order of the header
DIMS = ("n", "P", "L", "A", "C", "U")

ITAB = (("joints", ("U",)),  # Pinocchio ids of the joints used, increasing
        ("cp_u", ("P",)),  # per control point, link source, arm (EE), capsule: the
        ("ls_u", ("L",)),  # position of its parent joint in ``joints``
        ("ee_u", ("A",)),
        ("cap_u", ("C",)))
FTAB = (("cp_off", ("P", 3)),  # control point in its parent joint's frame [m]
        ("ls_M", ("L", 4, 4)),  # link-source frame relative to its parent joint
        ("ee_M", ("A", 4, 4)),  # EE frame relative to its parent joint
        ("cp_mask", ("P", "n")),  # 1 where joint k supports the item's parent joint
        ("ls_mask", ("L", "n")),
        ("ee_mask", ("A", "n")),
        ("cap_ends", ("C", 2, 3)),  # capsule segment ends in its joint's frame [m]
        ("cap_mask", ("C", "n")))
OUT = (("q", ("n",)), ("qdot", ("n",)),  # the state
       ("cp_p", ("P", 3)), ("cp_J", ("P", 3, "n")), ("cp_v", ("P", 3)),  # control points
       ("ls_T", ("L", 4, 4)), ("ls_v", ("L", 3)), ("ls_w", ("L", 3)),  # link sources
       ("ee_T", ("A", 4, 4)), ("ee_J", ("A", 6, "n")),  # end effectors
       ("cap_E", ("C", 2, 3)), ("cap_o", ("C", 3)), ("cap_J", ("C", 6, "n")))  # capsules


D_N, D_P, D_L, D_A, D_C, D_U = indices(tuple((d, ()) for d in DIMS), *DIMS)
I_JOINTS, I_CP_U, I_LS_U, I_EE_U, I_CAP_U = indices(
    ITAB, "joints", "cp_u", "ls_u", "ee_u", "cap_u")
F_CP_OFF, F_LS_M, F_EE_M, F_CP_MASK, F_LS_MASK, F_EE_MASK, F_CAP_ENDS, F_CAP_MASK = indices(
    FTAB, "cp_off", "ls_M", "ee_M", "cp_mask", "ls_mask", "ee_mask", "cap_ends", "cap_mask")
(O_Q, O_QDOT, O_CP_P, O_CP_J, O_CP_V, O_LS_T, O_LS_V, O_LS_W, O_EE_T, O_EE_J, O_CAP_E,
 O_CAP_O, O_CAP_J) = indices(OUT, "q", "qdot", "cp_p", "cp_J", "cp_v", "ls_T", "ls_v",
                               "ls_w", "ee_T", "ee_J", "cap_E", "cap_o", "cap_J")

#: where the header of ``itab`` keeps the dimensions and each table's section starts
#: (``itab[H_OUT + O_CP_J]`` is where ``cp_J`` begins in ``out``)
H_DIMS = 0
H_ITAB = H_DIMS + len(DIMS)
H_FTAB = H_ITAB + len(ITAB) + 1
H_OUT = H_FTAB + len(FTAB) + 1
HEADER = H_OUT + len(OUT) + 1


class Layout(NamedTuple):
    """Section shapes and boundaries of one plan (``bounds[t][i]`` .. ``[i + 1]`` is
    section i of table t, in ITAB, FTAB, OUT order; ITAB's count from its first section,
    after the header)."""

    dims: dict[str, int]
    shapes: dict[str, tuple[int, ...]]
    bounds: tuple[tuple[int, ...], tuple[int, ...], tuple[int, ...]]

    @property
    def out_size(self) -> int:
        """float64 entries of one state's ``out``."""
        return self.bounds[2][-1]

    def header(self) -> np.ndarray:
        """The :data:`HEADER` entries of ``itab``: dimensions, then each table's boundaries
        (those of ITAB shifted past the header, so they index ``itab`` itself)."""
        oi = tuple(HEADER + o for o in self.bounds[0])
        return np.array([*(self.dims[d] for d in DIMS), *oi, *self.bounds[1], *self.bounds[2]],
                        dtype=np.int64)

    def table_views(self, itab: np.ndarray, ftab: np.ndarray) -> dict[str, np.ndarray]:
        """Every section of ITAB and FTAB as a view of its array, shaped as declared."""
        out = {}
        for table, arr, base, b in ((ITAB, itab, HEADER, self.bounds[0]),
                                    (FTAB, ftab, 0, self.bounds[1])):
            for i, (name, _) in enumerate(table):
                out[name] = arr[base + b[i]:base + b[i + 1]].reshape(self.shapes[name])
        return out

    def pack(self, ints: Mapping[str, np.ndarray],
             floats: Mapping[str, np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
        """Read-only ``itab`` (header written) and ``ftab`` holding the arrays named by
        ITAB (``ints``) and FTAB (``floats``), each of its declared shape."""
        itab = np.empty(HEADER + self.bounds[0][-1], dtype=np.int64)
        itab[:HEADER] = self.header()
        ftab = np.empty(self.bounds[1][-1])
        views = self.table_views(itab, ftab)
        for table, given in ((ITAB, ints), (FTAB, floats)):
            names = [name for name, _ in table]
            if sorted(given) != sorted(names):
                raise KssfError(f"kinematics tables: need {names}, got {sorted(given)}")
            for name in names:
                a = np.asarray(given[name])
                if a.shape != self.shapes[name]:
                    raise KssfError(f"kinematics table {name}: shape {self.shapes[name]} "
                                    f"expected, got {a.shape}")
                views[name][...] = a
        itab.setflags(write=False)
        ftab.setflags(write=False)
        return itab, ftab

    def out_dtype(self) -> np.dtype:
        """Structured dtype of one state's ``out``: the sections of OUT as float64 fields
        at their offsets. A 0-d array of it over the buffer hands out each field as an
        ndarray view."""
        b = self.bounds[2]
        return np.dtype({"names": [name for name, _ in OUT],
                         "formats": [(np.float64, self.shapes[name]) for name, _ in OUT],
                         "offsets": [8 * o for o in b[:-1]], "itemsize": 8 * b[-1]})


def layout(n: int, P: int, L: int, A: int, C: int, U: int) -> Layout:
    """The :class:`Layout` of a plan of these dimensions (see the module docstring)."""
    dims = {"n": n, "P": P, "L": L, "A": A, "C": C, "U": U}
    shapes, bounds = {}, []
    for table in (ITAB, FTAB, OUT):
        s, b = tile(table, dims)
        shapes.update(s)
        bounds.append(b)
    return Layout(dims, shapes, tuple(bounds))
