"""Browser-test helpers: Debian's chromium, installed with apt-get the first time a browser
test needs it (a missing browser that cannot be installed FAILS the test, never skips it),
and JavaScript that reads world matrices straight from the three.js scene graph.

The install makes the README's test command (``pip install -e ".[dev]" && pytest``) pass
on a fresh Debian machine: the browser is a Debian package, not a pip one, and Playwright's
own browser downloads are never used.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

CHROMIUM = "/usr/bin/chromium"
#: apt-get waits this long [s] for another apt/dpkg run to release its lock.
APT_LOCK_TIMEOUT_S = 600

#: Why this session's one install attempt failed ("" before it, or after a success).
_install_failure: list[str] = []


def find_chromium() -> str | None:
    """The chromium executable, or None."""
    return CHROMIUM if Path(CHROMIUM).is_file() else shutil.which("chromium")


def _apt_prefix() -> list[str] | None:
    """How to run apt-get as root: [] when root, ["sudo", "-n"] when sudo needs no
    password; None when apt-get is absent or root cannot be had."""
    if shutil.which("apt-get") is None:
        return None
    if os.geteuid() == 0:
        return []
    if shutil.which("sudo") and subprocess.run(["sudo", "-n", "true"],
                                               capture_output=True).returncode == 0:
        return ["sudo", "-n"]
    return None


def install_chromium() -> str:
    """Install Debian's chromium with apt-get; "" on success, else why it failed."""
    prefix = _apt_prefix()
    if prefix is None:
        return ("apt-get is not available as root here; install the browser with "
                "`sudo apt-get install -y chromium`")
    env = {**os.environ, "DEBIAN_FRONTEND": "noninteractive"}
    lock = ["-o", f"DPkg::Lock::Timeout={APT_LOCK_TIMEOUT_S}"]
    print("browser tests: installing Debian's chromium with apt-get (once) ...",
          file=sys.__stderr__, flush=True)
    for cmd in (["apt-get", *lock, "update", "-qq"],
                ["apt-get", *lock, "install", "-y", "-qq", "chromium"]):
        r = subprocess.run([*prefix, *cmd], capture_output=True, text=True, env=env)
        if r.returncode != 0:
            tail = " ".join((r.stderr or r.stdout).split()[-40:])
            return f"`{' '.join(cmd)}` failed (exit {r.returncode}): {tail}"
    return "" if find_chromium() else "apt-get installed chromium but it is not on PATH"


def ensure_chromium() -> str:
    """The chromium executable, installed on first need; fails the test (never skips) when
    it is missing and cannot be installed. One install attempt per test session."""
    found = find_chromium()
    if found:
        return found
    if not _install_failure:
        _install_failure.append(install_chromium())
    found = find_chromium()
    if found:
        return found
    pytest.fail(f"chromium is missing and could not be installed: {_install_failure[0]}")


def require_playwright():
    """Return sync_playwright; fail the test (not skip) if chromium or playwright is missing."""
    ensure_chromium()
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
