"""DAQP's C entry point ``daqp_quadprog``, called from compiled code (``daqp_backend.py``).

``daqp.solve`` (the Cython wrapper) builds DAQP's problem, settings and result structs
and calls ``daqp_quadprog``; around that call it evaluates its keyword defaults and
allocates the bound, sense, primal and dual arrays and an info dict, and the level solver
around it checks and packs the data (``_daqp_kernels.pack_bounds``) and tests the
solution for finiteness: about 70 of the 100 us a level solve took inside the hqp tick on
this machine, against DAQP's own 30 us of setup and solve. :func:`solve_packed` does all
of it in one compiled call: it checks and packs the data, writes the three structs into
preallocated words, calls ``daqp_quadprog`` itself (the symbol of the extension module,
loaded into LLVM's symbol table with ``llvmlite.binding.load_library_permanently``) and
checks the solution. Same C function, same data, same settings: the same bits as
``daqp.solve`` (``tests/controllers/test_daqp_backend.py`` compares them on random
problems).

The structs' layout is DAQP's ``types.h`` / ``api.h`` of the versions in
:data:`VERIFIED_VERSIONS`, written here as words (x86-64 / aarch64 LP64: int 4 bytes,
pointers 8). For another version, or without numba, :func:`available` is False and the
level solver calls ``daqp.solve`` as before.
"""

from __future__ import annotations

import ctypes
import importlib.metadata
import math

import numpy as np

#: DAQP versions whose struct layout this module writes (``DAQPProblem`` 80 bytes,
#: ``DAQPSettings`` 136, ``DAQPResult`` 64)
VERIFIED_VERSIONS = ("0.11.",)
#: words (8 bytes) of the structs: problem, settings, result
PROBLEM_WORDS, SETTINGS_WORDS, RESULT_WORDS = 10, 17, 8
#: :func:`solve_packed`'s own outcomes, outside DAQP's exit flags (-7..2): non-finite
#: data, no bound at all (DAQP not called), a non-finite solution
BAD_DATA, NO_BOUNDS, BAD_SOLUTION = -1001, -1002, -1003


class _Settings(ctypes.Structure):
    """``DAQPSettings`` of DAQP 0.11 (``types.h``)."""

    _fields_ = [(f, ctypes.c_double) for f in (
        "primal_tol", "dual_tol", "zero_tol", "pivot_tol", "progress_tol")] + [
        ("cycle_tol", ctypes.c_int), ("iter_limit", ctypes.c_int)] + [
        (f, ctypes.c_double) for f in (
            "fval_bound", "eps_prox", "eta_prox", "rho_soft", "rel_subopt", "abs_subopt",
            "sing_tol", "refactor_tol", "time_limit", "w_soft")] + [
        ("eq_reduction", ctypes.c_int), ("presolve", ctypes.c_int)]


def _version_ok() -> bool:
    try:
        v = importlib.metadata.version("daqp")
    except importlib.metadata.PackageNotFoundError:
        return False
    return v.startswith(VERIFIED_VERSIONS) and ctypes.sizeof(ctypes.c_void_p) == 8 \
        and ctypes.sizeof(_Settings) == 8 * SETTINGS_WORDS


def _bind():
    """The library loaded for LLVM and ctypes, or None (numba off, daqp absent or of an
    unverified version, symbol missing)."""
    from kssf_qp._jit import enabled

    if not enabled() or not _version_ok():
        return None
    try:
        import daqp
        import llvmlite.binding as llb

        lib = ctypes.CDLL(daqp.__file__)
        lib.daqp_quadprog  # noqa: B018  (raises AttributeError when absent)
        lib.daqp_default_settings  # noqa: B018
        llb.load_library_permanently(daqp.__file__)
    except (ImportError, OSError, AttributeError, RuntimeError):
        return None
    return lib


_LIB = _bind()


def available() -> bool:
    """True when :func:`solve_packed` calls DAQP's C entry point (numba on, daqp of a
    verified version)."""
    return _LIB is not None


def settings_words(iter_limit: int, primal_tol: float, eps_prox: float) -> np.ndarray:
    """``DAQPSettings`` as words: DAQP's defaults (``daqp_default_settings``, the values
    ``daqp.solve``'s keyword defaults hold) with the three settings the level solver sets."""
    s = _Settings()
    _LIB.daqp_default_settings(ctypes.byref(s))
    s.iter_limit, s.primal_tol, s.eps_prox = int(iter_limit), float(primal_tol), float(eps_prox)
    return np.frombuffer(bytes(s), dtype=np.float64).copy()


if _LIB is not None:
    from numba import types

    from kssf_qp._jit import njit
    from kssf_qp.controllers.backends._daqp_kernels import pack_bounds

    # void daqp_quadprog(DAQPResult*, DAQPProblem*, DAQPSettings*): pointers passed as
    # 64-bit integers (the same registers in the LP64 calling conventions)
    _quadprog = types.ExternalFunction(
        "daqp_quadprog", types.void(types.intp, types.intp, types.intp))

    @njit
    def solve_packed(H, g, A, l, u, lb, ub, use_box, bu, bl, x, lam, sense, prob, res,
                     settings):
        """``pack_bounds`` into ``bu``/``bl``, then ``daqp_quadprog`` on ``H``, ``g``,
        ``A`` with them: ``x`` (n) gets the solution, ``res[4] >> 32`` the iterations.
        Returns DAQP's exit flag (> 0 solved), or :data:`BAD_DATA`, :data:`NO_BOUNDS`,
        :data:`BAD_SOLUTION`."""
        m = pack_bounds(H, g, A, l, u, lb, ub, use_box, bu, bl)
        if m < 0:
            return BAD_DATA
        if m == 0:
            return NO_BOUNDS
        n = H.shape[0]
        mA = A.shape[0]
        for i in range(m):
            sense[i] = 0
        # DAQPProblem: n, m, ms | H, f, A, bupper, blower, sense, break_points | nh, type
        prob[0] = n | (m << 32)
        prob[1] = m - mA
        prob[2] = H.ctypes.data
        prob[3] = g.ctypes.data
        prob[4] = A.ctypes.data if mA > 0 else 0
        prob[5] = bu.ctypes.data
        prob[6] = bl.ctypes.data
        prob[7] = sense.ctypes.data
        prob[8] = 0
        prob[9] = 0
        # DAQPResult: x, lam, fval, soft_slack, exitflag | iter, nodes, solve/setup time
        res[0] = x.ctypes.data
        res[1] = lam.ctypes.data
        for i in range(2, RESULT_WORDS):
            res[i] = 0
        _quadprog(res.ctypes.data, prob.ctypes.data, settings.ctypes.data)
        flag = res[4] & 0xFFFFFFFF
        if flag >= 0x80000000:
            flag -= 0x100000000
        if flag >= 1:
            for i in range(n):
                if not math.isfinite(x[i]):
                    return BAD_SOLUTION
        return flag
else:
    solve_packed = None

__all__ = ["BAD_DATA", "BAD_SOLUTION", "NO_BOUNDS", "VERIFIED_VERSIONS", "available",
           "settings_words", "solve_packed"]
