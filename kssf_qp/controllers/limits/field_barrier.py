"""Field barrier: the safety field itself as a hard constraint at the control points.

For a control point at world position ``r_w`` (Jacobian ``J_P`` (3, n)) and a source with
pose ``(R, p)``, twist ``(v_o, omega)`` and field CSF, the barrier function is

    h = CSF(r) - c,        r = R^T (r_w - p)   (eq. 3),      c = gamma (rho^2 + tr Cov)

and the constraint is the control-barrier condition ``dh/dt >= -alpha h`` with

    dh/dt = grad CSF(r) . R^T (J_P qdot - v_o - omega x (r_w - p))     (eq. 4, Remark 2)

i.e. the row ``-(R grad)^T J_P qdot <= alpha h - (R grad) . (v_o + omega x (r_w - p))``:
the source's tracked twist enters the row, so the robot is asked to move before the
source arrives. With ``h >= 0`` at the start, the condition keeps ``h >= 0`` along the
continuous-time motion (the comparison lemma), up to the discretisation of one period.

What it guarantees geometrically. With the static field (``kinetic: false``, the
default), ``CSF = gamma (|r - m1|^2 + tr Cov)``, so ``h >= 0`` is exactly ``|r - m1| >=
rho``: the control point stays ``rho`` [m] from the source's surface centroid. That is
a sphere around the centroid, whatever the source's shape -- an elongated forearm
needs a ``rho`` of half its length to be covered, which makes the barrier conservative
along its axis and says nothing about the robot's links between control points. With
``kinetic: true`` the barrier is on eq. 6's field evaluated with the source-induced
relative velocity (the robot at rest): it tightens when the source approaches, but its
gradient can point toward a fast source (see ``docs/``), so the default is static.
The distance constraint (``distance.py``) is the geometric guarantee; the barrier is
the field's own, and the README compares the two.

Rows only for pairs within ``rho + influence`` of the centroid; rows that ``qdot = 0``
already violates get ``slack_weight`` (softened by the cascade's slack level).
"""

from __future__ import annotations

import numpy as np

from kssf_qp._jit import kernels
from kssf_qp.controllers.limits.constraint import Constraint, ConstraintTick
from kssf_qp.field import FieldBank

_bk = kernels("kssf_qp.controllers.limits._barrier_kernels")


