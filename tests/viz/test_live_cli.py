"""``kssf-qp run --viz`` as a user runs it, in a subprocess: --realtime paces the run to
wall time, --hold keeps the server up after it, and SIGTERM, SIGINT or even SIGKILL leave
no meshcat server and no shared-memory slot behind."""

from __future__ import annotations

import os
import re
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

from kssf_qp.cli.main import main
from kssf_qp.sim.pacing import WallClockPacer

from .test_view_browser import _listening

ROOT = Path(__file__).resolve().parents[2]
TASK = ROOT / "tasks" / "panda_reach.yaml"


def _terminal_signals() -> None:
    """In the child before exec: SIGINT and SIGTERM as in a user's terminal (default
    disposition, not blocked), whatever the test runner's process has set; a disposition
    or mask inherited from the runner would otherwise survive the exec."""
    signal.pthread_sigmask(signal.SIG_UNBLOCK, {signal.SIGINT, signal.SIGTERM})
    signal.signal(signal.SIGINT, signal.SIG_DFL)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)


def _signal_state(pid: int) -> str:
    """The blocked / ignored / caught signal masks of a process (for a failure message)."""
    try:
        status = Path(f"/proc/{pid}/status").read_text()
    except OSError:
        return "gone"
    return " ".join(ln.replace("\t", "") for ln in status.splitlines()
                    if ln.startswith(("SigBlk", "SigIgn", "SigCgt", "State")))


class _Run:
    """A ``python -m kssf_qp run ...`` child whose output lines are collected."""

    def __init__(self, *args: str):
        env = dict(os.environ, PYTHONUNBUFFERED="1", PYTHONPATH=str(ROOT))
        self.proc = subprocess.Popen(
            [sys.executable, "-m", "kssf_qp", "run", str(TASK), "--tick-budget-s", "1", *args],
            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, env=env, cwd=ROOT,
            preexec_fn=_terminal_signals,
        )
        self.lines: list[tuple[float, str]] = []
        threading.Thread(target=self._read, daemon=True).start()

    def _read(self):
        for line in self.proc.stdout:
            self.lines.append((time.monotonic(), line.rstrip()))

    def wait_for(self, pattern: str, timeout_s: float = 300.0) -> tuple[float, re.Match]:
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            for t, line in list(self.lines):
                m = re.search(pattern, line)
                if m:
                    return t, m
            if self.proc.poll() is not None and not any(
                re.search(pattern, ln) for _, ln in self.lines
            ):
                break
            time.sleep(0.05)
        self.proc.kill()
        raise AssertionError(f"no line matching {pattern!r}; output: {self.output()}")

    def output(self) -> str:
        return "\n".join(ln for _, ln in self.lines)[-3000:]

    def children(self) -> dict[str, tuple[int, str]]:
        """The viewer's child processes: {"server": (pid, cmdline), "sender": (pid, ...)}."""
        out = {}
        for d in Path("/proc").iterdir():
            if not d.name.isdigit():
                continue
            try:
                status = (d / "status").read_text()
                cmd = (d / "cmdline").read_bytes().replace(b"\0", b" ").decode()
            except OSError:
                continue
            ppid = int(re.search(r"^PPid:\s+(\d+)", status, re.M).group(1))
            if ppid != self.proc.pid:
                continue
            if "kssf_qp.viz.meshcat_serve" in cmd:
                out["server"] = (int(d.name), cmd)
            elif "kssf_qp.viz.live_sender" in cmd:
                out["sender"] = (int(d.name), cmd)
        return out


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    try:  # a zombie (exited, not yet reaped by its new parent) is gone for our purposes
        return "State:\tZ" not in Path(f"/proc/{pid}/status").read_text()
    except OSError:
        return False


def _eventually(cond, timeout_s: float = 15.0) -> bool:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if cond():
            return True
        time.sleep(0.1)
    return cond()


