"""Evasive displacements and the joint-space evasive velocity: THE shared hot path.

For every (control point S, danger source l) pair acting on it -- external sources act
on every control point, the robot's link sources on the control points of the arms
listed in ``robot.self_collision`` -- one tick computes

    r = R_wl^T (r_w - p_wl)                                                    (eq. 3)
    v = R_wl^T (v_w - v_o - omega x (r_w - p_wl))     (v = 0: static field)    (eq. 4)
    dp0_{S,l} = R_wl grad CSF(r, v) / (CSF(r, v) |grad CSF(r, v)|)             (eq. 11)

with one batched ``FieldBank.evaluate`` call for all pairs, then

    dp0_S  = sum_l dp0_{S,l}                 (P, 3) world frame  [1/(field unit)]
    SF_arm = sum_{S in arm} |dp0_S|          (sec. 3.2; optionally human sources only)
    qdot0  = sum_S k_v J_{S,v}^T dp0_S       (n,) [rad/s]                      (eq. 12/13)

``r_w``, ``v_w`` are the control point's world position and velocity
(``kin.cp_positions``, ``kin.cp_velocities``), ``(T_wl, v_o, omega)`` the source pose
and twist (``SourceState`` for external sources, ``kin.link_poses/link_v_o/link_omega``
for link sources). Static (eq. 7) or kinetostatic (eq. 6) per source: ``SourceState.kinetic``
for external sources, ``EvasionConfig.self_kinetic`` for link sources.

CSF <= 0 (gamma below the bound of eq. 2) would flip eq. 11. Two mechanisms prevent that:

* *velocity admissibility* (eq. 2): before the field is evaluated, the relative velocity
  of each pair is scaled down, keeping its direction, to at most
  ``gamma / (|r - m1| + R)`` (R: the source's bounding radius about its centroid m1), so
  that ``gamma >= |r_s - r| |v|`` holds for every surface point r_s and the field stays
  positive. The field is then that of the fastest relative motion eq. 2 admits: a
  faster approach is as dangerous as the fastest one the chosen gamma can represent.
  Without this, a fast joint motion makes CSF -> 0, |dp0| = 1/CSF explodes and the
  velocity it commands feeds back into v (a runaway).
  Pairs scaled are counted in ``EvasionResult.n_saturated``.
* a floor: the value is floored at ``csf_floor`` so the displacement keeps the gradient
  direction with the largest allowed magnitude ``1 / csf_floor``; such pairs are counted
  in ``EvasionResult.n_floored``.

Neither keeps the *direction* repulsive: with CSF > 0 and eq. 2 satisfied, the
kinetostatic gradient still points toward a source that approaches fast enough
(``kssf_qp.field.gradient_reversal_speed``; for a forearm box the velocity cap does not
prevent it beyond 0.24 m across the box, ``docs/REPRODUCTION.md``). That is what
``gradient_guard`` is for.

Two options, both off by default (the paper's behaviour) and used by the shipped hqp
settings: ``gradient_guard`` -- on the approach line of a fast source the kinetostatic
gradient points *toward* the source although eq. 2 holds (see ``docs/``), so a reversed
gradient (``g . (r - m1) < 0``) is replaced by the static one ``2 gamma (r - m1)``;
``self_range_m`` -- the self-collision field never vanishes (``|dp0| = 1/CSF``), so link
sources whose centroid is farther than this from a control point are left out (arms far
apart do not push each other).

The pair index arrays (which control point, which source, which field row), the scatter
matrices and the kernel's scratch buffers are built once per layout (robot + the tuple of
external fields, their kinetic flags and kinds) and cached, not rebuilt per tick. With
numba and a bank that offers its compiled per-row field function (``FieldBank`` on the
numba backend: ``row_function`` + ``params``), a tick is one compiled call
(``_evasion_kernels.evasion_tick``: eqs. 3-4, 2, 6, 11 and the sums above). Otherwise
(``KSSF_QP_NO_NUMBA=1``, ``use_numba=False``, or a ``bank_factory`` whose bank has no
compiled row function) the numpy reference ``_compute_numpy`` runs: the readable version,
with one ``bank.evaluate`` call, that the kernel is tested against.

Every :class:`EvasionResult` owns its arrays (fresh per call, or size 0): a result kept
across ticks is not overwritten by later calls.
"""

from __future__ import annotations

