"""numba kernels of the task-priority cascade (``cascade.py``): the tiny dense algebra of one
level, one compiled call per step instead of a chain of small numpy/LAPACK wrappers.

They compute exactly the numpy expressions of ``Cascade`` (``cascade.py``), which is kept as
the readable reference path (``KSSF_QP_NO_NUMBA=1``, tested against these kernels):

* :func:`level_objective` -- ``H = lam I + A^T diag(w) A``, ``g = -A^T (w * b)`` (the
  level objective; tasks with ``A = I`` -- posture, damping, joint repulsion -- add
  ``diag(w)`` and ``-w * b`` directly);
* :func:`project` -- ``Hz = N^T H N``, ``gz = N^T (H x + g)`` (the null-space level QP);
* :func:`shortcut` -- Cholesky ``H = L L^T``; if ``min diag L > 1e-6 max diag L`` the
  unconstrained minimiser ``x = -H^{-1} g`` (two triangular solves) is returned when it
  satisfies ``lo - 1e-12 <= C x <= hi + 1e-12`` (``C = I`` when it has no rows);
* :func:`null_basis` -- ``N_k = N_{k-1} null(A_k N_{k-1})`` from a Householder QR,
  turned toward the last tick's basis (the same subspace as the SVD of the numpy path,
  ``cascade.null_space_svd``);
* :func:`small_qp` -- exact solve of a level with <= 2 free variables;
* :func:`run_levels` -- all of it for every level of a tick in one call;
* :func:`soft_rows` -- which general rows ``qdot = 0`` violates and may be softened, and
  whether one of them is out of the box's reach (``cascade.box_infeasible`` on them).

Shapes: ``H`` (d, d), ``g`` (d,), ``A`` (r, d), ``N`` (n, d), ``C`` (m, d) or (0, d).
Compiled on first call and cached on disk.
"""

from __future__ import annotations

import math

import numpy as np

import kssf_qp.controllers._cascade_layout as L
import kssf_qp.controllers._small_qp as _sq
from kssf_qp._jit import njit
from kssf_qp.controllers._pose_kernels import pose_error6
from kssf_qp.controllers.tasks.base import (
    CODE_CART_REP,
    CODE_DAMPING,
    CODE_EE_POSE,
    CODE_JOINT_REP,
    CODE_POSTURE,
)


@njit
def level_objective(lam, A, b, w, Ib, Iw, H, g):
    """The level objective ``sum_t w_t |A_t qdot - b_t|^2 + lam |qdot|^2`` as
    ``H = lam I + A^T diag(w) A + sum_m diag(Iw_m)`` (n, n) and
    ``g = -A^T (w * b) - sum_m Iw_m * Ib_m`` (n,), written into ``H``, ``g``.

    ``A`` (r, n), ``b``, ``w`` (r,): the stacked rows of the level's general tasks;
    ``Ib``, ``Iw`` (m, n): target and weights of its ``A = I`` tasks, one row per task."""
    r, n = A.shape
    for j in range(n):
        g[j] = 0.0
        for k in range(n):
            H[j, k] = 0.0
        H[j, j] = lam
    for i in range(r):
        wi = w[i]
        bi = b[i]
        for j in range(n):
            a = A[i, j] * wi
            g[j] -= a * bi
            for k in range(n):
                H[j, k] += a * A[i, k]
    for m in range(Ib.shape[0]):
        for j in range(n):
            H[j, j] += Iw[m, j]
            g[j] -= Iw[m, j] * Ib[m, j]


@njit
def project(H, g, x, N, Hz, gz):
    """``Hz = N^T H N`` (d, d), ``gz = N^T (H x + g)`` (d,) into the given outputs."""
    n, d = N.shape
    HN = np.zeros((n, d))
    for i in range(n):
        for k in range(n):
            h = H[i, k]
            for j in range(d):
                HN[i, j] += h * N[k, j]
    for a in range(d):
        for b in range(d):
            s = 0.0
            for i in range(n):
                s += N[i, a] * HN[i, b]
            Hz[a, b] = s
    for a in range(d):
        s = 0.0
        for i in range(n):
            t = g[i]
            for k in range(n):
                t += H[i, k] * x[k]
            s += N[i, a] * t
        gz[a] = s


