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
:data:`VERIFIED_VERSIONS` (exactly: a patch release may grow a struct), written here as
words (64-bit little-endian LP64: int 4 bytes, pointers 8, two ints in one word low
first). Three checks guard it: the version and byte order (:func:`bound`), the settings
struct's size (``daqp_default_settings`` into a buffer with a guard region after the 136
bytes, which must stay untouched), and once per process a small QP solved both ways, exit
flag, iterations and solution equal bit for bit (:func:`available`). If one fails, or
without numba, the level solver calls ``daqp.solve`` as before.
"""

from __future__ import annotations

import ctypes
import importlib.metadata
import math
import sys

import numpy as np

#: DAQP versions whose struct layout this module writes (``DAQPProblem`` 80 bytes,
#: ``DAQPSettings`` 136, ``DAQPResult`` 64), exactly: a later release may grow a struct
VERIFIED_VERSIONS = ("0.11.0",)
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
    # 64-bit little-endian: the words pack two 32-bit fields as (low, high)
    return v in VERIFIED_VERSIONS and ctypes.sizeof(ctypes.c_void_p) == 8 \
        and sys.byteorder == "little"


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
        if not _settings_fit(lib):
            return None
        llb.load_library_permanently(daqp.__file__)
    except (ImportError, OSError, AttributeError, RuntimeError):
        return None
    return lib


def _settings_fit(lib) -> bool:
    """``daqp_default_settings`` writes exactly the 136 bytes of :class:`_Settings` (a
    guard region after them stays untouched) and plausible defaults (tolerance, limit)."""
    guard = 256
    buf = (ctypes.c_ubyte * (ctypes.sizeof(_Settings) + guard))(*([0xA5] * (
        ctypes.sizeof(_Settings) + guard)))
    lib.daqp_default_settings(ctypes.byref(buf))
    if any(b != 0xA5 for b in bytes(buf)[ctypes.sizeof(_Settings):]):
        return False
    s = _Settings.from_buffer_copy(bytes(buf)[:ctypes.sizeof(_Settings)])
    return 0.0 < s.primal_tol < 1e-2 and 0 < s.iter_limit


_LIB = _bind()


_CHECKED: list[bool] = []


def bound() -> bool:
    """True when DAQP's C entry point is bound (numba on, daqp of a verified version and
    layout); :func:`available` also checks it against ``daqp.solve``."""
    return _LIB is not None


def available() -> bool:
    """True when :func:`solve_packed` calls DAQP's C entry point: it is bound and, checked
    once per process, gives what ``daqp.solve`` gives on a small QP (exit flag,
    iterations and solution bit for bit; else the level solver uses ``daqp.solve``). That
    check is also :func:`solve_packed`'s first call, with the argument types of every
    later one: numba loads (or compiles) it here, when a level solver is built, not on the
    first tick of a loop that needs a level solve (a few ms, more than a period)."""
    if _LIB is None:
        return False
    if not _CHECKED:
        _CHECKED.append(_agrees_with_daqp())
    return _CHECKED[0]


def _agrees_with_daqp() -> bool:
    import daqp

    H = np.array([[2.0, 0.5, 0.0], [0.5, 1.0, 0.1], [0.0, 0.1, 3.0]])
    g = np.array([1.0, -2.0, 0.5])
    A = np.array([[1.0, 1.0, 1.0], [1.0, -1.0, 0.0]])
    l, u = np.array([-np.inf, -0.2]), np.array([0.3, 0.2])
    lb, ub = np.full(3, -0.4), np.full(3, 0.4)
    bu, bl = np.empty(5), np.empty(5)
    x, lam, sense = np.empty(3), np.empty(5), np.zeros(5, dtype=np.intc)
    prob = np.zeros(PROBLEM_WORDS, dtype=np.int64)
    res = np.zeros(RESULT_WORDS, dtype=np.int64)
    settings = settings_words(100, 1e-6, 1e-6)
    flag = solve_packed(H, g, A, l, u, lb, ub, True, bu, bl, x, lam, sense, prob, res,
                        settings)
    xr, _f, fr, info = daqp.solve(H, g, A, bu, bl, iter_limit=100, primal_tol=1e-6,
                                  eps_prox=1e-6)
    return (flag == fr >= 1 and int(res[4] >> 32) == int(info.get("iterations", -1))
            and np.array_equal(x, np.asarray(xr, dtype=float)))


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
           "bound", "settings_words", "solve_packed"]
