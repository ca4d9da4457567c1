"""Declarative section tables of the compiled kernels' flat arrays.

A table is a tuple of ``(name, shape)`` sections laid out one after the other, C-ordered,
in one flat array; a shape's entries are ints or names of dimensions. The layout modules
(``controllers/_cascade_layout.py``, ``robot/_kinematics_layout.py``) declare their tables
and name each section's position by a constant; this module gives the shared pieces:
the check that those constants follow the table, and the tiling of a table for given
dimensions.
"""

from __future__ import annotations

import numpy as np


def indices(table, *names: str) -> range:
    """The positions of ``names`` in ``table``, checked against its order."""
    got = tuple(name for name, _ in table)
    if got != names:  # pragma: no cover - a table edited without its constants
        raise AssertionError(f"section constants {names} do not match the table {got}")
    return range(len(names))


def tile(table, dims: dict[str, int]) -> tuple[dict[str, tuple[int, ...]], tuple[int, ...]]:
    """Each section's shape for ``dims``, and the boundaries of the sections (section i is
    ``[b[i], b[i + 1])``, ``b[-1]`` the table's size)."""
    shapes, b = {}, [0]
    for name, shape in table:
        s = tuple(dims[d] if isinstance(d, str) else d for d in shape)
        shapes[name] = s
        b.append(b[-1] + int(np.prod(s)))
    return shapes, tuple(b)
