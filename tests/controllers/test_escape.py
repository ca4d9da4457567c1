"""The escape planner (``safety/escape.py``): its forward kinematics against Pinocchio's,
its compiled scores against the numpy reference and against an independent brute force
(boxes moved with Pinocchio's exp3, every pair measured), its bookkeeping (no cost
without a moving source, a plan spread over ticks, commands in the joint box), its
configuration errors, and hqp with it on in closed loop."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from kssf_qp.controllers.config import EscapeConfig, HqpConfig
from kssf_qp.controllers.limits._distance_rows import SRC_COLS
from kssf_qp.controllers.safety import _escape_kernels as ek_np
from kssf_qp.controllers.safety._escape_kernels import DEPTH_M
from kssf_qp.controllers.safety.escape import CAP_M, ChainTable, EscapePlanner
from kssf_qp.errors import ConfigError
from kssf_qp.robot import _distance_kernels as dk
from kssf_qp.world.source import SourceState

from .fakes import LOAD_PROBE_HEAD


@pytest.mark.parametrize("name", ["panda", "baxter"])
def test_chain_capsules_equal_the_kinematics(name, request):
    robot = request.getfixturevalue(name)
    chain = ChainTable(robot)
    rng = np.random.default_rng(4)
    for _ in range(10):
        q = rng.uniform(robot.q_min, robot.q_max)
        E = robot.kinematics(q, np.zeros(robot.n)).capsule_endpoints
        assert np.abs(chain.capsules(q) - E).max() < 1e-12
        args = (chain.parent, chain.M, chain.kind, chain.axis, chain.qidx, chain.cap_joint,
                chain.p0, chain.p1)
        assert np.abs(ek_np.chain_capsules_np(q, *args) - E).max() < 1e-12


def _scene(robot, rng, B=2, speed=1.0):
    """Packed boxes near random capsules, moving and turning."""
    q = rng.uniform(robot.q_min, robot.q_max)
    E = robot.kinematics(q, np.zeros(robot.n)).capsule_endpoints
    S = np.zeros((B, SRC_COLS))
    for b in range(B):
        T = np.eye(4)
        T[:3, :3] = pin.exp3(rng.normal(0.0, 1.0, 3))
        T[:3, 3] = E[rng.integers(len(E))].mean(axis=0) + rng.normal(0.0, 0.25, 3)
        S[b, :16] = T.ravel()
        S[b, 16:19] = speed * rng.normal(0.0, 1.0, 3)
        S[b, 19:22] = rng.normal(0.0, 1.0, 3)
        S[b, 22:25] = rng.normal(0.0, 0.02, 3)
        S[b, 25:28] = rng.uniform(0.03, 0.12, 3)
    return q, S


def _per_instant(planner, q, v, S):
    """(NS,) per instant the min over boxes and capsules (and arm-arm pairs) of the capsule
    distances, capped: boxes moved with pin.exp3, the robot placed by the kinematics."""
    robot_kin, taus = planner._robot.kinematics, planner.taus
    per_instant = []
    for tau in taus:
        val = CAP_M
        qt = np.clip(q + v * tau, planner.lo, planner.hi)
        E = robot_kin(qt, np.zeros(len(q))).capsule_endpoints
        for b in range(len(S)):
            Twl = S[b, :16].reshape(4, 4)
            R = pin.exp3(S[b, 19:22] * tau) @ Twl[:3, :3]
            T = np.eye(4)
            T[:3, :3] = R
            T[:3, 3] = Twl[:3, 3] + S[b, 16:19] * tau + R @ S[b, 22:25]
            for c in range(len(E)):
                val = min(val, dk.capsule_box_np(E[c, 0], E[c, 1], planner.radius[c], T,
                                                 S[b, 25:28])[0])
        for a, c in planner.pairs:
            val = min(val, dk.capsule_capsule_np(E[a, 0], E[a, 1], planner.radius[a], E[c, 0],
                                                 E[c, 1], planner.radius[c])[0])
        per_instant.append(val)
    return np.array(per_instant)


def _brute_force(planner, q, v, S):
    """The score from the per-instant distances: their min, or for a touch (first at
    instant s of NS) ``max(d_s, -DEPTH_M) - (NS - s)``."""
    d, taus = _per_instant(planner, q, v, S), planner.taus
    touch = np.flatnonzero(d < 0.0)
    if len(touch) == 0:
        return float(d.min())
    s = int(touch[0])
    return max(float(d[s]), -DEPTH_M) - (len(taus) - s)


@pytest.mark.parametrize("name", ["panda", "baxter"])
def test_scores_equal_the_reference_and_a_brute_force(name, request):
    robot = request.getfixturevalue(name)
    cfg = EscapeConfig(enabled=True, horizon_s=0.6, step_s=0.1, candidates=6)
    planner = EscapePlanner(robot, cfg, robot.q_min + 0.01, robot.q_max - 0.01)
    planner._robot = robot
    rng = np.random.default_rng(7)
    c = planner.chain
    for _ in range(4):
        q, S = _scene(robot, rng)
        V = np.ascontiguousarray(planner.V)
        K = len(V)
        ref, cmp = np.zeros(K), np.zeros(K)
        for k in range(K):  # each motion alone: no pruning
            ek_np.plan_clearance_np(q, V, k, k + 1, planner.lo, planner.hi, planner.taus, S,
                                    planner.radius, planner.pairs, c.parent, c.M, c.kind,
                                    c.axis, c.qidx, c.cap_joint, c.p0, c.p1, CAP_M, -np.inf,
                                    ref)
            cmp[k] = planner.score(q, V, S, k, k + 1)[0]
        assert np.abs(ref - cmp).max() < 1e-12
        for k in (0, 2, K - 1):
            assert abs(_brute_force(planner, q, V[k], S) - cmp[k]) < 1e-9


def test_a_later_first_touch_ranks_higher_than_a_shallower_sooner_one(panda):
    """Motions predicted to touch rank by the time of their first touch: over random fast
    scenes, every motion that touches sooner scores below every one that touches later or
    not at all, including pairs where the sooner one's deepest distance is the shallower
    (which the smallest distance alone would rank the other way: a motion that is hit at
    once was preferred to one that keeps clear for most of the horizon)."""
    cfg = EscapeConfig(enabled=True, horizon_s=0.6, step_s=0.1, candidates=16)
    planner = EscapePlanner(panda, cfg, panda.q_min + 0.01, panda.q_max - 0.01)
    planner._robot = panda
    rng = np.random.default_rng(3)
    reversed_by_depth = 0
    for _ in range(6):
        q, S = _scene(panda, rng, B=2, speed=1.5)
        V = np.ascontiguousarray(planner.V)
        d = [_per_instant(planner, q, v, S) for v in V]
        first = [int(np.flatnonzero(x < 0)[0]) if np.any(x < 0) else len(x) for x in d]
        got = [planner.score(q, V, S, k, k + 1)[0] for k in range(len(V))]
        for a in range(len(V)):
            for b in range(len(V)):
                if first[a] < first[b]:
                    assert got[a] < got[b]
                    reversed_by_depth += bool(d[a].min() > d[b].min())
    assert reversed_by_depth > 0


def test_pruned_scores_keep_the_best(panda):
    """With pruning (each motion dropped once it falls to the best so far) the best motion
    and its score are those of the unpruned scores."""
    cfg = EscapeConfig(enabled=True, candidates=40)
    planner = EscapePlanner(panda, cfg, panda.q_min + 0.01, panda.q_max - 0.01)
    rng = np.random.default_rng(11)
    for _ in range(5):
        q, S = _scene(panda, rng, B=1)
        K = len(planner.V)
        full = np.array([planner.score(q, planner.V, S, k, k + 1)[0] for k in range(K)])
        v, k = planner.score(q, planner.V, S, 0, K)
        assert k == int(full.argmax()) and v == pytest.approx(full.max(), abs=1e-12)


def _state(T, v, w=(0.0, 0.0, 0.0), kind="human"):
    class _Field:  # the box's vertices (the source's field, as SourcePack reads it)
        vertices = np.array([[x, y, z] for x in (-0.04, 0.04) for y in (-0.04, 0.04)
                             for z in (-0.1, 0.1)])

    return SourceState(name="box", kind=kind, field=_Field(), T_wl=T,
                       v_o=np.asarray(v, dtype=float), omega=np.asarray(w, dtype=float),
                       kinetic=False, valid=True)


def test_planner_bookkeeping(panda):
    cfg = EscapeConfig(enabled=True, candidates=40, candidates_per_tick=14, hold_ticks=5)
    lo, hi = panda.q_min + 0.01, panda.q_max - 0.01
    planner = EscapePlanner(panda, cfg, lo, hi)
    q = np.array([0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785])
    E = planner.chain.capsules(q)
    lb, ub = -0.5 * panda.qdot_max, 0.5 * panda.qdot_max
    T = np.eye(4)
    T[:3, 3] = E[4].mean(axis=0) + np.array([0.45, 0.0, 0.0])
    # a slow source: left to the rows
    assert planner.command(q, np.zeros(7), [_state(T, [-0.05, 0, 0])], None, lb, ub) is None
    # receding fast: the held command is never predicted to be hit
    assert planner.command(q, np.zeros(7), [_state(T, [1.0, 0, 0])], None, lb, ub) is None
    assert planner.plans == 0 and planner.escape_ticks == 0
    # closing fast on the forearm: a plan over ceil(42 / 14) = 3 ticks, then a motion in
    # the box, better than holding still by the margin, sent for hold_ticks ticks
    src = [_state(T, [-1.5, 0, 0])]
    sent = [planner.command(q, np.zeros(7), src, None, lb, ub) for _ in range(3)]
    assert sent[0] is None and sent[1] is None and sent[2] is not None
    assert planner.plans == 1
    cmd = sent[2]
    assert np.all(cmd >= lb - 1e-15) and np.all(cmd <= ub + 1e-15)
    S = np.ascontiguousarray(planner.pack.pack(src))
    own = planner.score(q, np.zeros((1, 7)), S, 0, 1)[0]
    best = planner.score(q, planner._plan[None, :], S, 0, 1)[0]
    assert own < cfg.trigger_m and best >= own + cfg.margin_m
    assert planner.escape_ticks == 1
    planner.reset()
    assert planner.escape_ticks == 0 and planner.plans == 0


@pytest.mark.parametrize("entry, message", [
    ({"step_s": 2.0}, "escape.step_s: must be <= horizon_s (1), got 2"),
    ({"candidates": 0}, "escape.candidates: must be an integer >= 1, got 0"),
    ({"horizon_s": -1}, "escape.horizon_s: must be > 0"),
    # a negative trigger would compare a depth with scores that rank touches by time
    ({"trigger_m": -0.02}, "escape.trigger_m: must be >= 0"),
    ({"speed": 1}, "escape.speed: unknown key; did you mean 'seed'?"),
])
def test_config_errors(entry, message):
    with pytest.raises(ConfigError) as err:
        HqpConfig.from_config({"escape": entry}, "controllers.hqp")
    assert message in str(err.value)


def test_hqp_with_the_planner_in_closed_loop():
    """Scenario 1 of the shipped Panda approach sweep (its planner on): it sends its
    motions on some ticks (counted, as the metric), and over the whole run every command
    stays within the joint limits, finite, with no protective stop."""
    from kssf_qp.scenario.build import build_simulation
    from kssf_qp.sweep import worker
    from kssf_qp.sweep.scenario import make_scenario, scenario_task
    from kssf_qp.sweep.spec import load_sweep

    root = __import__("pathlib").Path(__file__).resolve().parents[2]
    spec = load_sweep(root / "sweeps/panda_approach.yaml", n=2,
                      sets=[("controllers.hqp.escape.enabled", True)])
    sc = make_scenario(spec, 1, worker.frozen_for)
    task = scenario_task(spec, sc)
    robot = worker.robot_for(task)
    sim = build_simulation(task, "hqp", robot=robot, ground_truth=False)
    res = sim.run()
    m, a = res.metrics, res.arrays
    assert m["escape_ticks"] == int(a["escape"].sum()) > 0
    assert m["joint_position_violations"] == 0 and m["joint_velocity_violations"] == 0
    assert m["protective_stops"] == 0 and m["nonfinite_commands"] == 0
    esc = a["escape"]
    assert np.all(np.abs(a["qdot"][esc]) <= robot.qdot_max * (1 + 1e-12))
    q_next = a["q"][esc] + a["qdot"][esc] * sim.period_s
    assert np.all(q_next >= robot.q_min - 1e-12) and np.all(q_next <= robot.q_max + 1e-12)


def test_the_planner_reads_the_distance_rows_pack_and_plans_the_same():
    """Where the distance rows pack every kind the planner predicts, the planner reads
    their pack of the tick instead of packing the sources again; the run is the same to
    the last bit as with its own pack. Where the rows take fewer kinds, it packs its own."""
    from kssf_qp.scenario.build import build_simulation
    from kssf_qp.sweep import worker
    from kssf_qp.sweep.scenario import make_scenario, scenario_task
    from kssf_qp.sweep.spec import load_sweep

    root = __import__("pathlib").Path(__file__).resolve().parents[2]
    spec = load_sweep(root / "sweeps/panda_approach.yaml", n=2)
    task = scenario_task(spec, make_scenario(spec, 1, worker.frozen_for))
    runs = {}
    for shared in (True, False):
        sim = build_simulation(task, "hqp", robot=worker.robot_for(task), ground_truth=False)
        c = sim.controller
        assert c._packed_by is not None and c._packed_by.box_kinds == c.escape.pack.kinds
        if not shared:
            c._packed_by = None
        own = c.escape.pack.pack
        calls = []
        c.escape.pack.pack = lambda *a, _own=own, _calls=calls: _calls.append(1) or _own(*a)
        runs[shared] = sim.run().arrays, len(calls)
    (a, n_shared), (b, n_own) = runs[True], runs[False]
    assert n_shared == 0 and n_own >= len(b["t"]) and a["escape"].sum() > 0  # (+ warm-up)
    for k in ("q", "qdot", "escape", "slack"):
        assert np.array_equal(a[k], b[k]), k
    humans_only = load_sweep(root / "sweeps/panda_approach.yaml", n=2, sets=[
        ("controllers.hqp.constraints.distance.sources", ["human"])])
    task = scenario_task(humans_only, make_scenario(humans_only, 1, worker.frozen_for))
    sim = build_simulation(task, "hqp", robot=worker.robot_for(task), ground_truth=False)
    assert sim.controller._packed_by is None  # the obstacle is the planner's too


_LOAD_PROBE = LOAD_PROBE_HEAD + r"""
from kssf_qp.scenario.build import build_simulation
from kssf_qp.sweep import worker
from kssf_qp.sweep.scenario import make_scenario, scenario_task
from kssf_qp.sweep.spec import load_sweep