@njit
def shortcut(H, g, C, lo, hi, x):
    """The exact unconstrained shortcut of ``Cascade._shortcut``; writes ``x`` (d,) and
    returns True when it applies (H well conditioned, ``lo <= C x <= hi``), else False.
    ``C`` with 0 rows stands for the identity."""
    d = H.shape[0]
    L = np.zeros((d, d))
    dmin = np.inf
    dmax = 0.0
    for j in range(d):
        s = H[j, j]
        for k in range(j):
            s -= L[j, k] * L[j, k]
        if not s > 0.0:  # not positive definite (or NaN)
            return False
        ljj = math.sqrt(s)
        L[j, j] = ljj
        dmin = min(dmin, ljj)
        dmax = max(dmax, ljj)
        for i in range(j + 1, d):
            t = H[i, j]
            for k in range(j):
                t -= L[i, k] * L[j, k]
            L[i, j] = t / ljj
    if dmin <= 1e-6 * dmax:
        return False
    y = np.empty(d)
    for i in range(d):  # L y = -g
        t = -g[i]
        for k in range(i):
            t -= L[i, k] * y[k]
        y[i] = t / L[i, i]
    for i in range(d - 1, -1, -1):  # L^T x = y
        t = y[i]
        for k in range(i + 1, d):
            t -= L[k, i] * x[k]
        x[i] = t / L[i, i]
    if C.shape[0] == 0:
        for i in range(d):
            if not (x[i] >= lo[i] - 1e-12 and x[i] <= hi[i] + 1e-12):
                return False
        return True
    return _sq.feasible(C, x, lo, hi, d)


# ---------------------------------------------------------------------------------------
# The fused cascade: task rows, level objectives, shortcuts and null-space updates of all
# levels in one compiled call per tick (``cascade.Cascade._solve_numba``). It returns to
# Python only where a level needs the QP solver, then is resumed with the solver's answer.

#: :func:`run_levels` return codes; the level concerned is written to ``info[0]``
DONE, NEED_SOLVE, NONFINITE = 0, 1, 2


@njit
def box_bounds(q, v_lo, v_hi, p_lo, p_hi, k, lb, ub):
    """``limits/``: the velocity box ``[v_lo, v_hi]`` intersected with the position box
    ``k (p_lo - q) <= qdot <= k (p_hi - q)`` as in ``limits.box.intersect`` (never empty)
    into ``lb``, ``ub`` (n,)."""
    for j in range(q.shape[0]):
        lo = min(max(v_lo[j], k * (p_lo[j] - q[j])), v_hi[j])
        hi = max(min(v_hi[j], k * (p_hi[j] - q[j])), v_lo[j])
        lb[j] = lo
        ub[j] = max(hi, lo)


@njit
def fill_rows(t_level, t_code, t_arm, t_slot, t_nrows, t_weight, t_gain, t_vec,
              q, ee_T, ee_J, ref_T, ref_tw, m, cp_J, dp0, qdot0, A, b, w, Ib, Iw):
    """Rows of every compiled task (``t_code`` != 0) into the level buffers: general rows
    ``A[k, slot:slot+r]``, ``b``, ``w``; ``A = I`` tasks into ``Ib[k, slot]``, ``Iw[k, slot]``.

    * ee_pose (6 rows, arm a): ``A = ee_J[a]``, ``b = m_a (ref_tw + K e) + (1 - m_a)
      ee_J[a] qdot0`` (the blend only for ``m_a < 1``), ``K = t_vec[:6]``,
      ``e`` = :func:`pose_error6` (ref, actual);
    * posture: ``b = gain (t_vec - q)``; damping: ``b = 0``; joint repulsion: ``b = qdot0``;
    * Cartesian repulsion (3P rows): ``A = cp_J`` stacked, ``b = gain dp0``.
    Weights ``t_weight``. Tasks of code 0 are filled by the caller."""
    n = q.shape[0]
    e = np.empty(6)
    for t in range(t_code.shape[0]):
        c = t_code[t]
        k = t_level[t]
        s = t_slot[t]
        wt = t_weight[t]
        if c == CODE_EE_POSE:
            a = t_arm[t]
            pose_error6(ref_T[a], ee_T[a], e)
            mm = m[a]
            for i in range(6):
                v = ref_tw[a, i] + t_vec[t, i] * e[i]
                if mm < 1.0:
                    s0 = 0.0
                    for j in range(n):
                        s0 += ee_J[a, i, j] * qdot0[j]
                    v = mm * v + (1.0 - mm) * s0
                b[k, s + i] = v
                w[k, s + i] = wt
                for j in range(n):
                    A[k, s + i, j] = ee_J[a, i, j]
        elif c == CODE_CART_REP:
            P = t_nrows[t] // 3  # == cp_J.shape[0], checked by the caller
            g = t_gain[t]
            for p in range(P):
                for i in range(3):
                    r = s + 3 * p + i
                    b[k, r] = g * dp0[p, i]
                    w[k, r] = wt
                    for j in range(n):
                        A[k, r, j] = cp_J[p, i, j]
        elif c == CODE_POSTURE or c == CODE_DAMPING or c == CODE_JOINT_REP:
            g = t_gain[t]
            for j in range(n):
                Iw[k, s, j] = wt
                if c == CODE_POSTURE:
                    Ib[k, s, j] = g * (t_vec[t, j] - q[j])
                elif c == CODE_DAMPING:
                    Ib[k, s, j] = 0.0
                else:
                    Ib[k, s, j] = qdot0[j]


