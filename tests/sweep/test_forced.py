"""Forced contacts (``sweep/forced.py``): a box that meets a root link in every pose its
joint allows, checked at angles off the search grid, against the simulation (every
controller ends in contact), the reach bound behind the margin, and the summary's table."""

from pathlib import Path

import coal
import numpy as np
import pinocchio as pin
import pytest

from kssf_qp.robot import RobotModel
from kssf_qp.robot.collision import make_geometry
from kssf_qp.sweep.forced import ForcedContacts
from kssf_qp.sweep.summary import FORCED, markdown, summarize

SWEEPS = Path(__file__).resolve().parents[2] / "kssf_qp" / "data" / "sweeps"


@pytest.fixture(scope="module")
def panda():
    robot = RobotModel.from_name("panda")
    q0 = np.asarray(robot.q_neutral, dtype=float)
    return robot, q0, ForcedContacts(robot, q0)


def _link1_distance(robot, q0, angle, box, M):
    """Signed coal distance of the box to Panda's link 1 (its hull) at joint-1 ``angle``,
    placed independently of ForcedContacts."""
    model, gm = robot.pin_model, robot.collision_model
    data, gd = model.createData(), pin.GeometryData(gm)
    q = q0.copy()
    q[model.joints[1].idx_q] = angle
    pin.updateGeometryPlacements(model, data, gm, gd, q)
    req, res = coal.DistanceRequest(), coal.DistanceResult()
    d = np.inf
    for i, go in enumerate(gm.geometryObjects):
        if go.parentJoint == 1:
            res.clear()
            d = min(d, coal.distance(robot.collision_hulls[i], pin.SE3(gd.oMg[i]), box, M,
                                     req, res))
    return d


def test_root_links_are_the_first_joints(panda):
    _, _, fc = panda
    assert [lk.name for lk in fc.links] == ["panda_link1"]
    baxter = RobotModel.from_name("baxter")
    names = [lk.name for lk in ForcedContacts(baxter, baxter.q_neutral).links]
    assert sorted(names) == ["left_upper_shoulder", "right_upper_shoulder"]


def test_reach_bounds_every_hull_vertex(panda):
    """The margin rests on ``reach``: no point of the link is farther from the joint's
    origin (so from its axis), at any pose."""
    _, _, fc = panda
    (link,) = fc.links
    for g, M in zip(link.geoms, link.placements[0], strict=True):
        V = np.asarray(g.points()) @ M.rotation.T + M.translation
        assert np.linalg.norm(V - link.centre, axis=1).max() <= link.reach + 1e-12
    assert link.margin == pytest.approx(link.reach * np.radians(1.0) / 2)


def test_a_box_on_the_axis_is_forced_and_one_at_the_hand_is_not(panda):
    robot, q0, fc = panda
    axis = fc.links[0].centre + np.array([0.0, 0.0, -0.15])  # inside link 1's column
    hit = fc.forced_instant((0.04, 0.04, 0.04), np.eye(3), axis + np.array([0.3, 0.0, 0.0]), axis)
    assert hit is not None and hit[0] == "panda_link1"
    kin = robot.kinematics(q0)
    hand = np.array(kin.ee_pose(robot.arms[0].name))[:3, 3]
    assert fc.forced_link((0.08, 0.08, 0.25), np.eye(3), hand + np.array([0.4, 0, 0]), hand) is None


def test_forced_draws_meet_link1_at_every_angle_off_the_grid(panda):
    """For the forced draws among the first scenarios of the shipped Panda sweep: at the
    reported instant the box overlaps link 1 at 720 random joint-1 angles (not on the
    1-degree grid the search used), each placed from scratch."""
    from kssf_qp.sweep import worker
    from kssf_qp.sweep.scenario import make_scenario
    from kssf_qp.sweep.spec import load_sweep

    robot, q0, fc = panda
    spec = load_sweep(SWEEPS / "panda_approach.yaml")
    rng = np.random.default_rng(3)
    lo, hi = robot.pin_model.lowerPositionLimit[0], robot.pin_model.upperPositionLimit[0]
    checked = 0
    for i in range(40):
        src = make_scenario(spec, i, worker.frozen_for).raw["sources"][0]
        size = np.asarray(src["size"], dtype=float)
        a, b = (src["motion"]["poses"][k] for k in (0, 1))
        R = pin.rpy.rpyToMatrix(np.asarray(a["rpy"], dtype=float))
        hit = fc.forced_instant(size, R, np.asarray(a["position"]), np.asarray(b["position"]))
        if hit is None:
            continue
        box, M = make_geometry(("box", size)), pin.SE3(R, hit[1])
        d = [_link1_distance(robot, q0, x, box, M) for x in rng.uniform(lo, hi, 720)]
        assert max(d) < 0.0, (i, max(d))
        checked += 1
    assert checked >= 3  # draws 0-39 of seed 1 hold several forced ones


def test_a_forced_draw_ends_in_contact_for_every_controller(panda):
    """The claim itself, in closed loop: the first forced draw of the shipped Panda sweep
    is a contact for none, pinv and hqp (ground truth: coal on the collision model)."""
    from kssf_qp.scenario.build import build_simulation
    from kssf_qp.sweep import worker
    from kssf_qp.sweep.scenario import make_scenario, scenario_task
    from kssf_qp.sweep.spec import load_sweep

    spec = load_sweep(SWEEPS / "panda_approach.yaml", sets=[("tick_budget_s", 100.0)])
    sc = next(s for s in (make_scenario(spec, i, worker.frozen_for) for i in range(40))
              if s.params["family.forced_link"])
    assert sc.params["family.forced_link"] == "panda_link1"
    task = scenario_task(spec, sc)
    for name in ("none", "pinv", "hqp"):
        sim = build_simulation(task, name, robot=worker.robot_for(task), **worker.GROUND_TRUTH)
        assert sim.run().metrics["min_distance_human_m"] < 0.0, name


def test_summary_counts_contacts_on_forced_and_other_draws():
    from types import SimpleNamespace

    spec = SimpleNamespace(name="toy", path="toy.yaml", seed=3, total=3, grid={},
                           controllers=["none", "hqp"], speed_bands=[0.5, 1.0])
    base = {"error": None, "min_distance_obstacle_m": None, "ee_position_error_max_m": 0.1,
            "joint_position_violations": 0, "joint_velocity_violations": 0,
            "protective_stops": 0, "nonfinite_commands": 0, "deadline_misses": 0,
            "tick_us_median": 50.0, "tick_us_p99": 80.0}
    forced = {0: "panda_link1", 1: None, 2: None}
    clear = {(0, "none"): -0.05, (0, "hqp"): -0.04, (1, "none"): -0.02, (1, "hqp"): 0.03,
             (2, "none"): -0.01, (2, "hqp"): -0.01}
    rows = [{**base, "index": i, "controller": c, "family.forced_link": forced[i],
             "min_distance_human_m": clear[i, c]} for i in range(3) for c in ("none", "hqp")]
    s = summarize(spec, rows)
    by = s["by_forced"]
    assert list(by) == list(FORCED)
    assert by[FORCED[0]]["hqp"]["contacts"] == 1 and by[FORCED[0]]["hqp"]["runs"] == 1
    assert by[FORCED[1]]["hqp"]["contacts"] == 1 and by[FORCED[1]]["none"]["contacts"] == 2
    md = markdown(s)
    assert "| contacts by whether any motion could avoid them |" in md
    assert f"| {FORCED[1]} | 2 / 2 | 1 / 2 |" in md
    assert "by_forced" not in summarize(spec, [{k: v for k, v in r.items()
                                                if k != "family.forced_link"} for r in rows])