spec = load_sweep(sys.argv[1], n=2, sets=[("controllers.hqp.escape.enabled", True)])
task = scenario_task(spec, make_scenario(spec, 1, worker.frozen_for))
sim = build_simulation(task, "hqp", robot=worker.robot_for(task), ground_truth=False)
late, _, outs = run_loop(sim.controller, sim.robot, sim.sources,
                         np.array(sim.q0, dtype=float), int(sys.argv[2]), pass_q=True)
print(json.dumps({"late": late, "escapes": sum(int(o.escape) for o in outs)}))
"""


def test_no_planner_kernel_is_first_loaded_inside_the_loop():
    """hqp with the planner, in a loop of its own (no simulator warm-up), with the
    kinematics' read-only q: every compiled kernel it uses is loaded by the end of its
    first tick, although the first plan comes hundreds of ticks later (the planner loads
    its kernel when it is built, and scores writable copies, one numba type)."""
    import json
    import pathlib
    import subprocess
    import sys

    sweep = pathlib.Path(__file__).resolve().parents[2] / "sweeps/panda_approach.yaml"
    out = subprocess.run([sys.executable, "-c", _LOAD_PROBE, str(sweep), "700"],
                         capture_output=True, text=True, timeout=600, check=True)
    got = json.loads(out.stdout.strip().splitlines()[-1])
    assert got["escapes"] > 0
    assert got["late"] == {}


def _box_at_the_forearm(panda, cfg):
    """A planner whose rows' horizon is 0.05 s, and a box 0.45 m from the forearm closing
    at 1.5 m/s: (planner, q, sources, lb, ub)."""
    planner = EscapePlanner(panda, cfg, panda.q_min + 0.01, panda.q_max - 0.01, react_s=0.05)
    q = np.array([0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785])
    T = np.eye(4)
    T[:3, 3] = planner.chain.capsules(q)[4].mean(axis=0) + np.array([0.45, 0.0, 0.0])
    return planner, q, [_state(T, [-1.5, 0, 0])], -panda.qdot_max, panda.qdot_max


def test_a_plan_starts_only_where_the_rows_cannot_cope(panda):
    """With the rows' horizon short (0.05 s), a box predicted to hit the held command
    only later starts no plan while the rows hold, and starts one when they need slack."""
    cfg = EscapeConfig(enabled=True, candidates=20, candidates_per_tick=22)
    planner, q, src, lb, ub = _box_at_the_forearm(panda, cfg)
    for _ in range(3):
        assert planner.command(q, np.zeros(7), src, None, lb, ub, rows_soft=False) is None
    assert planner.plans == 0
    assert planner.command(q, np.zeros(7), src, None, lb, ub, rows_soft=True) is not None
    assert planner.plans == 1


def test_the_gate_also_decides_every_renewal(panda):
    """One tick on which the rows need slack starts a takeover; on later ticks that the
    gate refuses (rows holding, contact not sooner than the rows' horizon), the next plan's
    decision ends it and none is renewed (it once renewed itself for 200 ticks)."""
    cfg = EscapeConfig(enabled=True, candidates=20, candidates_per_tick=22, hold_ticks=5)
    planner, q, src, lb, ub = _box_at_the_forearm(panda, cfg)
    sent = [planner.command(q, np.zeros(7), src, None, lb, ub, rows_soft=True) is not None]
    sent += [planner.command(q, np.zeros(7), src, None, lb, ub, rows_soft=False) is not None
             for _ in range(40)]
    assert sent[0] and not any(sent[cfg.hold_ticks:])


def test_chain_takes_an_unaligned_axis_as_pinocchio_does():
    """Joints about and along non-unit axes (pinocchio keeps them as given): the compiled
    and the numpy forward kinematics both equal pinocchio's (the numpy reference once
    used a formula that holds for unit axes only)."""
    from types import SimpleNamespace

    model = pin.Model()
    axis = np.array([0.0, 1.0, 1.0])
    j1 = model.addJoint(0, pin.JointModelRevoluteUnaligned(axis), pin.SE3.Identity(), "j1")
    j2 = model.addJoint(j1, pin.JointModelPrismaticUnaligned(np.array([2.0, 0.0, 0.0])),
                        pin.SE3(np.eye(3), np.array([0.0, 0.0, 0.3])), "j2")
    caps = SimpleNamespace(joint_id=np.array([j1, j2]), p0_l=np.zeros((2, 3)),
                           p1_l=np.array([[0.1, 0.2, 0.0], [0.0, 0.1, 0.2]]))
    chain = ChainTable(SimpleNamespace(pin_model=model, capsules=caps))
    data = model.createData()
    q = np.array([0.7, 0.25])
    pin.forwardKinematics(model, data, q)
    want = np.array([[data.oMi[int(j)].act(p) for p in (caps.p0_l[c], caps.p1_l[c])]
                     for c, j in enumerate(caps.joint_id)])
    args = (chain.parent, chain.M, chain.kind, chain.axis, chain.qidx, chain.cap_joint,
            chain.p0, chain.p1)
    assert np.abs(chain.capsules(q) - want).max() < 1e-12
    assert np.abs(ek_np.chain_capsules_np(q, *args) - want).max() < 1e-12
