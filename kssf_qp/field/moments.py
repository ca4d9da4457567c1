"""Closed-form surface moments of a triangle mesh: the off-line part of the field.

The elementary field (eq. 1) is a cubic polynomial in the surface point ``r_s``, so the
cumulative field of a triangle (eq. 5/6) and of a mesh (eq. 8) depends on the surface
only through the moments (``E[.]`` = weighted mean over the surface points)::

    m1 = E[r_s]  (3,) [m]      M2 = E[r_s r_s^T]  (3, 3) [m^2]      m3 = E[|r_s|^2 r_s]  (3,) [m^3]

This is the paper's 43 coefficients ``c_j`` (eqs. 6, 9-10, Appendix A) written in
moment form (docs/FIELD.md). For one triangle with vertices ``a, b, c`` and
``s = a + b + c`` the uniform-area means follow from the barycentric moments
``E[l_i l_j] = (1 + [i=j]) / 12`` and ``E[l_i l_j l_k] = (1 + [i=j] + [j=k] + [i=k]
+ 2 [i=j=k]) / 60``::

    E[r_s]            = s / 3
    E[r_s r_s^T]      = (a a^T + b b^T + c c^T + s s^T) / 12
    E[|r_s|^2 r_s]    = (|s|^2 s + q s + 2 sum_x ((x.s) x + |x|^2 x)) / 60,
                        q = |a|^2 + |b|^2 + |c|^2,  x over {a, b, c}

Weighting of the triangles (how the per-triangle means are averaged):

* ``"triangle"``: eq. 8, every *kept* triangle weighs ``1/N`` (the paper's definition).
  It depends on the tessellation: regions meshed with more triangles weigh more. (A
  uniform 1->4 midpoint subdivision of *every* triangle leaves it unchanged, because
  the four children have equal areas; refining only part of a mesh changes it.)
* ``"area"``: triangle ``i`` weighs ``A_i / sum A``, i.e. the true surface average,
  invariant under any re-tessellation of the same surface.

Degenerate triangles: a triangle whose doubled area ``|(b-a) x (c-a)|`` is at most
``DEGENERATE_RTOL`` times its longest squared edge (including exact zeros, e.g. repeated
vertex indices) has no surface; eq. 5 divides by its area ``A = 0`` and is undefined.
Such triangles are *dropped*: ``N`` in eq. 8 counts kept triangles only and
``n_dropped`` records how many were removed, so a mesh with a few degenerate triangles
gives exactly the field of its non-degenerate part (with ``1/N`` over that part). A mesh
whose triangles are all degenerate raises :class:`~kssf_qp.errors.MeshError`.

Numerics: the moments are stored *centred* about ``m1`` (``cov = E[e e^T]``,
``k3 = E[|e|^2 e]`` with ``e = r_s - m1``), computed from vertex coordinates shifted by
``m1`` before any product is formed. This avoids the cancellation that raw moments
suffer when the mesh sits far from its frame origin, and it is the form the on-line
evaluation uses (:mod:`kssf_qp.field.evaluate`). Raw ``M2`` and ``m3`` are derived from
the centred ones. Cost is O(N) and fully vectorised (no Python loop over triangles);
a numba-compiled two-pass version of the same formulas (:mod:`kssf_qp.field._numba_moments`)
is used when available because it avoids the numpy temporaries.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import NamedTuple

import numpy as np

from kssf_qp.errors import FieldInputError, MeshError
from kssf_qp.field.backend import resolve_backend
from kssf_qp.field.mesh_check import MeshArrays, check_mesh

#: Allowed triangle weightings (see the module docstring).
WEIGHTINGS = ("triangle", "area")

#: A triangle is degenerate when ``2 area <= DEGENERATE_RTOL * longest_edge^2``.
DEGENERATE_RTOL = 1e-12


class TriangleMoments(NamedTuple):
    """Per-triangle closed forms, ``N`` triangles: uniform mean over each triangle.

    ``area (N,)`` [m^2], ``m1 (N, 3)`` [m], ``M2 (N, 3, 3)`` [m^2], ``m3 (N, 3)`` [m^3].
    """

    area: np.ndarray
    m1: np.ndarray
    M2: np.ndarray
    m3: np.ndarray


@dataclass(frozen=True)
class SurfaceMoments:
    """Weighted surface moments of a kept mesh, centred about ``m1``.

    ``m1 (3,)`` [m], ``cov (3, 3)`` [m^2] = ``E[e e^T]``, ``k3 (3,)`` [m^3] =
    ``E[|e|^2 e]`` with ``e = r_s - m1``; ``area`` [m^2] is the total kept surface
    area; ``n_triangles`` kept, ``n_dropped`` degenerate triangles removed;
    ``bounding_radius`` [m] = ``max |r_vertex - m1|`` over kept vertices; ``vertices`` /
    ``faces`` the kept mesh (unreferenced vertices removed).
    """

    weighting: str
    m1: np.ndarray
    cov: np.ndarray
    k3: np.ndarray
    area: float
    n_triangles: int
    n_dropped: int
    bounding_radius: float
    vertices: np.ndarray
    faces: np.ndarray

    @property
    def M2(self) -> np.ndarray:
        """Raw second moment ``E[r_s r_s^T] = cov + m1 m1^T`` (3, 3) [m^2]."""
        return self.cov + np.outer(self.m1, self.m1)

    @property
    def m3(self) -> np.ndarray:
        """Raw third moment ``E[|r_s|^2 r_s] = k3 + 2 cov m1 + tr(cov) m1 + |m1|^2 m1``."""
        m1 = self.m1
        return self.k3 + 2.0 * self.cov @ m1 + (np.trace(self.cov) + m1 @ m1) * m1


def triangle_moments(triangles) -> TriangleMoments:
    """Closed-form uniform moments of each triangle, ``triangles (N, 3, 3)`` [m].

    ``triangles[i, j]`` is vertex ``j`` of triangle ``i``. Vectorised; the formulas are
    those of the module docstring (raw moments about the frame origin).
    """
    t = np.asarray(triangles, dtype=np.float64)
    if t.ndim != 3 or t.shape[1:] != (3, 3):
        raise MeshError(f"triangles must have shape (N, 3, 3), got {t.shape}")
    a, b, c = t[:, 0], t[:, 1], t[:, 2]
    s = a + b + c
    area = 0.5 * np.linalg.norm(np.cross(b - a, c - a), axis=1)
    outer = np.einsum("ni,nj->nij", a, a) + np.einsum("ni,nj->nij", b, b)
    outer += np.einsum("ni,nj->nij", c, c) + np.einsum("ni,nj->nij", s, s)
    q = (a * a).sum(1) + (b * b).sum(1) + (c * c).sum(1)
    m3 = ((s * s).sum(1) + q)[:, None] * s
    for x in (a, b, c):
        m3 += 2.0 * ((x * s).sum(1) + (x * x).sum(1))[:, None] * x
    return TriangleMoments(area, s / 3.0, outer / 12.0, m3 / 60.0)


def check_weighting(weighting) -> str:
    """Return ``weighting`` if it is one of :data:`WEIGHTINGS`, else raise."""
    if weighting not in WEIGHTINGS:
        raise FieldInputError(f"weighting must be one of {list(WEIGHTINGS)}, got {weighting!r}")
    return weighting


def surface_moments(
    vertices, faces, weighting: str = "triangle", backend: str = "auto"
) -> SurfaceMoments:
    """Weighted, centred surface moments of a mesh (eq. 8 in moment form), O(N).

    ``vertices (V, 3)`` [m], ``faces (F, 3)`` int. ``backend``: ``"numpy"`` (the
    vectorised reference below), ``"numba"`` (:mod:`kssf_qp.field._numba_moments`, the
    same formulas in two compiled loops) or ``"auto"`` (see
    :mod:`kssf_qp.field.backend`). Raises :class:`MeshError` for bad arrays or a mesh
    whose triangles are all degenerate, :class:`FieldInputError` for an unknown
    ``weighting`` or ``backend``.
    """
    check_weighting(weighting)
    backend = resolve_backend(backend)
    mesh = check_mesh(vertices, faces)
    if backend == "numba":
        mom = _surface_moments_numba(mesh, weighting)
    else:
        mom = _surface_moments_numpy(mesh, weighting)
    # The kept mesh must not alias the caller's arrays (the field is immutable).
    if np.may_share_memory(mom.vertices, vertices) or np.may_share_memory(mom.faces, faces):
        mom = replace(mom, vertices=mom.vertices.copy(), faces=mom.faces.copy())
    return mom


def _all_degenerate(n_faces: int) -> MeshError:
    return MeshError(
        f"all {n_faces} triangles are degenerate (zero area); a safety field needs at "
        "least one triangle with non-zero area"
    )


def _kept_mesh(v: np.ndarray, f: np.ndarray, used: np.ndarray):
    """Drop vertices no kept face references; remap the faces."""
    if used.all():
        return v, f
    remap = np.cumsum(used) - 1
    return v[used], remap[f]


def _surface_moments_numba(mesh: MeshArrays, weighting: str) -> SurfaceMoments:
    from kssf_qp.field._numba_moments import N_OUT, moments_kernel

    v, f = mesh
    f64 = np.ascontiguousarray(f, dtype=np.int64)
    keep = np.empty(f.shape[0], dtype=np.bool_)
    used = np.zeros(v.shape[0], dtype=np.bool_)
    out = np.zeros(N_OUT)
    moments_kernel(v, f64, weighting == "area", DEGENERATE_RTOL, keep, used, out)
    n_keep = int(out[0])
    if n_keep == 0:
        raise _all_degenerate(f.shape[0])
    n_dropped = f.shape[0] - n_keep
    if n_dropped:
        f = f[keep]
    xx, yy, zz, xy, xz, yz = out[5:11]
    cov = np.array([[xx, xy, xz], [xy, yy, yz], [xz, yz, zz]])
    vk, fk = _kept_mesh(v, f, used)
    return SurfaceMoments(
        weighting=weighting,
        m1=out[2:5].copy(),
        cov=cov,
        k3=out[11:14].copy(),
        area=0.5 * float(out[1]),
        n_triangles=n_keep,
        n_dropped=n_dropped,
        bounding_radius=float(out[14]),
        vertices=vk,
        faces=fk,
    )


def _surface_moments_numpy(mesh: MeshArrays, weighting: str) -> SurfaceMoments:
    v, f = mesh
    vt = np.ascontiguousarray(v.T)  # (3, V): per-component gathers stay contiguous
    f0, f1, f2 = (np.ascontiguousarray(f[:, j]) for j in range(3))
    a, b, c = vt[:, f0], vt[:, f1], vt[:, f2]  # each (3, F)
    e1, e2 = b - a, c - a
    cx = e1[1] * e2[2] - e1[2] * e2[1]
    cy = e1[2] * e2[0] - e1[0] * e2[2]
    cz = e1[0] * e2[1] - e1[1] * e2[0]
    area2 = np.sqrt(cx * cx + cy * cy + cz * cz)  # 2 A_i
    e3 = c - b
    longest2 = np.maximum(np.maximum((e1 * e1).sum(0), (e2 * e2).sum(0)), (e3 * e3).sum(0))
    keep = area2 > DEGENERATE_RTOL * longest2
    n_keep = int(np.count_nonzero(keep))
    n_dropped = f.shape[0] - n_keep
    if n_keep == 0:
        raise _all_degenerate(f.shape[0])
    if n_dropped:
        f = f[keep]
        a, b, c, area2 = a[:, keep], b[:, keep], c[:, keep], area2[keep]
    total_area = 0.5 * float(area2.sum())
    if weighting == "triangle":
        w = np.full(n_keep, 1.0 / n_keep)
    else:
        w = area2 / area2.sum()
    s = a + b + c
    m1 = (s @ w) / 3.0
    # Shift to the centroid before forming products (see module docstring).
    mc = m1[:, None]
    a, b, c = a - mc, b - mc, c - mc
    s = s - 3.0 * mc
    xx_w = (a * w) @ a.T + (b * w) @ b.T + (c * w) @ c.T + (s * w) @ s.T
    cov = xx_w / 12.0
    q = (a * a).sum(0) + (b * b).sum(0) + (c * c).sum(0)
    k3 = s @ (w * ((s * s).sum(0) + q))
    for x in (a, b, c):
        k3 += 2.0 * (x @ (w * ((x * s).sum(0) + (x * x).sum(0))))
    k3 /= 60.0
    cov = 0.5 * (cov + cov.T)
    # Kept mesh: drop vertices no kept face references.
    used = np.zeros(v.shape[0], dtype=bool)
    used[f.ravel()] = True
    v, f = _kept_mesh(v, f, used)
    radius = float(np.sqrt(((v - m1) ** 2).sum(1).max()))
    return SurfaceMoments(
        weighting=weighting,
        m1=m1,
        cov=cov,
        k3=k3,
        area=total_area,
        n_triangles=n_keep,
        n_dropped=n_dropped,
        bounding_radius=radius,
        vertices=v,
        faces=f,
    )
