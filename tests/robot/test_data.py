"""Locating example-robot-data, and the errors when it is missing."""

from __future__ import annotations

import pytest

from kssf_qp.errors import ConfigError, RobotDataError
from kssf_qp.robot import RobotModel, data

from .conftest import PANDA_YAML


@pytest.fixture
def fresh_lookup(monkeypatch):
    """Forget the cached robots dir before and after the test."""
    monkeypatch.delenv(data.ROBOTS_DIR_ENV, raising=False)
    data._find_robots_dir.cache_clear()
    yield monkeypatch
    data._find_robots_dir.cache_clear()


def test_robots_dir_is_inside_the_wheel(fresh_lookup):
    d = data.robots_dir()
    assert d.parts[-4:] == ("cmeel.prefix", "share", "example-robot-data", "robots")
    assert (d / "baxter_description" / "urdf" / "baxter.urdf").is_file()


def test_package_uri_resolves_to_a_mesh(fresh_lookup):
    uri = "package://example-robot-data/robots/panda_description/meshes/collision/link1.stl"
    p = data.resolve_package_uri(uri)
    assert p.is_file() and p.name == "link1.stl"
    with pytest.raises(RobotDataError, match="cannot resolve"):
        data.resolve_package_uri("package://example-robot-data/robots/nope/x.stl")


def test_missing_wheel_says_what_to_install(fresh_lookup, tmp_path):
    fresh_lookup.setattr(data, "_candidate_roots", lambda: [tmp_path])
    with pytest.raises(RobotDataError, match=r"pip install example-robot-data") as ei:
        data.robots_dir()
    assert "example-robot-data not found" in str(ei.value)
    with pytest.raises(RobotDataError, match="pip install example-robot-data"):
        RobotModel.from_yaml(PANDA_YAML, build_fields=False)


def test_env_override_that_is_not_a_directory(fresh_lookup, tmp_path):
    fresh_lookup.setenv(data.ROBOTS_DIR_ENV, str(tmp_path / "nowhere"))
    with pytest.raises(RobotDataError, match=r"KSSF_QP_ROBOTS_DIR=.*is not a directory"):
        data.robots_dir()


def test_robots_dir_without_the_urdf(fresh_lookup, tmp_path):
    fresh_lookup.setenv(data.ROBOTS_DIR_ENV, str(tmp_path))
    with pytest.raises(ConfigError) as ei:
        RobotModel.from_yaml(PANDA_YAML, build_fields=False)
    msg = str(ei.value)
    assert msg.startswith(f"{PANDA_YAML}: urdf: package://example-robot-data/robots/panda_")
    assert "not found" in msg and "\n" not in msg
