"""Long randomized closed loop on Baxter: hqp never exceeds a joint position or velocity
limit, with targets outside the workspace and moving sources pushing the arms around.

Real robot layer (``robots/baxter.yaml``: 14 control points, 14 link sources for
self-collision) and real ``FieldBank``; Euler integration ``q += qdot dt`` at the period.
Two runs of 20,000 ticks (80 s simulated) each: joint-space and Cartesian repulsion.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from kssf_qp.controllers.base import ControlInput, EETarget
from kssf_qp.controllers.factory import build_controller

DT = 0.004


class OscillatingBox:
    """A box source oscillating about ``center`` (3,) with amplitude ``amp`` (3,) [m]."""

    def __init__(self, name, kind, size, center, amp, freq_hz, gamma=2.75):
        from kssf_qp.field import SafetyField

        self.name, self.kind = name, kind
        self.field = SafetyField.box(np.asarray(size, float), gamma)
        self.center, self.amp = np.asarray(center, float), np.asarray(amp, float)
        self.w = 2 * np.pi * freq_hz

    def state(self, t):
        from kssf_qp.world import SourceState

        T = np.eye(4)
        T[:3, 3] = self.center + self.amp * np.sin(self.w * t)
        v = self.amp * self.w * np.cos(self.w * t)
        return SourceState(self.name, self.kind, self.field, T, v, np.zeros(3), True)


def _far_target(rng, T0):
    d = rng.normal(size=3)
    T = np.eye(4)
    T[:3, :3] = pin.exp3(rng.normal(size=3) * 2.0)
    T[:3, 3] = T0[:3, 3] + d / np.linalg.norm(d) * rng.uniform(1.5, 2.5)  # out of reach
    return T


@pytest.mark.parametrize("repulsion", ["repulsion_joint", "repulsion_cartesian"])
def test_hqp_never_exceeds_limits(baxter, repulsion):
    robot = baxter
    rng = np.random.default_rng(2024 if repulsion == "repulsion_joint" else 7)
    n_ticks = 20_000
    params = {
        "levels": [[{"type": "ee_pose"}],
                   [{"type": repulsion, **({"gain": 0.05} if "cart" in repulsion else {})},
                    {"type": "posture", "weight": 0.01}]],
        "evasion": {"k_v": 2.0},  # strong: the sources push the arms into their limits
        "relaxation": {"enabled": True, "delta": 20.0, "eps": 0.5},
        "position_margin": 0.0,
        "failsafe": {"max_tick_s": 1e6},  # a loaded CI machine must not turn into stops
    }
    ctrl = build_controller("hqp", robot, params, "test")
    sources = [
        OscillatingBox("hand_l", "human", (0.1, 0.1, 0.1), (0.7, 0.4, 0.2), (0.3, 0.3, 0.2), 0.3),
        OscillatingBox("hand_r", "human", (0.1, 0.1, 0.1), (0.7, -0.4, 0.2), (0.3, 0.3, 0.2), 0.37),
        OscillatingBox("torso", "human", (0.4, 0.5, 0.6), (1.0, 0.0, 0.2), (0.3, 0.2, 0.0), 0.11),
        OscillatingBox("table", "obstacle", (0.6, 1.0, 0.05), (0.7, 0.0, -0.2), (0, 0, 0.15), 0.05),
    ]
    q = np.asarray(robot.q_neutral, float).copy()
    qdot = np.zeros(robot.n)
    ctrl.reset(q)
    kin = robot.kinematics(q, qdot)
    T0 = {a.name: np.array(kin.ee_pose(a.name)) for a in robot.arms}
    targets = {}
    stops = 0
    at_limit = 0
    m_min = 1.0
    worst_pos = worst_vel = -np.inf
    for k in range(n_ticks):
        if k % 400 == 0:
            targets = {a: EETarget(_far_target(rng, T0[a])) for a in T0}
        t = k * DT
        kin = robot.kinematics(q, qdot)
        out = ctrl.step(ControlInput(t, kin, targets, [s.state(t) for s in sources]))
        stops += int(out.stopped)
        m_min = min(m_min, *out.m.values())
        qdot = np.asarray(out.qdot)
        worst_vel = max(worst_vel, float(np.max(np.abs(qdot) - robot.qdot_max)))
        q = q + qdot * DT
        worst_pos = max(worst_pos, float(np.max(np.maximum(robot.q_min - q, q - robot.q_max))))
        if worst_pos > 1e-12 or worst_vel > 1e-12:
            pytest.fail(f"limit exceeded at tick {k}: position by {worst_pos:.3g} rad, "
                        f"velocity by {worst_vel:.3g} rad/s; q = {q.tolist()}")
        at_limit += int(np.any(np.minimum(q - robot.q_min, robot.q_max - q) < 1e-3))
    # the run exercised what it claims: joints reached their limits, relaxation engaged,
    # and the controller was not just stopped
    assert at_limit >= 20, at_limit
    assert m_min < 1.0
    assert stops <= n_ticks // 100, (stops, ctrl.failsafe.reasons)
    print(f"{repulsion}: ticks at a limit {at_limit}, min m {m_min:.3f}, stops {stops}, "
          f"degraded lower levels {ctrl.degraded_levels}")
