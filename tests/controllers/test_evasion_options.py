"""The evasion's two options (``evasion.py``): the reversed-gradient guard at the numbers
of the finding (a forearm box approaching at 2.5 m/s, 0.8 m away: CSF > 0, eq. 2 holds,
yet the kinetostatic gradient points toward the source), and the self-collision
activation range; both on the compiled and the numpy path."""

from __future__ import annotations

import numpy as np
import pytest

from kssf_qp.controllers.config import EvasionConfig
from kssf_qp.controllers.safety.evasion import Evasion, _kern
from kssf_qp.field import SafetyField

from .fakes import SourceState, baxter

FOREARM = (0.08, 0.08, 0.30)


def test_reversal_exists_where_eq2_holds():
    f = SafetyField.box(FOREARM, 2.75)
    r, v = np.array([0.8, 0.0, 0.0]), np.array([-2.5, 0.0, 0.0])  # source approaches
    assert f.gamma_lower_bound(r, v) <= 2.75  # eq. 2 holds
    assert f.value(r, v) > 0.4
    assert f.gradient(r, v)[0] < -0.4  # points toward the source


def _one_pair(guard: bool, use_numba: bool):
    """Baxter (link sources off), one forearm box 0.8 m ahead of control point 0, moving
    toward it at 2.5 m/s; the evasive displacement of that control point."""
    robot = baxter(lambda name: SafetyField.box((0.08, 0.08, 0.25), 2.0))
    robot.self_collision = {a: [] for a in robot.self_collision}
    q = robot.q_neutral
    kin = robot.kinematics(q, np.zeros(robot.n))
    p = kin.cp_positions[0]
    T = np.eye(4)
    T[:3, 3] = p + np.array([0.8, 0.0, 0.0])
    src = SourceState("arm", "human", SafetyField.box(FOREARM, 2.75), T,
                      np.array([-2.5, 0.0, 0.0]), np.zeros(3), True)
    ev = Evasion(robot, EvasionConfig(k_v=0.1, gradient_guard=guard))
    res = ev.compute(kin, [src], use_numba=use_numba)
    return res.dp0[0]


@pytest.mark.parametrize("use_numba", [True, False] if _kern is not None else [False])
def test_gradient_guard_turns_the_reversed_displacement_away(use_numba):
    off = _one_pair(False, use_numba)
    on = _one_pair(True, use_numba)
    # the source sits at +x of the control point
    assert off[0] > 0.0  # the paper's eq. 11: toward the approaching forearm
    assert on[0] < 0.0  # guarded: away from it, along the static gradient
    assert np.allclose(on[1:], 0.0, atol=1e-9)


@pytest.mark.parametrize("use_numba", [True, False] if _kern is not None else [False])
def test_self_range_drops_far_link_sources_only(use_numba):
    """With ``self_range_m`` the link-source pairs farther than the range contribute no
    displacement; nearer ones are unchanged; without it every pair counts."""
    robot = baxter(lambda name: SafetyField.box((0.08, 0.08, 0.25), 2.0))
    rng = np.random.default_rng(5)
    q = robot.q_neutral + rng.uniform(-0.3, 0.3, robot.n)
    kin = robot.kinematics(q, np.zeros(robot.n))
    full = Evasion(robot, EvasionConfig()).compute(kin, [], use_numba=use_numba)
    # a range between the nearest and the farthest control point - link source distance
    d = np.linalg.norm(kin.cp_positions[:, None, :] - kin.link_poses[None, :, :3, 3], axis=2)
    rng_m = float(np.median(d))
    ranged = Evasion(robot, EvasionConfig(self_range_m=rng_m)).compute(kin, [],
                                                                        use_numba=use_numba)
    gone = np.all(ranged.dp0_pairs == 0.0, axis=1)
    kept = ~gone
    assert gone.any() and kept.any()
    assert np.allclose(ranged.dp0_pairs[kept], full.dp0_pairs[kept])
    assert np.linalg.norm(ranged.dp0) < np.linalg.norm(full.dp0)