@njit
def _clip_into(v, lb, ub, out):
    for j in range(v.shape[0]):
        out[j] = min(max(v[j], lb[j]), ub[j])


@njit
def _all_finite(H, g):
    for i in range(g.shape[0]):
        if not math.isfinite(g[i]):
            return False
        for j in range(g.shape[0]):
            if not math.isfinite(H[i, j]):
                return False
    return True


@njit
def run_levels(k0, resume, ints, flts, buf, q, ee_T, ee_J, ref_T, ref_tw, m, cp_J, dp0, qdot0,
               lb, ub, G, hc, cz, lz, uz):
    """Levels ``k0 ..`` of the cascade of ``cascade.Cascade`` (module docstring of
    ``cascade.py``), on a program packed into ``ints``, ``flts``, ``buf``; the header of
    ``ints`` holds the dimensions and every section's boundaries (``_cascade_layout``).

    ``k0 == 0`` and not ``resume``: first the compiled tasks' rows (:func:`fill_rows` with
    the task table ``tint`` (T, 5) = level, code, arm, slot, rows; ``tflt`` (T, 2) =
    weight, gain; ``tvec``). Level k: objective (:func:`level_objective`) from
    ``A[k, :rows_k]`` and the ``ident_k`` identity tasks (``levint`` (3, K) = rows, ident,
    dims), then level 1: ``x = clip(shortcut)``; level k >= 2: ``Hz = N^T H N``,
    ``gz = N^T (H x + g)`` (:func:`project`), ``x = clip(x + N z)`` with z the shortcut,
    else (d <= 2) the exact :func:`small_qp` on the rows widened by ``relax``;
    ``xs[k] = x``; then ``N <- null_basis(A_k, N, d_{k+1})`` (the basis turned toward last
    tick's basis of the level, kept in ``Nprev[k + 1]``). ``par`` = (lam, relax, shortcut
    on 1/0). ``work`` holds ``H`` (n, n), ``g``, ``Hz`` (d, d), ``gz``, ``N`` (n, d),
    ``lo``, ``hi``, ``x`` (``_cascade_layout.WORK``).

    General rows ``G qdot <= hc`` (``G`` (M, n), ``hc`` (M,), M may be 0) hold on every
    level: level 1 checks them in its shortcut; on level k >= 2 the level's constraint
    matrix is ``C = [N; G N]`` (n + M, d) with bounds ``lz = [lo; -inf]``, ``uz = [hi; hc
    - G x]``, written into ``cz`` (flat, at least (n + M) d), ``lz``, ``uz`` (n + M,), and
    the shortcut and :func:`small_qp` see all of them.

    Returns ``DONE``; ``NEED_SOLVE`` with ``info[0] = k`` when level k needs the solver:
    level 1 reads ``(H, g, lb, ub)`` (and ``G``, ``hc``), level k >= 2 ``(Hz, gz, N, lo,
    hi)`` -- with general rows ``(Hz, gz, C, lz, uz)`` -- (bounds widened by ``relax``);
    the caller then calls again with ``k0 = k``, ``resume`` True and the solver's answer
    in ``z`` (zeros: keep the higher levels' solution); ``NONFINITE`` with ``info[0] =
    k`` if level k's objective is not finite.
    """
    n, K, T, R, M, V = ints[0], ints[1], ints[2], ints[3], ints[4], ints[5]
    oi = ints[L.H_INTS:L.H_FLTS]  # section boundaries, written by the program (layout)
    of = ints[L.H_FLTS:L.H_BUF]
    ob = ints[L.H_BUF:L.H_WORK]
    ow = ints[L.H_WORK:L.HEADER]
    tint = ints[oi[L.I_TINT]:oi[L.I_TINT + 1]].reshape((T, 5))
    levint = ints[oi[L.I_LEVINT]:oi[L.I_LEVINT + 1]].reshape((3, K))
    info = ints[oi[L.I_INFO]:oi[L.I_INFO + 1]]
    par = flts[of[L.F_PAR]:of[L.F_PAR + 1]]
    tflt = flts[of[L.F_TFLT]:of[L.F_TFLT + 1]].reshape((T, 2))
    tvec = flts[of[L.F_TVEC]:of[L.F_TVEC + 1]].reshape((T, V))
    A = buf[ob[L.B_A]:ob[L.B_A + 1]].reshape((K, R, n))
    b = buf[ob[L.B_B]:ob[L.B_B + 1]].reshape((K, R))
    w = buf[ob[L.B_W]:ob[L.B_W + 1]].reshape((K, R))
    Ib = buf[ob[L.B_IB]:ob[L.B_IB + 1]].reshape((K, M, n))
    Iw = buf[ob[L.B_IW]:ob[L.B_IW + 1]].reshape((K, M, n))
    work = buf[ob[L.B_WORK]:ob[L.B_WORK + 1]]
    Nprev = buf[ob[L.B_NPREV]:ob[L.B_NPREV + 1]].reshape((K, n * n))
    xs = buf[ob[L.B_XS]:ob[L.B_XS + 1]].reshape((K, n))
    z = buf[ob[L.B_Z]:ob[L.B_Z + 1]]
    lam, relax, use_shortcut = par[0], par[1], par[2] != 0.0
    oHz, ogz, oN = ow[L.W_HZ], ow[L.W_GZ], ow[L.W_N]
    H = work[ow[L.W_H]:ow[L.W_H + 1]].reshape((n, n))
    g = work[ow[L.W_G]:ow[L.W_G + 1]]
    lo = work[ow[L.W_LO]:ow[L.W_LO + 1]]
    hi = work[ow[L.W_HI]:ow[L.W_HI + 1]]
    x = work[ow[L.W_X]:ow[L.W_X + 1]]
    if k0 == 0 and not resume:
        fill_rows(tint[:, 0], tint[:, 1], tint[:, 2], tint[:, 3], tint[:, 4], tflt[:, 0],
                  tflt[:, 1], tvec, q, ee_T, ee_J, ref_T, ref_tw, m, cp_J, dp0, qdot0, A, b,
                  w, Ib, Iw)
    noC = np.zeros((0, n))
    Mg = G.shape[0]
    for k in range(k0, K):
        r = levint[0, k]
        ni = levint[1, k]
        d = levint[2, k]
        N = work[oN:oN + n * d].reshape((n, d))
        if not (resume and k == k0):
            level_objective(lam, A[k, :r], b[k, :r], w[k, :r], Ib[k, :ni], Iw[k, :ni], H, g)
            if not _all_finite(H, g):
                info[0] = k
                return NONFINITE
            if k == 0:
                if use_shortcut and shortcut(H, g, noC, lb, ub, z[:n]) and (
                        Mg == 0 or _rows_ok(G, hc, z[:n])):
                    _clip_into(z[:n], lb, ub, x)
                else:
                    info[0] = 0
                    return NEED_SOLVE
            else:
                Hz = work[oHz:oHz + d * d].reshape((d, d))
                gz = work[ogz:ogz + d]
                project(H, g, x, N, Hz, gz)
                for j in range(n):
                    lo[j] = lb[j] - x[j]
                    hi[j] = ub[j] - x[j]
                if Mg == 0:
                    C, cl, cu = N, lo, hi
                else:
                    C = cz[:(n + Mg) * d].reshape((n + Mg, d))
                    cl, cu = lz[:n + Mg], uz[:n + Mg]
                    _stack_rows(N, G, hc, x, lo, hi, C, cl, cu)
                if use_shortcut and shortcut(Hz, gz, C, cl, cu, z[:d]):
                    _apply_step(x, N, z[:d], lb, ub)
                else:
                    for j in range(cl.shape[0]):
                        cl[j] -= relax
                        cu[j] += relax
                    if use_shortcut and d <= 2 and small_qp(Hz, gz, C, cl, cu, z[:d]):
                        _apply_step(x, N, z[:d], lb, ub)
                    else:
                        info[0] = k
                        return NEED_SOLVE
        elif k == 0:
            _clip_into(z[:n], lb, ub, x)
        else:
            _apply_step(x, N, z[:d], lb, ub)
        for j in range(n):
            xs[k, j] = x[j]
        if k < K - 1:
            dn = levint[2, k + 1]
            prev = Nprev[k + 1, :n * dn].reshape((n, dn))
            Nn = np.empty((n, dn))
            if k == 0:
                null_basis(A[k, :r], np.zeros((n, 0)), dn, prev, Nn)
            else:
                null_basis(A[k, :r], N, dn, prev, Nn)
            work[oN:oN + n * dn] = Nn.ravel()
            Nprev[k + 1, :n * dn] = Nn.ravel()
    return DONE


