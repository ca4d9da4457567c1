"""Forced contacts (``sweep/forced.py``): a box that meets a link of the first two joints
in every pose they can reach by then, checked at postures off the search grid, against
faster joints (then the draw is avoidable), against the simulation (every controller ends
in contact), the reach bounds behind the margin, and the summary's table."""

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


def _link_distance(robot, q, group, box, M):
    """Signed coal distance of the box to the group's links (those of its joints) at
    posture ``q``, placed from scratch by Pinocchio (independently of ForcedContacts'
    grids)."""
    model, gm = robot.pin_model, robot.collision_model
    data, gd = model.createData(), pin.GeometryData(gm)
    pin.updateGeometryPlacements(model, data, gm, gd, q)
    joints = [j for j in range(1, model.njoints) if model.joints[j].idx_q in group.qidx]
    req, res = coal.DistanceRequest(), coal.DistanceResult()
    d = np.inf
    for i, go in enumerate(gm.geometryObjects):
        if go.parentJoint not in joints:
            continue
        g = robot.collision_hulls[i]  # the ground truth's rule: convex meshes as hulls,
        if g is None and not isinstance(go.geometry, coal.BVHModelBase):  # primitives
            g = go.geometry
        if g is not None:
            res.clear()
            d = min(d, coal.distance(g, pin.SE3(gd.oMg[i]), box, M, req, res))
    return d


def _motion(src):
    """(size, R, start, end, t_start, t_end, accel_fraction) of a sweep box's way in."""
    a, b = (src["motion"]["poses"][k] for k in (0, 1))
    t0, t1 = src["motion"]["times"][:2]
    R = pin.rpy.rpyToMatrix(np.asarray(a["rpy"], dtype=float))
    return (np.asarray(src["size"], dtype=float), R, np.asarray(a["position"]),
            np.asarray(b["position"]), t0, t1, src["motion"]["accel_fraction"])


def test_groups_are_the_links_of_the_first_two_joints(panda):
    _, _, fc = panda
    assert [(g.name, g.qidx) for g in fc.groups] == [("panda_link1", [0]),
                                                     ("panda_link1+panda_link2", [0, 1])]
    baxter = RobotModel.from_name("baxter")
    names = sorted(g.name for g in ForcedContacts(baxter, baxter.q_neutral).groups)
    assert names == ["left_upper_shoulder", "left_upper_shoulder+left_lower_shoulder",
                     "right_upper_shoulder", "right_upper_shoulder+right_lower_shoulder"]


@pytest.mark.parametrize("name", ["panda", "baxter"])
def test_reach_bounds_every_hull_vertex_at_random_poses(name, panda):
    """The margin rests on the reach bounds: at random postures no hull vertex of a group's
    link is farther than ``reach`` from the first joint's origin, nor (two joints) than
    ``r_last`` from the second joint's origin."""
    robot = panda[0] if name == "panda" else RobotModel.from_name("baxter")
    fc = panda[2] if name == "panda" else ForcedContacts(robot, robot.q_neutral)
    model, gm = robot.pin_model, robot.collision_model
    data, gd = model.createData(), pin.GeometryData(gm)
    rng = np.random.default_rng(5)
    for g in fc.groups:
        joints = [j for j in range(1, model.njoints) if model.joints[j].idx_q in g.qidx]
        r_last = g.radii[-1]
        for _ in range(20):
            q = robot.random_q(rng)
            pin.forwardKinematics(model, data, q)
            pin.updateGeometryPlacements(model, data, gm, gd, q)
            for i, go in enumerate(gm.geometryObjects):
                if go.parentJoint not in joints or robot.collision_hulls[i] is None:
                    continue
                Mg = gd.oMg[i]
                V = np.asarray(robot.collision_hulls[i].points()) @ Mg.rotation.T + Mg.translation
                assert np.linalg.norm(V - g.centre, axis=1).max() <= g.reach + 1e-9, g.name
                if go.parentJoint == joints[-1]:
                    o2 = data.oMi[joints[-1]].translation
                    assert np.linalg.norm(V - o2, axis=1).max() <= r_last + 1e-9, g.name
        assert len(g.radii) == len(joints)
        assert g.margin == pytest.approx(sum(g.radii) * np.radians(1.0) / 2)


