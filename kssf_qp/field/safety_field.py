"""The cumulative kinetostatic safety field of one rigid body (paper sec. 2).

A :class:`SafetyField` is a triangle mesh reduced off-line to its centred surface
moments (:mod:`kssf_qp.field.moments`, O(N)) plus ``gamma``; on-line evaluation costs the
same for any N (:mod:`kssf_qp.field.evaluate` gives the formulas). Everything is in the
source's body frame ``l``: positions ``r`` [m], velocities ``v`` [m/s] of the point
relative to the source (use :func:`kssf_qp.field.to_local`, eqs. 3-4), ``gamma``
[m^2/s].

Shapes: ``r`` is ``(3,)`` (value returns a float, gradient a ``(3,)`` array) or ``(N, 3)``
(``(N,)`` / ``(N, 3)``); ``v`` is ``None`` (static field, eq. 7), ``(3,)`` (broadcast over
all rows of ``r``) or the shape of ``r``. A single point is evaluated in plain Python (a
few hundred ns); an ``(N, 3)`` batch in one compiled loop over the per-row formula that
:class:`~kssf_qp.field.bank.FieldBank` uses (:func:`kssf_qp.field._numba_kernel.csf_points`),
or with the numpy reference (:func:`kssf_qp.field.evaluate.csf_numpy`) when numba is
unavailable or ``KSSF_QP_NO_NUMBA=1``.

Sign convention when gamma is too small (eq. 2)
-----------------------------------------------
The elementary field ``|d|^2 (gamma - d.v)`` is positive only while
``gamma > |d| |v|``; eq. 2 asks ``gamma >= max_s |r_s - r| |v|``. Below that bound the
cumulative field can be zero or negative and eq. 11's direction ``grad / (CSF |grad|)``
flips: it would push the point *towards* the source. Therefore:

* :meth:`value` and :meth:`gradient` return the true signed polynomial values (they are
  what the equations say, and tests need them);
* :meth:`evasive_displacement` never returns a displacement computed from a field that
  is not strictly positive and finite (or whose gradient vanishes): it raises
  :class:`~kssf_qp.errors.FieldInputError`, naming the row and eq. 2's bound there;
* :meth:`gamma_lower_bound` gives eq. 2's bound exactly (max over the kept vertices;
  the maximum of ``|r_s - r|`` over a triangle is at a vertex);
* the batched :class:`~kssf_qp.field.bank.FieldBank` returns per row ``valid``
  (finite and ``CSF > 0``) and ``bound_ok`` (a cheap sufficient test of eq. 2), and its
  ``displacement`` (eq. 11) is zero on rows where ``valid`` is false, so the controller
  can see and count them.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from kssf_qp._jit import enabled as numba_enabled
from kssf_qp.errors import FieldInputError
from kssf_qp.field.evaluate import csf_numpy, pack_params
from kssf_qp.field.moments import SurfaceMoments, surface_moments
from kssf_qp.field.shapes import box_mesh

#: Points per chunk in :meth:`SafetyField.gamma_lower_bound` (memory ~ chunk x V x 24 B).
_BOUND_CHUNK_ELEMENTS = 2_000_000

#: The compiled batch loop, decided once per process: None until first needed, then the
#: njit function or False (numpy reference).
_POINTS_KERNEL = None
_NO_GRAD = np.empty((0, 3))


def _points_kernel():
    """:func:`kssf_qp.field._numba_kernel.csf_points`, or None on the numpy path."""
    global _POINTS_KERNEL
    if _POINTS_KERNEL is None:
        _POINTS_KERNEL = False
        if numba_enabled():
            from kssf_qp.field._numba_kernel import csf_points

            _POINTS_KERNEL = csf_points
    return _POINTS_KERNEL or None


def check_gamma(gamma) -> float:
    """Return ``gamma`` as a float if it is finite and ``> 0`` [m^2/s], else raise."""
    if isinstance(gamma, bool):
        raise FieldInputError(f"gamma must be a finite number > 0 [m^2/s], got {gamma!r}")
    try:
        g = float(gamma)
    except (TypeError, ValueError):
        raise FieldInputError(f"gamma must be a finite number > 0 [m^2/s], got {gamma!r}") from None
    if not (math.isfinite(g) and g > 0.0):
        raise FieldInputError(f"gamma must be a finite number > 0 [m^2/s], got {g}")
    return g


def _three(x):
    """Fast path: ``x`` as a list of 3 Python numbers, or None when it is not a 3-vector."""
    t = type(x)
    if t is np.ndarray:
        if x.shape == (3,) and x.dtype.kind in "fiu":
            return x.tolist()
        return None
    if (t is tuple or t is list) and len(x) == 3:
        a, b, c = x
        ta, tb, tc = type(a), type(b), type(c)
        if (ta is float or ta is int) and (tb is float or tb is int) and (tc is float or tc is int):
            return x
    return None


def _as_array(name: str, x, check_finite: bool = True) -> np.ndarray:
    try:
        a = np.asarray(x, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise FieldInputError(f"{name} must be an array of numbers: {exc}") from None
    if not (a.shape == (3,) or (a.ndim == 2 and a.shape[1] == 3)):
        raise FieldInputError(f"{name} must have shape (3,) or (N, 3), got {a.shape}")
    if check_finite and not np.isfinite(a).all():
        rows = np.atleast_2d(a)
        bad = int(np.flatnonzero(~np.isfinite(rows).all(axis=1))[0])
        raise FieldInputError(f"{name} must be finite; row {bad} is {rows[bad].tolist()}")
    return a


class SafetyField:
    """Cumulative kinetostatic safety field of a rigid body (eqs. 5-8, Remark 2, eq. 11).

    Build with :meth:`from_mesh`, :meth:`from_file`, :meth:`box` or :meth:`load`. The
    object is immutable; arrays it hands out are read-only.
    """

    __slots__ = ("_gamma", "_hash", "_mom", "_params", "_rows", "_s")

    def __init__(self, moments: SurfaceMoments, gamma: float, mesh_hash: str | None = None):
        """Internal: use the ``from_*`` constructors. ``moments`` must be validated."""
        self._mom = moments
        self._gamma = check_gamma(gamma)
        self._hash = mesh_hash
        for arr in (moments.m1, moments.cov, moments.k3, moments.vertices, moments.faces):
            arr.setflags(write=False)
        p = pack_params(moments.m1, moments.cov, moments.k3, self._gamma, moments.bounding_radius)
        p.setflags(write=False)
        self._params = p
        self._rows = p[None, :]  # (1, N_PARAMS), what the batch kernel reads
        self._s = tuple(float(x) for x in p[:14])  # scalar path: plain Python floats

    # ------------------------------------------------------------------ construction
    @classmethod
    def from_mesh(cls, vertices, faces, gamma, weighting: str = "triangle") -> SafetyField:
        """Field of the mesh ``vertices (V, 3)`` [m] (body frame), ``faces (F, 3)`` int.

        ``weighting``: ``"triangle"`` (eq. 8, each kept triangle weighs ``1/N``) or
        ``"area"`` (surface average). Zero-area triangles are dropped and counted in
        :attr:`n_dropped`; ``N`` is the number kept. Raises
        :class:`~kssf_qp.errors.MeshError` for a bad mesh and
        :class:`~kssf_qp.errors.FieldInputError` for a bad gamma or weighting.
        """
        g = check_gamma(gamma)
        return cls(surface_moments(vertices, faces, weighting), g)

    @classmethod
    def from_file(cls, path, gamma, scale: float = 1.0, weighting: str = "triangle") -> SafetyField:
        """Field of a mesh file (STL, OBJ, PLY, COLLADA ``.dae``, ...) through trimesh.

        Vertices are multiplied by ``scale`` (file units -> m); a multi-part scene is
        merged into one mesh with its scene-graph transforms applied. Raises
        :class:`~kssf_qp.errors.MeshFileError` for a missing or unreadable file.
        """
        from kssf_qp.field.mesh_io import load_mesh

        g = check_gamma(gamma)
        mesh = load_mesh(path, scale=scale)
        return cls(surface_moments(mesh.vertices, mesh.faces, weighting), g)

    @classmethod
    def box(cls, size, gamma, weighting: str = "triangle") -> SafetyField:
        """Field of the 12-triangle box of edge lengths ``size (3,)`` [m] centred at 0."""
        g = check_gamma(gamma)
        mesh = box_mesh(size)
        return cls(surface_moments(mesh.vertices, mesh.faces, weighting), g)

    @classmethod
    def load(cls, path) -> SafetyField:
        """Read a coefficient library written by :meth:`save` (:mod:`~kssf_qp.field.library`)."""
        from kssf_qp.field.library import read_library

        lib = read_library(path)
        return cls(lib.moments, lib.gamma, lib.mesh_hash)

    def save(self, path) -> Path:
        """Write this field as a coefficient library (Remark 3.3); returns the path."""
        from kssf_qp.field.library import write_library

        return write_library(path, self._mom, self._gamma, self.mesh_hash)

    def with_gamma(self, gamma) -> SafetyField:
        """The same body with another ``gamma`` [m^2/s] (no moment recomputation)."""
        return SafetyField(self._mom, gamma, self._hash)

    # ------------------------------------------------------------------ properties
    @property
    def gamma(self) -> float:
        """Eq. 1's constant gamma [m^2/s]."""
        return self._gamma

    @property
    def weighting(self) -> str:
        """``"triangle"`` (eq. 8, 1/N) or ``"area"`` (surface average)."""
        return self._mom.weighting

    @property
    def m1(self) -> np.ndarray:
        """``E[r_s]`` (3,) [m], the weighted surface centroid."""
        return self._mom.m1

    @property
    def M2(self) -> np.ndarray:
        """``E[r_s r_s^T]`` (3, 3) [m^2]."""
        m = self._mom.M2
        m.setflags(write=False)
        return m

    @property
    def m3(self) -> np.ndarray:
        """``E[|r_s|^2 r_s]`` (3,) [m^3]."""
        m = self._mom.m3
        m.setflags(write=False)
        return m

    @property
    def cov(self) -> np.ndarray:
        """Centred second moment ``E[(r_s - m1)(r_s - m1)^T]`` (3, 3) [m^2]."""
        return self._mom.cov

    @property
    def k3(self) -> np.ndarray:
        """Centred third moment ``E[|r_s - m1|^2 (r_s - m1)]`` (3,) [m^3]."""
        return self._mom.k3

    @property
    def params(self) -> np.ndarray:
        """Packed parameter row used by the evaluators (see :mod:`~kssf_qp.field.evaluate`)."""
        return self._params

    @property
    def n_triangles(self) -> int:
        """Number of kept (non-degenerate) triangles, the N of eq. 8."""
        return self._mom.n_triangles

    @property
    def n_dropped(self) -> int:
        """Number of degenerate (zero-area) triangles dropped from the input mesh."""
        return self._mom.n_dropped

    @property
    def area(self) -> float:
        """Total area of the kept triangles [m^2]."""
        return self._mom.area

    @property
    def bounding_radius(self) -> float:
        """``max |r_vertex - m1|`` over the kept mesh [m]."""
        return self._mom.bounding_radius

    @property
    def mesh_hash(self) -> str:
        """SHA-256 of the kept mesh (see :func:`kssf_qp.field.library.mesh_hash`)."""
        if self._hash is None:
            from kssf_qp.field.library import mesh_hash

            self._hash = mesh_hash(self._mom.vertices, self._mom.faces)
        return self._hash

    @property
    def vertices(self) -> np.ndarray:
        """Kept mesh vertices (V, 3) [m], body frame."""
        return self._mom.vertices

    @property
    def faces(self) -> np.ndarray:
        """Kept mesh faces (F, 3) int."""
        return self._mom.faces

    def __repr__(self) -> str:
        return (
            f"SafetyField(n_triangles={self.n_triangles}, weighting={self.weighting!r}, "
            f"gamma={self._gamma:g}, area={self.area:.4g} m^2)"
        )

    # ------------------------------------------------------------------ evaluation
    def _batch(self, r, v, check_finite: bool = True):
        """Validated ``(R (N, 3), V (N, 3) | (1, 3) | None, single: bool)`` (finiteness
        left to the caller when ``check_finite`` is false)."""
        R = _as_array("r", r, check_finite)
        single = R.ndim == 1
        R2 = R.reshape(1, 3) if single else R
        if v is None:
            return R2, None, single
        V = _as_array("v", v, check_finite)
        if V.ndim == 1:
            V = V.reshape(1, 3)
        elif single or V.shape[0] != R2.shape[0]:
            raise FieldInputError(
                f"v must have shape (3,) or the shape of r {R.shape}, got {V.shape}"
            )
        return R2, V, single

    def _eval(self, r, v, gradient: bool):
        kernel = _points_kernel()
        R, V, single = self._batch(r, v, check_finite=kernel is None)
        Vz = np.zeros((1, 3)) if V is None else V
        if kernel is not None:
            from kssf_qp.field._numba_kernel import NON_FINITE, OK

            val = np.empty(R.shape[0])
            grad = np.empty((R.shape[0], 3)) if gradient else _NO_GRAD
            status = np.empty(2, np.int64)
            kernel(self._rows, R, Vz, gradient, val, grad, status)
            if status[0] == OK:
                return val, (grad if gradient else None), single
            if status[0] == NON_FINITE:
                self._batch(r, v)  # raises the numpy path's message naming r or v and the row
            bad_row = int(status[1])
        else:
            val, grad = csf_numpy(self._rows, R, Vz, gradient)
            bad = ~np.isfinite(val)
            if grad is not None:
                bad |= ~np.isfinite(grad).all(axis=1)
            if not bad.any():
                return val, grad, single
            bad_row = int(np.flatnonzero(bad)[0])
        raise FieldInputError(
            f"field is not finite at row {bad_row} (r = {R[bad_row].tolist()}): inputs too large"
        )

    def _scalar_error(self, r, v):
        self._eval(r, v, True)  # raises with a precise message
        raise FieldInputError(f"field is not finite at r = {r!r}, v = {v!r}")

    def value(self, r, v=None):
        """CSF(r, v), eq. 6/8 (``v=None``: static field, eq. 7) [m^4/s].

        The true signed value: it can be ``<= 0`` when gamma is below eq. 2's bound.
        Float for ``r (3,)``, ``(N,)`` for ``r (N, 3)``.
        """
        p = _three(r)
        if p is not None:
            q = (0.0, 0.0, 0.0) if v is None else _three(v)
            if q is not None:
                mx, my, mz, cxx, cyy, czz, cxy, cxz, cyz, kx, ky, kz, trc, g = self._s
                ux = p[0] - mx
                uy = p[1] - my
                uz = p[2] - mz
                vx, vy, vz = q
                uu = ux * ux + uy * uy + uz * uz
                vu = vx * ux + vy * uy + vz * uz
                vcu = (
                    (cxx * vx + cxy * vy + cxz * vz) * ux
                    + (cxy * vx + cyy * vy + cyz * vz) * uy
                    + (cxz * vx + cyz * vy + czz * vz) * uz
                )
                val = (
                    g * (trc + uu) - (vx * kx + vy * ky + vz * kz) + trc * vu + 2.0 * vcu + uu * vu
                )
                if math.isfinite(val):
                    return val
                self._scalar_error(r, v)
        val, _, single = self._eval(r, v, False)
        return float(val[0]) if single else val

    def gradient(self, r, v=None) -> np.ndarray:
        """``dCSF/dr`` (Remark 2), ``(3,)`` or ``(N, 3)`` [m^3/s]."""
        p = _three(r)
        if p is not None:
            q = (0.0, 0.0, 0.0) if v is None else _three(v)
            if q is not None:
                mx, my, mz, cxx, cyy, czz, cxy, cxz, cyz, _kx, _ky, _kz, trc, g = self._s
                ux = p[0] - mx
                uy = p[1] - my
                uz = p[2] - mz
                vx, vy, vz = q
                a = 2.0 * (g + vx * ux + vy * uy + vz * uz)
                b = trc + ux * ux + uy * uy + uz * uz
                gx = a * ux + b * vx + 2.0 * (cxx * vx + cxy * vy + cxz * vz)
                gy = a * uy + b * vy + 2.0 * (cxy * vx + cyy * vy + cyz * vz)
                gz = a * uz + b * vz + 2.0 * (cxz * vx + cyz * vy + czz * vz)
                if math.isfinite(gx + gy + gz):
                    return np.array((gx, gy, gz))
                self._scalar_error(r, v)
        _, grad, single = self._eval(r, v, True)
        return grad[0] if single else grad

    def value_and_gradient(self, r, v=None):
        """``(CSF, dCSF/dr)``: ``(float, (3,))`` for ``r (3,)``, ``((N,), (N, 3))`` for
        ``r (N, 3)`` [m^4/s, m^3/s]; a batch is evaluated in one pass (the terms both
        need computed once), a single point by :meth:`value` and :meth:`gradient`."""
        if _three(r) is not None and (v is None or _three(v) is not None):
            return self.value(r, v), self.gradient(r, v)
        val, grad, single = self._eval(r, v, True)
        return (float(val[0]), grad[0]) if single else (val, grad)

    def evasive_displacement(self, r, v=None) -> np.ndarray:
        """Eq. 11 before the rotation to world: ``grad / (CSF |grad|)``, body frame.

        ``(3,)`` or ``(N, 3)`` [1/(m^4/s)]. Raises :class:`FieldInputError` if at any row
        CSF is not strictly positive (gamma below eq. 2's bound there: the displacement
        would point towards the source) or the gradient is zero (direction undefined,
        e.g. the static field at ``r = m1``).
        """
        p = _three(r)
        if p is not None:
            q = (0.0, 0.0, 0.0) if v is None else _three(v)
            if q is not None:
                val = self.value(p, q)
                gx, gy, gz = self.gradient(p, q).tolist()
                norm = math.sqrt(gx * gx + gy * gy + gz * gz)
                if val > 0.0 and norm > 0.0:
                    k = 1.0 / (val * norm)
                    return np.array((gx * k, gy * k, gz * k))
        val, grad, single = self._eval(r, v, True)
        norm = np.sqrt((grad * grad).sum(axis=1))
        bad = ~(val > 0.0) | ~(norm > 0.0)
        if bad.any():
            k = int(np.flatnonzero(bad)[0])
            R, V, _ = self._batch(r, v)
            rk = R[k]
            vk = np.zeros(3) if V is None else V[min(k, V.shape[0] - 1)]
            if not val[k] > 0.0:
                bound = self.gamma_lower_bound(rk, vk)
                raise FieldInputError(
                    f"evasive displacement undefined at row {k}: CSF = {val[k]:.6g} <= 0 "
                    f"(r = {rk.tolist()}, v = {vk.tolist()}); gamma = {self._gamma:g} is "
                    f"below eq. 2's bound {bound:.6g} there, use a larger gamma"
                )
            raise FieldInputError(
                f"evasive displacement undefined at row {k}: the gradient is zero at "
                f"r = {rk.tolist()} (v = {vk.tolist()}), so eq. 11 has no direction"
            )
        d = grad / (val * norm)[:, None]
        return d[0] if single else d

    def gamma_lower_bound(self, r, v):
        """Eq. 2's bound ``max_s |r_s - r| |v|`` [m^2/s] over the kept mesh vertices.

        The maximum of ``|r_s - r|`` over a triangle is attained at a vertex, so this is
        exact for the surface. ``v=None`` gives 0. Float for ``r (3,)``, else ``(N,)``.
        Cost O(N_points x V) (a check, not for the per-tick loop; see
        :class:`~kssf_qp.field.bank.FieldBank`'s ``bound_ok`` for the cheap test).
        """
        R, V, single = self._batch(r, v)
        if V is None:
            return 0.0 if single else np.zeros(R.shape[0])
        verts = self._mom.vertices
        speed = np.sqrt((V * V).sum(axis=1))
        out = np.empty(R.shape[0])
        step = max(1, _BOUND_CHUNK_ELEMENTS // verts.shape[0])
        for i in range(0, R.shape[0], step):
            d = verts[None, :, :] - R[i : i + step, None, :]
            out[i : i + step] = np.sqrt((d * d).sum(axis=2)).max(axis=1)
        out *= speed
        return float(out[0]) if single else out
