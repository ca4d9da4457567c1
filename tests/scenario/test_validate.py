"""``kssf-qp validate`` checks every controller block and diagnoses the scene at t = 0."""

from pathlib import Path

import numpy as np
import pytest
import trimesh
import yaml

from kssf_qp.cli.main import main
from kssf_qp.errors import ConfigError
from kssf_qp.scenario import build_simulation, load_task
from kssf_qp.scenario.diagnose import diagnose

ROOT = Path(__file__).resolve().parents[2]


def _task(tmp_path: Path, **over) -> Path:
    doc = {"robot": "panda", "duration_s": 1.0, "targets": {"arm": "hold"}, **over}
    path = tmp_path / "t.yaml"
    path.write_text(yaml.safe_dump(doc))
    return path


def test_a_bad_block_of_a_controller_that_is_not_the_default_fails_validate(tmp_path, capsys):
    path = _task(tmp_path, controllers={"pinv": {"relaxation": {"eps": 1.5}}})
    assert main(["validate", str(path)]) == 2
    err = capsys.readouterr().err
    assert f"{path}: controllers.pinv.relaxation.eps: must be in (0, 1), got 1.5" in err


def test_a_clean_scene_has_no_warnings(capsys):
    assert main(["validate", str(ROOT / "tasks" / "panda_moving_obstacle.yaml")]) == 0
    out = capsys.readouterr().out
    assert "every controller block: none, pinv, hqp, hqp_field_only" in out
    assert "distance to box: 0.42" in out and "no warnings" in out
    assert "(closest link panda_link5)" in out  # the box comes in beside the forearm
    # pinv, hqp and hqp_field_only see the same SF at rest
    assert out.count("SF     5.06") == 3


def test_the_scene_warnings(tmp_path, capsys):
    """A Panda with joint 7 locked (6 joints for a 6-D task), an open mesh overlapping its
    base, a box near the elbow and an explicit delta below the SF at rest."""
    robot = yaml.safe_load((ROOT / "robots" / "panda.yaml").read_text())
    robot["controlled_joints"] = robot["controlled_joints"][:6]
    robot["arms"]["arm"]["joints"] = robot["arms"]["arm"]["joints"][:6]
    robot["locked_joints"]["panda_joint7"] = robot["q_neutral"].pop("panda_joint7")
    robot["link_sources"]["merge"] = {"panda_link6": ["panda_link7", "panda_hand",
                                                      "panda_leftfinger", "panda_rightfinger"]}
    (tmp_path / "panda6.yaml").write_text(yaml.safe_dump(robot))
    box = trimesh.creation.box((0.2, 0.2, 0.2))
    open_box = trimesh.Trimesh(box.vertices, box.faces[2:], process=False)
    open_box.export(tmp_path / "open.stl")
    box_src = {"type": "box", "name": "box", "size": [0.2, 0.2, 0.2],
               "motion": {"type": "static", "pose": {"position": [0.25, 0.65, 0.55]}}}
    mesh_src = {"type": "mesh", "name": "plate", "file": "open.stl",
                "motion": {"type": "static", "pose": {"position": [0.0, 0.0, 0.1]}}}
    path = _task(tmp_path, robot="panda6.yaml", sources=[box_src, mesh_src],
                 controllers={"hqp": {"relaxation": {"delta": 2.0}}})
    assert main(["validate", str(path)]) == 0
    out = capsys.readouterr().out
    assert "WARNINGS (4;" in out, out
    warnings = [ln for ln in out.splitlines() if ln.startswith("  warning: ")]
    assert len(warnings) == 4, out
    assert any(f"{path}: controllers.hqp.relaxation: arm 'arm' is relaxed at rest" in w
               for w in warnings)
    assert not any("controllers.pinv.relaxation" in w for w in warnings)  # pinv: delta auto
    assert any(f"{path}: sources[1]: source 'plate' overlaps the robot at t = 0" in w
               for w in warnings)
    assert any(f"{path}: targets.arm: arm 'arm' of robot 'panda' has 6 joints for a 6-D pose "
               "target, no redundancy" in w for w in warnings)
    assert any(f"{path}: sources[1].file: mesh open.stl is not a closed surface (open: 4 of 17 "
               "edges border one triangle only)" in w for w in warnings)

    spec = load_task(path)
    sim = build_simulation(spec, duration_s=0.004)
    d = diagnose(spec, sim)
    hqp, pinv = (next(r for r in d.at_rest if r.controller == c) for c in ("hqp", "pinv"))
    assert hqp.sf == pytest.approx(pinv.sf) and hqp.sf > 1.6 and hqp.m < 1.0
    assert (hqp.delta, hqp.delta_auto) == (2.0, False)
    assert pinv.delta_auto and pinv.delta == pytest.approx(max(2.0, 2.0 * pinv.sf))
    assert pinv.m == 1.0
    assert d.distances["plate"] <= 0.0 < d.distances["box"]
    assert set(d.closest_links) == set(d.distances) and all(d.closest_links.values())
    # the distances are coal's at t = 0, the same as the run's ground truth at tick 0
    run = sim.run()
    np.testing.assert_allclose(run.arrays["d_obstacle"][0], min(d.distances.values()))
    assert run.arrays["m"][0, 0] == pytest.approx(hqp.m)


def test_diagnose_raises_the_bad_block_with_file_and_key(tmp_path):
    path = _task(tmp_path, controllers={"none": {"damping": -1}})
    spec = load_task(path)
    sim = build_simulation(spec, duration_s=0.004, ground_truth=False)
    with pytest.raises(ConfigError, match=r"t\.yaml: controllers\.none\.damping: must be >= 0"):
        diagnose(spec, sim)