class FieldBarrierLimit:
    """Rows of the field barrier (module docstring) for the tick's control points and
    sources of the kinds ``sources``."""

    name = "field_barrier"

    def __init__(self, robot, radius_m: float, alpha: float, influence_m: float,
                 sources: tuple[str, ...] = ("obstacle", "human"), slack_weight: float = 1e4,
                 kinetic: bool = False):
        self.n = int(robot.n)
        self.rho = float(radius_m)
        self.alpha = float(alpha)
        self.reach = float(radius_m + influence_m)
        self.kinds = tuple(sources)
        self.slack_weight = float(slack_weight)
        self.kinetic = bool(kinetic)
        self._banks: dict[tuple[int, ...], tuple[FieldBank, np.ndarray]] = {}
        self.last_pairs = 0
        self.use_numba = _bk is not None

    def _bank(self, fields: list) -> tuple[FieldBank, np.ndarray]:
        """A FieldBank of ``fields`` (cached per field set) and each field's ``c`` offset."""
        key = tuple(id(f) for f in fields)
        hit = self._banks.get(key)
        if hit is None:
            c = np.array([f.gamma * (self.rho ** 2 + float(np.trace(f.cov))) for f in fields])
            hit = (FieldBank(fields), c)
            if len(self._banks) > 64:
                self._banks.clear()
            self._banks[key] = hit
        return hit

    def compute_qp_inequalities(self, tick: ConstraintTick) -> Constraint:
        srcs = [s for s in tick.sources if s.kind in self.kinds and s.valid]
        self.last_pairs = 0
        if not srcs:
            return Constraint.empty(self.n)
        if self.use_numba and not self.kinetic:
            return self._static_compiled(tick.kin, srcs)
        return self._rows_numpy(tick.kin, srcs)

    def _static_compiled(self, kin, srcs: list) -> Constraint:
        """The static barrier in one compiled call (``_barrier_kernels``)."""
        r_w = np.asarray(kin.cp_positions, dtype=float)
        J = np.asarray(kin.cp_jacobians, dtype=float)
        S, P = len(srcs), r_w.shape[0]
        T = np.stack([s.T_wl for s in srcs])
        R, p = np.ascontiguousarray(T[:, :3, :3]), np.ascontiguousarray(T[:, :3, 3])
        v_o = np.stack([s.v_o for s in srcs]).astype(float)
        om = np.stack([s.omega for s in srcs]).astype(float)
        m1 = np.stack([s.field.m1 for s in srcs]).astype(float)
        gam = np.array([s.field.gamma for s in srcs])
        K = P * S
        G, h, w = np.empty((K, self.n)), np.empty(K), np.empty(K)
        pair = np.empty((K, 2), dtype=np.int64)
        k = _bk.static_barrier_rows(r_w, J, R, p, v_o, om, m1, gam, self.rho, self.alpha,
                                    self.reach, self.slack_weight, G, h, w, pair)
        self.last_pairs = int(k)
        return Constraint(G[:k], h[:k], w[:k])

    def _rows_numpy(self, kin, srcs: list) -> Constraint:
        """The reference path (and the kinetic barrier): field values from a FieldBank."""
        r_w = np.asarray(kin.cp_positions, dtype=float)  # (P, 3)
        J = np.asarray(kin.cp_jacobians, dtype=float)  # (P, 3, n)
        pair_p, pair_s, r_loc, u_w, vs_w = [], [], [], [], []
        for j, s in enumerate(srcs):
            R, p = s.T_wl[:3, :3], s.T_wl[:3, 3]
            c_w = p + R @ s.field.m1
            near = np.flatnonzero(np.linalg.norm(r_w - c_w, axis=1) < self.reach)
            if near.size == 0:
                continue
            u = r_w[near] - p  # (k, 3) world offset from the source origin
            vs = s.v_o + np.cross(s.omega, u)  # source velocity at the points [m/s]
            pair_p.append(near)
            pair_s.append(np.full(near.size, j))
            r_loc.append(u @ R)  # R^T u row by row
            u_w.append(u)
            vs_w.append(vs)
        if not pair_p:
            return Constraint.empty(self.n)
        ip, js = np.concatenate(pair_p), np.concatenate(pair_s)
        r = np.concatenate(r_loc)
        vs = np.concatenate(vs_w)
        bank, c = self._bank([s.field for s in srcs])
        Rs = np.stack([srcs[j].T_wl[:3, :3] for j in range(len(srcs))])[js]  # (K, 3, 3)
        v_loc = None
        if self.kinetic:  # the point's velocity relative to the source, robot at rest
            v_loc = np.einsum("kji,kj->ki", Rs, -vs)
        ev = bank.evaluate(js, r, v_loc, gradient=True)
        h_b = ev.value - c[js]
        grad_w = np.einsum("kij,kj->ki", Rs, ev.gradient)  # R grad, world [m^3/s]
        G = -np.einsum("ki,kin->kn", grad_w, J[ip])
        h = self.alpha * h_b - np.einsum("ki,ki->k", grad_w, vs)
        w = np.where(h < 0.0, self.slack_weight, 0.0)
        self.last_pairs = int(ip.size)
        return Constraint(G, h, w)

    def barrier_values(self, tick: ConstraintTick) -> np.ndarray:
        """``h`` (P, S) of every control point and source of the tick (for tests and
        diagnostics; sources of other kinds or invalid ones are NaN columns)."""
        kin = tick.kin
        r_w = np.asarray(kin.cp_positions, dtype=float)
        out = np.full((r_w.shape[0], len(tick.sources)), np.nan)
        for j, s in enumerate(tick.sources):
            if s.kind not in self.kinds or not s.valid:
                continue
            R, p = s.T_wl[:3, :3], s.T_wl[:3, 3]
            u = r_w - p
            v = None
            if self.kinetic:
                v = (-(s.v_o + np.cross(s.omega, u))) @ R
            val = s.field.value(u @ R, v)
            out[:, j] = val - s.field.gamma * (self.rho ** 2 + float(np.trace(s.field.cov)))
        return out
