"""The browser tests' chromium: installed with apt-get when missing, a failure (never a skip)
when it cannot be. apt-get and the file system are faked: nothing is installed here."""

from __future__ import annotations

import subprocess

import pytest

from . import browser_helpers as bh


@pytest.fixture
def fake_machine(monkeypatch):
    """A machine without chromium where apt-get runs as root; records the commands run."""
    state = {"installed": False, "runs": [], "fail_on": None}

    def run(cmd, **kw):
        state["runs"].append(cmd)
        if state["fail_on"] and state["fail_on"] in cmd:
            return subprocess.CompletedProcess(cmd, 100, "", "E: Unable to locate package")
        if "install" in cmd:
            state["installed"] = True
        return subprocess.CompletedProcess(cmd, 0, "", "")

    monkeypatch.setattr(bh, "find_chromium",
                        lambda: "/usr/bin/chromium" if state["installed"] else None)
    monkeypatch.setattr(bh.shutil, "which", lambda name: f"/usr/bin/{name}")
    monkeypatch.setattr(bh.os, "geteuid", lambda: 0)
    monkeypatch.setattr(bh.subprocess, "run", run)
    monkeypatch.setattr(bh, "_install_failure", [])
    return state


def test_missing_chromium_is_installed_once(fake_machine):
    assert bh.ensure_chromium() == "/usr/bin/chromium"
    cmds = [" ".join(c) for c in fake_machine["runs"]]
    assert len(cmds) == 2
    assert cmds[0].startswith("apt-get") and " update" in cmds[0]
    assert cmds[1].startswith("apt-get") and cmds[1].endswith("install -y -qq chromium")
    assert bh.ensure_chromium() == "/usr/bin/chromium"
    assert len(fake_machine["runs"]) == 2  # found now: no second install


def test_failed_install_fails_the_test_and_is_not_retried(fake_machine):
    fake_machine["fail_on"] = "install"
    with pytest.raises(pytest.fail.Exception, match=r"chromium is missing and could not be "
                       r"installed: `apt-get .*install -y -qq chromium` failed \(exit 100\)"):
        bh.ensure_chromium()
    n = len(fake_machine["runs"])
    with pytest.raises(pytest.fail.Exception):
        bh.ensure_chromium()
    assert len(fake_machine["runs"]) == n


def test_without_root_the_failure_says_how_to_install(fake_machine, monkeypatch):
    monkeypatch.setattr(bh.os, "geteuid", lambda: 1000)
    fake_machine["fail_on"] = "true"  # `sudo -n true`: a password would be needed
    with pytest.raises(pytest.fail.Exception, match=r"sudo apt-get install -y chromium"):
        bh.ensure_chromium()
    assert all("apt-get" not in c for c in fake_machine["runs"])


def test_present_chromium_runs_nothing(fake_machine):
    fake_machine["installed"] = True
    assert bh.ensure_chromium() == "/usr/bin/chromium"
    assert fake_machine["runs"] == []