def _viewer_parts(run: _Run):
    """(web port, server pid, sender pid, slot path) of a running live view."""
    _, m = run.wait_for(r"meshcat live view: http://([\d.]+):(\d+)/static/")
    assert m.group(1) == "127.0.0.1"
    port = int(m.group(2))
    assert _listening(port) == ["0100007F"], _listening(port)  # bound to loopback only
    assert _eventually(lambda: len(run.children()) == 2), run.children()
    kids = run.children()
    slot = Path(kids["sender"][1].split()[-1])
    assert slot.name.startswith("kssf-live-") and slot.exists()
    return port, kids["server"][0], kids["sender"][0], slot


def _assert_cleaned_up(port: int, server: int, sender: int, slot: Path) -> None:
    assert _eventually(lambda: not _alive(server)), "meshcat server left running"
    assert _eventually(lambda: not _alive(sender)), "sender left running"
    assert _eventually(lambda: not slot.exists()), f"{slot} left behind"
    assert _eventually(lambda: _listening(port) == []), f"port {port} still bound"


def test_realtime_hold_then_sigterm_stops_everything():
    run = _Run("--duration", "1.0", "--viz", "--realtime", "--hold")
    try:
        port, server, sender, slot = _viewer_parts(run)
        t_view, _ = run.wait_for(r"meshcat live view:")
        t_hold, _ = run.wait_for(r"holding the live view at http://127\.0\.0\.1:\d+/static/")
        assert t_hold - t_view >= 1.0  # 1 s of simulated time took at least 1 s of wall time
        assert "min_distance_human_m" in run.output()  # the table came before the hold
        time.sleep(1.0)
        assert run.proc.poll() is None and _alive(server) and _listening(port)  # still up
        run.proc.send_signal(signal.SIGTERM)
        assert run.proc.wait(60) == 128 + signal.SIGTERM
        _assert_cleaned_up(port, server, sender, slot)
    finally:
        if run.proc.poll() is None:
            run.proc.kill()


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGKILL])
def test_signal_during_the_run_leaves_nothing_behind(sig):
    run = _Run("--duration", "60", "--viz", "--realtime")
    try:
        port, server, sender, slot = _viewer_parts(run)
        time.sleep(2.0)  # inside the paced run
        assert run.proc.poll() is None
        run.proc.send_signal(sig)
        try:
            code = run.proc.wait(60)
        except subprocess.TimeoutExpired:
            raise AssertionError(f"no exit 60 s after signal {sig!r}; "
                                 f"{_signal_state(run.proc.pid)}; output: {run.output()}"
                                 ) from None
        assert code == (1 if sig == signal.SIGINT else -signal.SIGKILL), run.output()
        _assert_cleaned_up(port, server, sender, slot)
    finally:
        if run.proc.poll() is None:
            run.proc.kill()


def test_hold_needs_viz(capsys):
    assert main(["run", str(TASK), "--hold"]) == 2
    assert "--hold" in capsys.readouterr().err


def test_pacer_sleeps_until_simulated_time_and_reports_lag():
    now = [100.0]
    slept = []

    def sleep(dt):
        slept.append(dt)
        now[0] += dt

    pacer = WallClockPacer(0.004, clock=lambda: now[0], sleep=sleep)
    pacer(0.0)  # first tick: wall time starts here; sleeps one period
    assert slept == [pytest.approx(0.004)]
    now[0] += 0.001  # the next tick computed for 1 ms
    pacer(0.004)
    assert slept[-1] == pytest.approx(0.003) and pacer.lag_s == 0.0
    now[0] += 0.010  # a 10 ms tick: 6 ms late, no sleep
    pacer(0.008)
    assert len(slept) == 2 and pacer.lag_s == pytest.approx(0.010 - 0.004)
    assert now[0] == pytest.approx(100.0 + 0.004 + 0.004 + 0.010)
    with pytest.raises(ValueError):
        WallClockPacer(0.0)