def test_a_box_on_the_axis_is_forced_and_one_at_the_hand_is_not(panda):
    robot, q0, fc = panda
    axis = fc.groups[0].centre + np.array([0.0, 0.0, -0.15])  # inside link 1's column
    hit = fc.forced_instant((0.04, 0.04, 0.04), np.eye(3), axis + np.array([0.3, 0.0, 0.0]),
                            axis, 0.2, 1.2, 0.25)
    assert hit is not None and hit[0] == "panda_link1"
    kin = robot.kinematics(q0)
    hand = np.array(kin.ee_pose(robot.arms[0].name))[:3, 3]
    assert fc.forced_link((0.08, 0.08, 0.25), np.eye(3), hand + np.array([0.4, 0, 0]), hand,
                          0.2, 1.2, 0.25) is None


#: draws of the shipped Panda sweep: 0-39 (several forced at any speed), two forced only
#: because the joints cannot turn far enough in time (link 1; links 1-2), and one where
#: neither link alone blocks every pose but one of the two always does (60)
DRAWS = [*range(40), 60, 123, 151]


def test_forced_draws_meet_the_link_at_every_reachable_pose_off_the_grid(panda):
    """For the forced draws among :data:`DRAWS`: at the reported instant the box overlaps
    the link at 400 random postures whose joints lie within what their speed and position
    limits allow by then (uniform, not on the search grid), each placed from scratch."""
    from kssf_qp.sweep import worker
    from kssf_qp.sweep.scenario import make_scenario
    from kssf_qp.sweep.spec import load_sweep

    robot, q0, fc = panda
    model = robot.pin_model
    spec = load_sweep(SWEEPS / "panda_approach.yaml")
    rng = np.random.default_rng(3)
    by_name = {g.name: g for g in fc.groups}
    checked = set()
    for i in DRAWS:
        m = _motion(make_scenario(spec, i, worker.frozen_for).raw["sources"][0])
        hit = fc.forced_instant(*m)
        if hit is None:
            continue
        name, t, p = hit
        group = by_name[name]
        box, M = make_geometry(("box", m[0])), pin.SE3(m[1], p)
        for _ in range(400):
            q = q0.copy()
            for qi in group.qidx:
                v = robot.qdot_max[qi] * t
                lo = max(model.lowerPositionLimit[qi], q0[qi] - v)
                hi = min(model.upperPositionLimit[qi], q0[qi] + v)
                q[qi] = rng.uniform(lo, hi)
            assert _link_distance(robot, q, group, box, M) < 0.0, (i, name, q.tolist())
        checked.add((i, name))
    assert len(checked) >= 5
    assert {(60, "panda_link1+panda_link2"), (123, "panda_link1"),
            (151, "panda_link1+panda_link2")} <= checked


def test_speed_limits_make_a_draw_forced(panda):
    """Draws 123, 282 and 316 are forced by link 1 alone only because joint 1 cannot turn
    far in time: with speed limits a thousand times larger link 1 is avoidable (the draws
    are still forced by links 1-2 together, whatever the speed)."""
    from types import SimpleNamespace

    from kssf_qp.sweep import worker
    from kssf_qp.sweep.scenario import make_scenario
    from kssf_qp.sweep.spec import load_sweep

    robot, q0, fc = panda
    fast = SimpleNamespace(pin_model=robot.pin_model, collision_model=robot.collision_model,
                           collision_hulls=robot.collision_hulls,
                           qdot_max=1e3 * np.asarray(robot.qdot_max))
    fc_fast = ForcedContacts(fast, q0)
    spec = load_sweep(SWEEPS / "panda_approach.yaml")
    for i in (123, 282, 316):
        m = _motion(make_scenario(spec, i, worker.frozen_for).raw["sources"][0])
        assert fc.forced_link(*m) == "panda_link1"
        assert fc_fast.forced_link(*m) == "panda_link1+panda_link2"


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


