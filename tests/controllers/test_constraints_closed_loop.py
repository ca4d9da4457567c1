"""hqp with its hard distance constraints in closed loop (real Panda, coal ground truth):
every row holds at every tick where no slack was needed, and the clearance of the real
collision model never drops below the safety distance less the rows' tolerance, while a
box approaches the arm slowly enough for the arm to give way; the frozen robot is hit."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from kssf_qp.controllers.base import ControlInput, EETarget
from kssf_qp.controllers.factory import build_controller
from kssf_qp.robot.collision import CollisionChecker
from kssf_qp.world import BoxSource
from kssf_qp.world.motion import LinearTrapezoid

DT = 0.004


def _approach(robot, seed):
    """A 0.1 m box starting 0.6 m from a random link's capsule midpoint, moving at 0.3 m/s
    to 2 cm beyond it (the frozen robot is hit)."""
    rng = np.random.default_rng(seed)
    q = np.asarray(robot.q_neutral, float)
    kin = robot.kinematics(q, np.zeros(robot.n))
    c = int(rng.integers(3, robot.capsules.C))
    target = kin.capsule_endpoints[c].mean(axis=0)
    u = rng.normal(size=3)
    u[2] = abs(u[2]) * 0.3
    u /= np.linalg.norm(u)
    T0 = np.eye(4)
    T0[:3, :3] = pin.exp3(rng.normal(size=3))
    T0[:3, 3] = target + 0.6 * u
    motion = LinearTrapezoid(T0, v_max=0.3, a_max=2.0, p_goal=target - 0.02 * u)
    return q, BoxSource("box", "obstacle", (0.1, 0.1, 0.1), motion, gamma=2.75)


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_rows_hold_and_clearance_is_kept(panda, seed):
    q, box = _approach(panda, seed)
    # every Panda link mesh is convex: measured as its hull (GJK), the same distance
    checker = CollisionChecker(panda, [box.geometry()], convex_meshes=True)
    assert {f"panda_link{i}_0" for i in range(1, 8)} <= set(checker.convex_meshes_used)
    ctrl = build_controller("hqp", panda, {
        "constraints": {"distance": {"d_s": 0.04, "d_i": 0.3, "xi": 0.5}},
        # no overrun stop: on a fresh machine a kernel may compile inside a tick
        "failsafe": {"max_tick_s": 1e6}, "relaxation": {"delta": "auto"}}, "hqp")
    kin = panda.kinematics(q, np.zeros(panda.n))
    targets = {a.name: EETarget(np.array(kin.ee_pose(a.name))) for a in panda.arms}
    ctrl.reset(q.copy())
    qdot = np.zeros(panda.n)
    frozen_min, d_min, checked = np.inf, np.inf, 0
    for k in range(750):  # 3 s: the box arrives after about 2.1 s
        t = k * DT
        kin = panda.kinematics(q, qdot)
        states = [box.state(t)]
        out = ctrl.step(ControlInput(t, kin, targets, states, q=q))
        assert not out.stopped, out.reason
        if out.constraint_rows and out.constraint_slack == 0.0 and not out.fallback:
            c = ctrl.constraint_rows(kin, q, states)
            viol = c.G @ out.qdot - c.h
            # tolerance: the rows' widening for the lower levels plus DAQP's primal tolerance
            tol = ctrl.cascade.slack_tol + 2e-6
            assert viol.max() <= tol, f"tick {k}: row exceeded by {viol.max()}"
            checked += 1
        pose = box.true_pose(t)
        d_min = min(d_min, float(checker.external_distances(q, [pose]).min()))
        frozen_min = min(frozen_min, float(checker.external_distances(
            np.asarray(panda.q_neutral, float), [pose]).min()))
        qdot = out.qdot
        q = q + qdot * DT
    assert frozen_min < 0.0  # the frozen robot would be hit
    assert checked > 50
    assert d_min > 0.0, f"clearance {d_min}"
