"""Browser-test helpers: a chromium that must exist (missing -> the test FAILS, never skips)
and JavaScript that reads world matrices straight from the three.js scene graph."""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np
import pytest

CHROMIUM = "/usr/bin/chromium"


def require_playwright():
    """Return sync_playwright; fail the test (not skip) if chromium or playwright is missing."""
    if not Path(CHROMIUM).is_file() and shutil.which("chromium") is None:
        pytest.fail("chromium is missing: `apt-get install -y chromium` (.ci/run installs it)")
    try:
        from playwright.sync_api import sync_playwright
    except ImportError:
        pytest.fail("playwright is missing: `pip install playwright` (never `playwright install`)")
    return sync_playwright


#: JS: world matrix (column-major 16) of a meshcat node relative to /meshcat (z-up world).
NODE_MATRIX_JS = """(path) => {
  const node = viewer.scene_tree.find(path);
  const root = viewer.scene_tree.find(["meshcat"]).object;
  viewer.scene.updateMatrixWorld(true);
  const inv = root.matrixWorld.clone().invert();
  return inv.multiply(node.object.matrixWorld).elements;
}"""


def node_matrix(page, path: str) -> np.ndarray:
    """(4,4) world transform of node ``path`` ('meshcat/kssf/robot/x') read in the page."""
    elems = page.evaluate(NODE_MATRIX_JS, [p for p in path.split("/") if p])
    return np.asarray(elems, dtype=float).reshape(4, 4).T
