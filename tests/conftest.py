"""Fixtures of the whole suite: one robot model per robot, loaded once per session.

``baxter`` and ``panda`` are the real robot layer (``robots/*.yaml``, with their link
fields). Loading a robot (URDF, reduced model, collision and visual geometry, link
meshes) costs seconds, so tests share these; a test that needs other settings loads its
own with ``RobotModel.from_yaml(..., overrides)``. Tests treat them as read-only. The
link-field libraries of a session are built into a private cache, not the user's.
"""

from __future__ import annotations

from pathlib import Path

import pytest

from kssf_qp.robot import RobotModel

REPO = Path(__file__).resolve().parents[1]
BAXTER_YAML = REPO / "robots" / "baxter.yaml"
PANDA_YAML = REPO / "robots" / "panda.yaml"


@pytest.fixture(scope="session", autouse=True)
def _private_cache(tmp_path_factory):
    """Keep link-field libraries of the tests out of the user's cache."""
    mp = pytest.MonkeyPatch()
    mp.setenv("KSSF_QP_CACHE", str(tmp_path_factory.mktemp("kssf_cache")))
    yield
    mp.undo()


@pytest.fixture(autouse=True)
def _no_compile_notice(monkeypatch):
    """The CLI's "compiling the numba kernels" line depends on the disk cache's state (cold
    on a fresh clone), so in-process commands run without it; its own test switches it."""
    import kssf_qp.cli.main as cli

    monkeypatch.setattr(cli, "cache_is_cold", lambda: False)


@pytest.fixture(scope="session")
def baxter() -> RobotModel:
    return RobotModel.from_yaml(BAXTER_YAML)


@pytest.fixture(scope="session")
def panda() -> RobotModel:
    return RobotModel.from_yaml(PANDA_YAML)