import operator
from dataclasses import dataclass
from typing import Any, NamedTuple

import numpy as np

from kssf_qp._jit import kernels
from kssf_qp.controllers.config import EvasionConfig
from kssf_qp.errors import KssfError

_kern = kernels("kssf_qp.controllers.safety._evasion_kernels")


class EvasionResult(NamedTuple):
    """One tick of evasion.

    ``dp0`` (P, 3) per control point, world; ``sf`` arm -> SF; ``qdot0`` (n,) [rad/s];
    ``dp0_pairs`` (K, 3) per pair (world); ``csf`` (K,) field values per pair;
    ``finite``: all numbers finite; ``n_floored``: pairs whose CSF was floored;
    ``n_saturated``: pairs whose relative velocity was scaled to eq. 2's admissible speed.
    """

    dp0: np.ndarray
    sf: dict[str, float]
    qdot0: np.ndarray
    dp0_pairs: np.ndarray
    csf: np.ndarray
    finite: bool
    n_floored: int
    n_saturated: int = 0


@dataclass
class _Layout:
    key: tuple
    bank: Any
    cp: np.ndarray  # (K,) control point per pair
    src: np.ndarray  # (K,) row in the stacked [link sources, external sources] arrays
    kinetic: np.ndarray  # (K,) float 1/0
    human: np.ndarray  # (K,) bool
    scatter: np.ndarray  # (P, K) 0/1: pair -> control point sum
    arm_of_cp: np.ndarray  # (A, P) 0/1
    arm_index: np.ndarray  # (P,) int: arm of each control point
    m1: np.ndarray  # (K, 3) centroid of each pair's source, its body frame [m]
    v_adm: np.ndarray  # (K,) gamma of each pair's source [m^2/s]
    radius: np.ndarray  # (K,) bounding radius of each pair's source about m1 [m]
    # numba kernel only (params None: the bank offers no compiled row function)
    pairs: np.ndarray  # (K, 4) int64: cp, src, kinetic 1/0, human 1/0
    params: np.ndarray | None  # (L + E, N_PARAMS) the bank's stacked field rows
    sf: np.ndarray  # (A,) scratch: SF per arm (copied into the result's dict)

    def admissible(self, r: np.ndarray, v: np.ndarray) -> int:
        """Scale each row of ``v`` (K, 3) in place to eq. 2's admissible speed
        ``gamma / (|r - m1| + R)``; returns how many rows were scaled."""
        speed = np.sqrt(np.einsum("ki,ki->k", v, v))
        dist = np.sqrt(np.einsum("ki,ki->k", r - self.m1, r - self.m1)) + self.radius
        limit = self.v_adm / dist
        over = speed > limit
        n = int(np.count_nonzero(over))
        if n:
            v[over] *= (limit[over] / speed[over])[:, None]
        return n


def _readonly(a: np.ndarray) -> np.ndarray:
    a.setflags(write=False)
    return a


# size-0 stand-ins (immutable: nothing to write), shared by every call
_NO_PAIRS3 = _readonly(np.zeros((0, 3)))
_NO_PAIRS = _readonly(np.zeros(0))
_NO_LINK = (_readonly(np.zeros((0, 4, 4))), _readonly(np.zeros((0, 3))),
            _readonly(np.zeros((0, 3))))
_NO_EXT = (np.zeros((0, 4, 4)), np.zeros((0, 3)), np.zeros((0, 3)))


#: per source: what the layout depends on (the field object itself, not its id, so a
#: key keeps its fields alive and an id cannot be reused by another field)
_layout_key = operator.attrgetter("field", "kinetic", "kind")


def _make_bank(fields: list[Any]) -> Any:
    from kssf_qp.field import FieldBank

    return FieldBank(fields)


