"""The human task files of experiments #3 and #4: plausible scripts, thresholds that bite.

No closed loop here (the 13-25 s runs belong to `kssf-qp compare`); these check, on the
frozen robot and from the task files alone, what the files' comments claim.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from kssf_qp.controllers.config import EvasionConfig, PinvConfig
from kssf_qp.controllers.safety.evasion import Evasion
from kssf_qp.scenario.build import build_robot, build_sources, initial_q
from kssf_qp.scenario.task import load_task
from kssf_qp.world.human.skeleton import KEYPOINT_INDEX

TASKS = Path(__file__).resolve().parents[2] / "tasks"
EXP3 = TASKS / "exp3_human_coexistence.yaml"
EXP4 = TASKS / "exp4_task_relaxation.yaml"
BONES = [(f"{a}_{s}", f"{b}_{s}", part) for s in ("left", "right") for a, b, part in
         (("shoulder", "elbow", f"upper_arm_{s}"), ("elbow", "wrist", f"forearm_{s}"),
          ("wrist", "hand", f"hand_{s}"))]


@pytest.mark.parametrize("path", [EXP3, EXP4], ids=["exp3", "exp4"])
def test_scripted_arms_keep_their_bone_lengths_at_every_waypoint(path):
    """At each scripted waypoint time the arm bones are as long as the body's boxes."""
    spec = load_task(path)
    _, humans = build_sources(spec)
    (human,) = humans
    times = sorted({float(w["t"]) for seq in spec.sources[0]["motion"]["keypoints"].values()
                    for w in seq})
    for t in times:
        kp = human.true_keypoints(t)
        for a, b, part in BONES:
            length = np.linalg.norm(kp[KEYPOINT_INDEX[b]] - kp[KEYPOINT_INDEX[a]])
            expect = human.body.size(part)[2]
            assert abs(length - expect) < 0.01, (path.name, t, a, b, length, expect)


def _frozen_sf(path, times):
    spec = load_task(path)
    robot = build_robot(spec)
    sources, _ = build_sources(spec)
    kin = robot.kinematics(initial_q(spec, robot), np.zeros(robot.n))
    ev = Evasion(robot, EvasionConfig(sf_sources="human"))
    return spec, [ev.compute(kin, [s.state(t) for s in sources]).sf for t in times]


def test_exp4_relaxes_the_left_arm_only_during_the_intrusion():
    """Frozen robot: SF(left) below Delta_2 before/after, above Delta_1 during (figs. 9-10)."""
    rest, intrusion = (0.5, 1.5, 9.0, 12.0), (4.5, 5.0, 5.5)
    spec, sfs = _frozen_sf(EXP4, rest + intrusion)
    rc = PinvConfig.from_config(spec.controllers["pinv"], "controllers.pinv").relaxation
    assert rc.enabled
    d2, d1 = (1 - rc.eps) * rc.delta, (1 + rc.eps) * rc.delta
    for t, sf in zip(rest + intrusion, sfs, strict=True):
        if t in rest:
            assert sf["left"] < d2, (t, sf, d2)
        else:
            assert sf["left"] > d1, (t, sf, d1)
        assert sf["right"] < d2, (t, sf, d2)  # the right arm keeps its task


def test_exp3_keeps_the_task_and_the_human_field_static():
    spec = load_task(EXP3)
    for name in ("pinv", "hqp"):
        assert spec.controllers[name]["relaxation"] == {"enabled": False}
    sources, _ = build_sources(spec)
    assert sources and all(s.kind == "human" and not s.state(1.0).kinetic for s in sources)


@pytest.mark.parametrize("controller", ["pinv", "hqp"])
def test_exp4_closed_loop_relaxes_gives_way_locally_and_recovers(controller):
    """Fig. 19: m(left) < 1 during the intrusion, 1 after; the EE gives way but does not
    run off (< 0.5 m; with recovery disabled, which does not have the defect, pinv and hqp
    give way by 0.35 m with m down to 0.15) and is back on target (ruckig recovery) at the
    end; the right arm keeps its task."""
    from kssf_qp.scenario.build import build_simulation

    res = build_simulation(EXP4, controller, duration_s=11.0).run()
    a, t = res.arrays, res.arrays["t"]
    m_left, err = a["m"][:, 0], a["ee_pos_err"]
    during, after = (t > 3.5) & (t < 6.5), t > 9.0
    assert m_left[during].min() < 0.9, m_left[during].min()
    assert np.all(m_left[after] == 1.0), m_left[after].min()
    assert err[:, 0].max() < 0.5, (err[:, 0].max(), t[np.argmax(err[:, 0])])
    assert err[-1, 0] < 2e-3, err[-1, 0]
    assert err[:, 1].max() < 1e-3, err[:, 1].max()