@njit
def _rows_ok(G, hc, x):
    """``G x <= hc + 1e-12`` row by row (False on NaN)."""
    for i in range(G.shape[0]):
        s = 0.0
        for j in range(G.shape[1]):
            s += G[i, j] * x[j]
        if not s <= hc[i] + 1e-12:
            return False
    return True


@njit
def _stack_rows(N, G, hc, x, lo, hi, C, cl, cu):
    """A null-space level's constraint rows with general rows: ``C = [N; G N]`` (n + M,
    d), ``cl = [lo; -inf]``, ``cu = [hi; hc - G x]``."""
    n, d = N.shape
    for i in range(n):
        for a in range(d):
            C[i, a] = N[i, a]
        cl[i] = lo[i]
        cu[i] = hi[i]
    for r in range(G.shape[0]):
        gx = 0.0
        for j in range(n):
            gx += G[r, j] * x[j]
        for a in range(d):
            s = 0.0
            for j in range(n):
                s += G[r, j] * N[j, a]
            C[n + r, a] = s
        cl[n + r] = -np.inf
        cu[n + r] = hc[r] - gx


@njit
def _apply_step(x, N, z, lb, ub):
    """``x <- clip(x + N z, lb, ub)``."""
    n, d = N.shape
    for j in range(n):
        s = x[j]
        for i in range(d):
            s += N[j, i] * z[i]
        x[j] = min(max(s, lb[j]), ub[j])