class Evasion:
    """Computes :class:`EvasionResult` for a robot; the layout is cached per source list.

    ``bank_factory`` builds the stacked field evaluator from a list of fields (default
    ``kssf_qp.field.FieldBank``); it must return an object with
    ``evaluate(index (K,), r (K, 3), v (K, 3)) -> .value (K,), .gradient (K, 3)``.
    """

    def __init__(self, robot: Any, cfg: EvasionConfig, bank_factory=_make_bank):
        self.robot = robot
        self.cfg = cfg
        self.bank_factory = bank_factory
        self.arms = [a.name for a in robot.arms]
        self.P = len(robot.control_points)
        self.L = len(robot.link_sources)
        self.n = int(robot.n)
        #: self-collision activation range [m] (inf: the paper's, every pair counts)
        self._self_range = np.inf if cfg.self_range_m is None else float(cfg.self_range_m)
        self._layout: _Layout | None = None
        self._zero_sf = {a: 0.0 for a in self.arms}

    def _build_layout(self, key: tuple, sources: list[Any]) -> _Layout:
        robot = self.robot
        cps, srcs, kin_flags, human = [], [], [], []
        arm_index = {a: i for i, a in enumerate(self.arms)}
        for arm in robot.arms:
            for lsi in robot.self_collision.get(arm.name, []):
                for c in arm.control_point_idx:
                    cps.append(c)
                    srcs.append(lsi)
                    kin_flags.append(1.0 if self.cfg.self_kinetic else 0.0)
                    human.append(False)
        for e, s in enumerate(sources):
            for c in range(self.P):
                cps.append(c)
                srcs.append(self.L + e)
                kin_flags.append(1.0 if s.kinetic else 0.0)
                human.append(s.kind == "human")
        fields = [ls.field for ls in robot.link_sources] + [s.field for s in sources]
        K = len(cps)
        cp = np.asarray(cps, dtype=np.intp)
        scatter = np.zeros((self.P, K))
        scatter[cp, np.arange(K)] = 1.0
        arm_of_cp = np.zeros((len(self.arms), self.P))
        arm_idx = np.zeros(self.P, dtype=np.int64)
        for c, point in enumerate(robot.control_points):
            arm_of_cp[arm_index[point.arm], c] = 1.0
            arm_idx[c] = arm_index[point.arm]
        bank = self.bank_factory(fields) if fields else None
        src_f = [fields[i] for i in srcs]
        m1 = np.array([np.asarray(f.m1, dtype=float) for f in src_f]).reshape(K, 3)
        gam = np.array([float(f.gamma) for f in src_f])
        rad = np.array([float(f.bounding_radius) for f in src_f])
        src = np.asarray(srcs, dtype=np.int64)
        pairs = np.empty((K, 4), dtype=np.int64)
        pairs[:, 0] = cp
        pairs[:, 1] = src
        pairs[:, 2] = np.asarray(kin_flags) != 0.0
        pairs[:, 3] = human
        params = None
        if _kern is not None and getattr(bank, "row_function", None) is _kern.csf_row:
            params = np.ascontiguousarray(bank.params, dtype=np.float64)
        return _Layout(key, bank, cp.astype(np.int64), src, np.asarray(kin_flags),
                       np.asarray(human, dtype=bool), scatter, arm_of_cp, arm_idx, m1, gam, rad,
                       pairs, params, np.zeros(len(self.arms)))

    def layout(self, sources: list[Any]) -> _Layout:
        key = tuple(map(_layout_key, sources))
        if self._layout is None or self._layout.key != key:
            self._layout = self._build_layout(key, sources)
        return self._layout

    def compute(self, kin: Any, sources: list[Any], ext: tuple | None = None,
                use_numba: bool | None = None) -> EvasionResult:
        """Evasion for the kinematics ``kin`` and the (screened) external ``sources``.

        ``ext``: optional pre-stacked ``(T_wl (E,4,4), v_o (E,3), omega (E,3))`` of
        ``sources``; ``use_numba`` False forces the numpy reference path (None or True:
        the compiled kernel when the layout's bank supports it, see the module docstring).
        Non-finite ``r``/``v`` of some pair gives zeros with ``finite=False``.
        """
        lay = self.layout(sources)
        K = lay.cp.shape[0]
        if K == 0:
            return EvasionResult(np.zeros((self.P, 3)), dict(self._zero_sf), np.zeros(self.n),
                                 _NO_PAIRS3, _NO_PAIRS, True, 0)
        if ext is None:
            ext = (np.array([s.T_wl for s in sources], dtype=float),
                   np.array([s.v_o for s in sources], dtype=float),
                   np.array([s.omega for s in sources], dtype=float)) if sources else _NO_EXT
        link = (kin.link_poses, kin.link_v_o, kin.link_omega) if self.L else _NO_LINK
        if lay.params is not None and use_numba is not False:
            return self._compute_numba(kin, lay, link, ext)
        try:
            return self._compute_numpy(kin, lay, link, ext)
        except KssfError:  # the field rejected its input (non-finite r, v): fail safe
            return self._failed(K)

    def _failed(self, K: int) -> EvasionResult:
        """Result for non-finite pair input: zeros, ``finite=False``."""
        return EvasionResult(np.zeros((self.P, 3)), dict(self._zero_sf), np.zeros(self.n),
                             np.zeros((K, 3)), np.zeros(K), False, 0)

    def _compute_numba(self, kin, lay: _Layout, link, ext) -> EvasionResult:
        K = lay.cp.shape[0]
        dp0_pairs = np.empty((K, 3))
        csf = np.empty(K)
        dp0 = np.empty((self.P, 3))
        qdot0 = np.empty(self.n)
        cfg = self.cfg
        status, n_floored, n_sat = _kern.evasion_tick(
            self.L, link[0], link[1], link[2], ext[0], ext[1], ext[2], kin.cp_positions,
            kin.cp_velocities, kin.cp_jacobians, lay.pairs, lay.arm_index, lay.params,
            cfg.csf_floor, cfg.k_v, cfg.sf_sources == "human", dp0_pairs, csf, dp0, lay.sf,
            qdot0, cfg.gradient_guard, self._self_range)
        if status == _kern.NONFINITE_INPUT:
            return self._failed(K)
        sf = dict(zip(self.arms, lay.sf.tolist(), strict=True))
        return EvasionResult(dp0, sf, qdot0, dp0_pairs, csf, status == _kern.OK, n_floored,
                             n_sat)

    def _compute_numpy(self, kin, lay: _Layout, link, ext) -> EvasionResult:
        T_all = np.concatenate((link[0], ext[0]))
        vo_all = np.concatenate((link[1], ext[1]))
        om_all = np.concatenate((link[2], ext[2]))
        R = T_all[lay.src, :3, :3]  # (K, 3, 3) R_wl
        d_w = kin.cp_positions[lay.cp] - T_all[lay.src, :3, 3]  # r_w - p_wl
        r = np.einsum("kji,kj->ki", R, d_w)  # eq. 3
        v_w = kin.cp_velocities[lay.cp] - vo_all[lay.src] - np.cross(om_all[lay.src], d_w)
        v = np.einsum("kji,kj->ki", R, v_w) * lay.kinetic[:, None]  # eq. 4 (0: static)
        n_sat = lay.admissible(r, v)  # eq. 2
        ev = lay.bank.evaluate(lay.src, r, v)
        csf = np.asarray(ev.value, dtype=float)
        g = np.array(ev.gradient, dtype=float)
        u = r - lay.m1
        if self.cfg.gradient_guard:  # reversed kinetostatic gradient -> the static one
            rev = (lay.kinetic > 0) & (np.einsum("ki,ki->k", g, u) < 0.0)
            g[rev] = 2.0 * lay.v_adm[rev, None] * u[rev]
        off = (lay.src < self.L) & (np.einsum("ki,ki->k", u, u) > self._self_range ** 2)
        floored = csf < self.cfg.csf_floor
        n_floored = int(np.count_nonzero(floored))
        csf_used = np.maximum(csf, self.cfg.csf_floor) if n_floored else csf
        gn = np.sqrt(np.einsum("ki,ki->k", g, g))
        scale = 1.0 / (csf_used * np.maximum(gn, 1e-300))
        dp0_pairs = np.einsum("kij,kj->ki", R, g) * scale[:, None]  # eq. 11
        dp0_pairs[off] = 0.0  # link sources beyond the self-collision activation range
        dp0 = lay.scatter @ dp0_pairs  # (P, 3)
        if self.cfg.sf_sources == "human":
            dp0_sf = lay.scatter @ (dp0_pairs * lay.human[:, None])
        else:
            dp0_sf = dp0
        norms = np.sqrt(np.einsum("pi,pi->p", dp0_sf, dp0_sf))
        sf_arm = lay.arm_of_cp @ norms
        qdot0 = self.cfg.k_v * np.einsum("pij,pi->j", kin.cp_jacobians, dp0)
        finite = bool(np.isfinite(qdot0).all() and np.isfinite(sf_arm).all())
        sf = {a: float(sf_arm[i]) for i, a in enumerate(self.arms)}
        return EvasionResult(dp0, sf, qdot0, dp0_pairs, csf, finite, n_floored, n_sat)
