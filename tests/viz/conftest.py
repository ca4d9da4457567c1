"""Shared fixtures of the viewer/plot tests: robots loaded from example-robot-data and
synthetic runs (see run_fixture.py)."""

from __future__ import annotations

import pytest

from .run_fixture import load_robot, make_run


@pytest.fixture(scope="session")
def panda_urdf():
    return load_robot("panda")


@pytest.fixture(scope="session")
def baxter_urdf():
    return load_robot("baxter")


@pytest.fixture(scope="session")
def panda_run(panda_urdf):
    return make_run(panda_urdf, duration_s=2.0, seed=1)


@pytest.fixture(scope="session")
def baxter_run(baxter_urdf):
    return make_run(baxter_urdf, duration_s=3.0, seed=2)