def test_a_forced_reach_meets_the_shoulder_at_every_reachable_pose():
    """The reach family's check (the person's eight boxes on their way in): draw 21 of the
    shipped Baxter reach sweep is forced. At the reported instant the simulation's own
    ground-truth boxes (the human source built from the scenario's task) overlap the link
    at 200 random postures within what the joints can reach by then."""
    from kssf_qp.scenario.build import build_sources
    from kssf_qp.sweep import worker
    from kssf_qp.sweep.families.reach import ReachFamily
    from kssf_qp.sweep.scenario import make_scenario, scenario_task
    from kssf_qp.sweep.spec import load_sweep

    spec = load_sweep(SWEEPS / "baxter_reach.yaml")
    sc = make_scenario(spec, 21, worker.frozen_for)
    name = sc.params["family.forced_link"]
    assert name in ("left_upper_shoulder", "right_upper_shoulder")
    task = scenario_task(spec, sc)
    robot = worker.robot_for(task)
    frozen = worker.frozen_for(task)
    seen = {}
    real = frozen._forced.forced_on

    def spy(sizes, poses_at, t0, t1, v):  # the instant the family's check reports
        hit = real(sizes, poses_at, t0, t1, v)
        seen["hit"] = hit
        return hit

    frozen._forced.forced_on = spy
    try:
        again = make_scenario(spec, 21, worker.frozen_for)
    finally:
        del frozen._forced.forced_on
    assert isinstance(spec.family, ReachFamily) and again.params == sc.params
    link, t, _ = seen["hit"]
    assert link == name
    (human,) = [s for part in build_sources(task) for s in part if hasattr(s, "true_boxes")]
    boxes = [(make_geometry(("box", np.asarray(b.size, float))), pin.SE3(b.T_wl[:3, :3],
                                                                          b.T_wl[:3, 3]))
             for b in human.true_boxes(t)]  # fmt: skip
    group = next(g for g in frozen._forced.groups if g.name == name)
    q0 = frozen._forced.q0
    model = robot.pin_model
    rng = np.random.default_rng(4)
    for _ in range(200):
        q = q0.copy()
        for qi in group.qidx:
            v = robot.qdot_max[qi] * t
            q[qi] = rng.uniform(max(model.lowerPositionLimit[qi], q0[qi] - v),
                                min(model.upperPositionLimit[qi], q0[qi] + v))
        d = min(_link_distance(robot, q, group, box, M) for box, M in boxes)
        assert d < 0.0, q.tolist()


def test_two_links_together_block_what_neither_blocks_alone(panda):
    """Draw 60: at the reported instant some reachable posture clears link 1 and some
    clears link 2, yet at every reachable posture one of them overlaps the box."""
    from types import SimpleNamespace

    from kssf_qp.sweep import worker
    from kssf_qp.sweep.scenario import make_scenario
    from kssf_qp.sweep.spec import load_sweep

    robot, q0, fc = panda
    model = robot.pin_model
    spec = load_sweep(SWEEPS / "panda_approach.yaml")
    m = _motion(make_scenario(spec, 60, worker.frozen_for).raw["sources"][0])
    name, t, p = fc.forced_instant(*m)
    assert name == "panda_link1+panda_link2"
    box, M = make_geometry(("box", m[0])), pin.SE3(m[1], p)
    link1, link2 = SimpleNamespace(qidx=[0]), SimpleNamespace(qidx=[1])  # one link each
    rng = np.random.default_rng(8)
    free1 = free2 = False
    for _ in range(400):
        q = q0.copy()
        for qi in (0, 1):
            v = robot.qdot_max[qi] * t
            q[qi] = rng.uniform(max(model.lowerPositionLimit[qi], q0[qi] - v),
                                min(model.upperPositionLimit[qi], q0[qi] + v))
        d1 = _link_distance(robot, q, link1, box, M)
        d2 = _link_distance(robot, q, link2, box, M)
        assert min(d1, d2) < 0.0, q.tolist()
        free1, free2 = free1 or d1 >= 0.0, free2 or d2 >= 0.0
    assert free1 and free2