@njit
def null_basis(A, N, d_next, prev, out):
    """An orthonormal basis (n, d_next) of ``{N z : A N z = 0}`` into ``out``, continuous
    from tick to tick.

    ``A`` (r, n), ``N`` (n, d) orthonormal (d = 0 stands for the identity, d = n),
    ``d_next = d - r`` (the nominal dimension). Householder QR of ``M^T = (A N)^T`` (d, r)
    gives ``Q`` (d, d) whose last ``d - r`` columns span ``null(M)`` (exactly when M has
    full row rank; at a rank drop a subspace of it, conservative like the SVD choice of
    ``cascade.null_space_svd``). The basis is then turned toward ``prev`` (n, d_next), the last
    tick's basis of this level: ``prev`` projected onto the new subspace and
    re-orthonormalised (modified Gram-Schmidt), so that a slowly moving subspace gets a
    slowly moving basis (warm starts in z stay meaningful). If the projection degenerates
    (a column keeps < 0.5 of its length) the plain QR basis is used. The subspace is the
    same either way, so the cascade's solution does not depend on it.
    """
    r = A.shape[0]
    if N.shape[1] == 0:
        n = A.shape[1]
        d = n
        Mt = np.empty((d, r))
        for i in range(d):
            for j in range(r):
                Mt[i, j] = A[j, i]
    else:
        n, d = N.shape
        Mt = np.empty((d, r))
        for i in range(d):
            for j in range(r):
                s = 0.0
                for k in range(n):
                    s += A[j, k] * N[k, i]
                Mt[i, j] = s
    Q = np.eye(d)
    vh = np.empty(d)
    for j in range(min(r, d)):  # Householder reflector of column j, rows j..d-1
        nrm = 0.0
        for i in range(j, d):
            nrm += Mt[i, j] * Mt[i, j]
        nrm = math.sqrt(nrm)
        if nrm == 0.0:
            continue
        alpha = -nrm if Mt[j, j] >= 0.0 else nrm
        for i in range(j, d):
            vh[i] = Mt[i, j]
        vh[j] -= alpha
        vn = 0.0
        for i in range(j, d):
            vn += vh[i] * vh[i]
        if vn == 0.0:
            continue
        for c in range(j, r):  # Mt <- (I - 2 v v^T / v^T v) Mt
            s = 0.0
            for i in range(j, d):
                s += vh[i] * Mt[i, c]
            s *= 2.0 / vn
            for i in range(j, d):
                Mt[i, c] -= s * vh[i]
        for row in range(d):  # Q <- Q (I - 2 v v^T / v^T v)
            s = 0.0
            for i in range(j, d):
                s += Q[row, i] * vh[i]
            s *= 2.0 / vn
            for i in range(j, d):
                Q[row, i] -= s * vh[i]
    # new basis B = N Q[:, d - d_next:]  (n, d_next)
    off = d - d_next
    B = np.empty((n, d_next))
    for i in range(n):
        for c in range(d_next):
            if N.shape[1] == 0:
                B[i, c] = Q[i, off + c]
            else:
                s = 0.0
                for k in range(d):
                    s += N[i, k] * Q[k, off + c]
                B[i, c] = s
    # align with prev: P = B (B^T prev), then modified Gram-Schmidt
    C = np.zeros((d_next, d_next))
    for a in range(d_next):
        for c in range(d_next):
            s = 0.0
            for i in range(n):
                s += B[i, a] * prev[i, c]
            C[a, c] = s
    ok = True
    for c in range(d_next):
        for i in range(n):
            s = 0.0
            for a in range(d_next):
                s += B[i, a] * C[a, c]
            out[i, c] = s
        for c2 in range(c):
            s = 0.0
            for i in range(n):
                s += out[i, c2] * out[i, c]
            for i in range(n):
                out[i, c] -= s * out[i, c2]
        nrm = 0.0
        for i in range(n):
            nrm += out[i, c] * out[i, c]
        nrm = math.sqrt(nrm)
        if not nrm >= 0.5:
            ok = False
            break
        for i in range(n):
            out[i, c] /= nrm
    if not ok:
        for i in range(n):
            for c in range(d_next):
                out[i, c] = B[i, c]


#: the exact solve of a level with <= 2 free variables, compiled (``_small_qp.small_qp``)
small_qp = njit(_sq.small_qp)


@njit
def soft_rows(G, h, w, lb, ub, margin):  # pragma: no cover - compiled
    """``(k, out)``: ``k`` the number of rows with slack weight ``w > 0`` that ``qdot = 0``
    violates (``h < 0``); ``out`` True if one of them holds for no ``qdot`` in the box: its
    least value over the box, ``sum_j min(G_ij lb_j, G_ij ub_j)``, exceeds ``h_i`` by more
    than ``margin`` (a row whose least value is not a number is not called out of reach,
    as ``cascade.box_infeasible``)."""
    k = 0
    out = False
    for i in range(G.shape[0]):
        if not (w[i] > 0.0 and h[i] < 0.0):
            continue
        k += 1
        if out:
            continue
        least = 0.0
        for j in range(G.shape[1]):
            a, b = G[i, j] * lb[j], G[i, j] * ub[j]
            least += a if a < b else (b if b <= a else np.nan)
        if least > h[i] + margin:
            out = True
    return k, out
