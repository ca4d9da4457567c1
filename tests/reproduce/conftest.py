"""Shared fixture: one quick experiment #2 through the CLI (2.5 m/s, short settle)."""

from __future__ import annotations

import json

import pytest

from kssf_qp.cli.main import main


@pytest.fixture(scope="session")
def exp2_fast(tmp_path_factory):
    """``(result loaded from the JSON the CLI wrote, output directory)``."""
    out = tmp_path_factory.mktemp("exp2")
    js = out / "exp2.json"
    assert main(["reproduce", "exp2", "--speeds", "2.5", "--settle-s", "0.3",
                 "--json", str(js), "--out", str(out)]) == 0
    return json.loads(js.read_text()), out
