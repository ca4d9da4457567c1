"""The scenario families draw only encounters that hit the frozen robot (coal), and every
scenario follows from (seed, index) alone."""

import numpy as np
import pytest

from kssf_qp.robot.collision import CollisionChecker
from kssf_qp.scenario.build import build_simulation, initial_q
from kssf_qp.scenario.task import load_task
from kssf_qp.sim.ground_truth import true_pose
from kssf_qp.sweep import worker
from kssf_qp.sweep.families import family_from_config
from kssf_qp.sweep.families.box_path import check_box_path
from kssf_qp.world import sources_from_config

from .helpers import ROOT

TASKS = {"panda": ROOT / "tasks" / "panda_moving_obstacle.yaml",
         "baxter": ROOT / "tasks" / "exp4_task_relaxation.yaml"}
FAMILIES = {"approach": {"type": "approach"}, "obstacle": {"type": "obstacle"},
            "reach": {"type": "reach"}}
FLOOR = {"panda": -0.8, "baxter": None}     # the Panda stands on a 0.8 m table


@pytest.fixture(scope="module")
def frozen():
    out = {}
    for name, path in TASKS.items():
        task = load_task(path)
        robot = worker.robot_for(task)
        out[name] = (task, robot, worker.frozen_for(task), initial_q(task, robot))
    return out


def _min_distance_over_time(robot, q0, sources_cfg, duration):
    """Independent check: the project's ground truth (CollisionChecker on the URDF
    collision model) against the sources built by the world layer, every 10 ms."""
    sources, _ = sources_from_config(sources_cfg, "sources", 2.75)
    checker = CollisionChecker(robot, [s.geometry() for s in sources])
    best = np.inf
    for t in np.arange(0.0, duration, 0.01):
        best = min(best, float(checker.external_distances(q0, [true_pose(s, t) for s in
                                                               sources]).min()))
    return best


@pytest.mark.parametrize("robot_name", ["panda", "baxter"])
@pytest.mark.parametrize("family", ["approach", "obstacle", "reach"])
def test_every_draw_hits_the_frozen_robot(frozen, robot_name, family):
    _task, robot, fz, q0 = frozen[robot_name]
    cfg = dict(FAMILIES[family])
    if family == "reach" and FLOOR[robot_name] is not None:
        cfg["floor_z"] = FLOOR[robot_name]
    fam = family_from_config(cfg, "family")
    rejected = 0
    for k in range(6):
        draw = fam.draw(np.random.default_rng([11, k]), fz)
        rejected += draw.params["family.rejected"]
        assert draw.params["family.link"] in fz.links
        d = _min_distance_over_time(robot, q0, draw.sources, draw.duration_s)
        assert d < 0, f"{robot_name} {family} draw {k} misses the frozen robot (d = {d:.4f})"
        # at t = 0 the source is clear of the whole robot, base included
        sources, _ = sources_from_config(draw.sources, "sources", 2.75)
        full = CollisionChecker(robot, [s.geometry() for s in sources], include_base=True)
        assert full.external_distances(q0, [true_pose(s, 0.0) for s in sources]).min() > 0
    assert rejected >= 0


def test_rejections_are_the_checks(frozen):
    _task, _robot, fz, _q0 = frozen["panda"]
    size, R = np.array([0.08, 0.08, 0.25]), np.eye(3)
    kw = {"samples": 24, "clearance": 0.05, "floor_z": -1.0}
    far = np.array([2.0, 2.0, 1.0])
    assert check_box_path(fz, size, R, far, far + np.array([0.0, 0.5, 0.0]), **kw) == "misses"
    # through Panda's base (link0 at the origin), then on to the arm's top
    assert check_box_path(fz, size, R, np.array([0.6, 0.0, 0.05]),
                          np.array([-0.6, 0.0, 0.05]), **kw) == "through_base"
    assert check_box_path(fz, size, R, np.array([0.0, 0.0, 0.4]), far, **kw) == \
        "start_in_contact"
    assert check_box_path(fz, size, R, np.array([0.5, 0.0, 0.1]), np.array([0.5, 0.0, -0.3]),
                          **{**kw, "floor_z": 0.0}) == "below_floor"


@pytest.mark.parametrize("family", ["approach", "obstacle"])
def test_the_frozen_controller_is_hit_in_simulation(frozen, family, tmp_path):
    """The 'none' controller holds the pose, so the robot stays frozen: the simulated
    ground truth must report a contact."""
    task, robot, fz, _q0 = frozen["panda"]
    fam = family_from_config(FAMILIES[family], "family")
    draw = fam.draw(np.random.default_rng([3, 0]), fz)
    raw = {**task.raw, "sources": draw.sources, "duration_s": draw.duration_s}
    from kssf_qp.scenario.task import parse_task

    spec = parse_task(raw, task.path)
    m = build_simulation(spec, "none", robot=robot, **worker.GROUND_TRUTH).run().metrics
    d = m["min_distance_human_m"] if family == "approach" else m["min_distance_obstacle_m"]
    assert d is not None and d < 0


def test_scenarios_follow_from_seed_and_index(tiny_sweep):
    from kssf_qp.sweep.scenario import make_scenario

    a = [make_scenario(tiny_sweep, i, worker.frozen_for) for i in (0, 1, 2)]
    b = [make_scenario(tiny_sweep, i, worker.frozen_for) for i in (2, 0, 1)]   # any order
    assert [s.raw for s in a] == [b[1].raw, b[2].raw, b[0].raw]
    assert a[0].raw != a[1].raw
    k_v = [s.raw["controllers"]["hqp"]["evasion"]["k_v"] for s in a]
    assert all(0.03 <= k <= 0.08 for k in k_v) and len(set(k_v)) == 3
    assert all(s.params["controllers.hqp.evasion.k_v"] == k for s, k in zip(a, k_v,
                                                                           strict=True))
