"""Live meshcat view of a running simulation, streamed without slowing the control loop.

The control loop (250 Hz) calls :meth:`LiveViewer.update` with the tick's state. That
call checks shapes and copies the arrays into a one-frame shared-memory slot
(:mod:`kssf_qp.viz.frame_slot`; a newer frame overwrites one not yet shown -- stale frames
are dropped) and returns; it never waits on the network, the browser or the viewer. The
drawing happens in a sender of its own (:mod:`kssf_qp.viz.live_sender`), a separate
process so that its forward kinematics, packing and ZeroMQ round trips do not compete with
the loop for Python's GIL (a thread would). It sends at most ``fps`` frames a second.

Content (see :mod:`kssf_qp.viz.scene`): robot meshes, sources, control points, dp0 arrows
(eq. 11) whose length is ``arrow_max_len_m * |dp0| / max |dp0| seen so far``, m by colour
(markers red at m = 0 to green at m = 1, in steps of 0.05).

Processes: the meshcat server (``kssf_qp.viz.server``, bound to ``host``, 127.0.0.1 by
default) and the sender are started here and both are stopped by :meth:`close` (also on
``with`` exit, and at interpreter exit if the owner forgot). Both also exit by themselves
if this process dies without closing (the sender then removes the shared-memory slot), so
even a killed viewer leaves no server on its ports and no ``/dev/shm/kssf-live-*.slot``.
"""

from __future__ import annotations

import atexit
import collections
import os
import pickle
import subprocess
import sys
import threading
import time
import webbrowser
from collections.abc import Sequence

import numpy as np

from kssf_qp.errors import ConfigError
from kssf_qp.sim.run_meta import (
    ArmMeta,
    ControlPointMeta,
    SourceMeta,
    parse_arms,
    parse_control_points,
    parse_sources,
)
from kssf_qp.viz.frame_slot import READY, SENT, SHOWN, STOP, FrameSlot, SlotShape
from kssf_qp.viz.live_sender import NICE, SenderConfig
from kssf_qp.viz.scene import SceneLayout
from kssf_qp.viz.server import DEFAULT_HOST, MeshcatServer, ViewerError, child_env


class LiveViewer:
    """Stream a robot + sources scene to a meshcat server (started and owned here).

    ``sources_meta``/``control_points``/``arms``: the run meta entries (dicts or names as
    in the run file, or the parsed ``SourceMeta``/``ControlPointMeta``/``ArmMeta``).
    ``fps``: maximum frames sent per second. ``open_browser``: open ``web_url`` in the
    default browser. ``q0``: the configuration the camera frames (default: Pinocchio's
    neutral); ``source_T0`` (S,4,4): source poses the camera also frames (None: the robot
    only). ``host``: the address the server binds. ``wait_ready_s``: wait that long for
    the scene to reach the server before returning (0: return at once; ViewerError if it
    fails). ``web_url`` is the page to open.
    """

    def __init__(
        self,
        pin_model,
        visual_model,
        sources_meta: Sequence = (),
        control_points: Sequence = (),
        arms: Sequence = (),
        *,
        fps: float = 30.0,
        arrow_max_len_m: float = 0.3,
        max_triangles: int | None = None,
        open_browser: bool = False,
        q0=None,
        source_T0=None,
        host: str = DEFAULT_HOST,
        wait_ready_s: float = 60.0,
    ):
        import pinocchio as pin

        if not (np.isfinite(fps) and fps > 0):
            raise ConfigError("fps", f"must be > 0 [1/s], got {fps}")
        arms_p = _parse(arms, ArmMeta, lambda x: parse_arms(list(x), len(x)))
        self.layout = SceneLayout(
            pin_model,
            visual_model,
            _parse(sources_meta, SourceMeta, lambda x: parse_sources(list(x), len(x))),
            _parse(
                control_points,
                ControlPointMeta,
                lambda x: parse_control_points(list(x), len(x), arms_p),
            ),
            arms_p,
            arrow_max_len_m=arrow_max_len_m,
            max_triangles=max_triangles,
            tint_robot=False,
        )
        lay = self.layout
        self.nq = pin_model.nq
        self.shape = SlotShape(self.nq, len(lay.sources), len(lay.control_points), len(lay.arms))
        q0 = pin.neutral(pin_model) if q0 is None else np.asarray(q0, dtype=float).reshape(-1)
        if q0.shape != (self.nq,) or not np.all(np.isfinite(q0)):
            raise ConfigError("q0", f"must be {self.nq} finite numbers, got {q0.shape}")
        src0 = None if source_T0 is None else _arr(source_T0, (self.shape.S, 4, 4), "source_T0")
        self._pushed = 0
        self._closed = False
        self.log: collections.deque[str] = collections.deque(maxlen=100)
        self.server = MeshcatServer(nice=NICE, host=host)
        self.web_url = self.server.web_url
        self.zmq_url = self.server.zmq_url
        self.slot = FrameSlot.create(self.shape)
        try:
            cfg = SenderConfig(lay, self.zmq_url, self.shape, float(fps), q0, os.getpid(), src0)
            self._proc = subprocess.Popen(
                [sys.executable, "-m", "kssf_qp.viz.live_sender", str(self.slot.path)],
                stdin=subprocess.PIPE,
                stdout=subprocess.DEVNULL,
                stderr=subprocess.PIPE,
                env=child_env(),
                start_new_session=True,
            )
            self._drain = threading.Thread(target=self._drain_stderr, daemon=True)
            self._drain.start()
            self._proc.stdin.write(pickle.dumps(cfg, protocol=pickle.HIGHEST_PROTOCOL))
            self._proc.stdin.close()
        except BaseException:
            self.server.close()
            self.slot.unlink()
            raise
        atexit.register(self.close)
        if wait_ready_s > 0 and not self.wait_ready(wait_ready_s):
            err = self.error or f"the scene was not sent within {wait_ready_s} s"
            self.close()
            raise ViewerError(f"live view failed to start: {err}")
        if open_browser:
            webbrowser.open(self.web_url, new=2)

    # ---- called from the control loop -------------------------------------------------
    def update(self, q, source_T=None, cp_pos=None, dp0=None, m=None) -> None:
        """Push the newest state; returns at once (microseconds). Shapes: q (nq,),
        source_T (S,4,4), cp_pos and dp0 (P,3), m (A,); optional ones may be None.

        ``q`` may also be a record with attributes ``q, source_T, cp_pos, dp0, m`` (the
        simulator's ``TickFrame``), so ``sim.on_tick = viewer.update`` works.
        """
        if hasattr(q, "q") and source_T is None:
            q, source_T, cp_pos, dp0, m = (
                q.q,
                getattr(q, "source_T", None),
                getattr(q, "cp_pos", None),
                getattr(q, "dp0", None),
                getattr(q, "m", None),
            )
        sh = self.shape
        qa = _arr(q, (sh.nq,), "q", finite=True)
        src = _arr(source_T, (sh.S, 4, 4), "source_T")
        cp = _arr(cp_pos, (sh.P, 3), "cp_pos")
        dp = _arr(dp0, (sh.P, 3), "dp0")
        ma = _arr(m, (sh.A,), "m")
        if self._closed:
            return
        self.slot.write(qa, src, cp, dp, ma)
        self._pushed += 1

    # ---- status, for callers and tests --------------------------------------------------
    @property
    def frames_pushed(self) -> int:
        return self._pushed

    @property
    def frames_sent(self) -> int:
        return int(self.slot.get(SENT)) if not self._closed else self._sent_at_close

    @property
    def frames_dropped(self) -> int:
        """Pushed frames that were (or, while streaming, are so far) not sent."""
        return self._pushed - self.frames_sent

    @property
    def error(self) -> str | None:
        """The sender's failure message, if it failed or exited."""
        if self._closed:
            return None
        if self.slot.get(READY) < 0 or self._proc.poll() is not None:
            # the sender writes its message to stderr before it signals; the thread that
            # reads stderr may not have it yet: wait for it (or the exit) a moment
            deadline = time.monotonic() + 2.0
            while not self.log and self._proc.poll() is None and time.monotonic() < deadline:
                time.sleep(0.01)
            return "; ".join(self.log) or f"sender exited with code {self._proc.returncode}"
        return None

    @property
    def running(self) -> bool:
        return not self._closed and self._proc.poll() is None and self.server.running

    def wait_ready(self, timeout_s: float = 60.0) -> bool:
        """Wait until the scene objects have been sent to the server."""
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            if self.error is not None:
                return False
            if self.slot.get(READY) > 0.5:
                return True
            time.sleep(0.01)
        return False

    def wait_shown(self, timeout_s: float = 10.0) -> bool:
        """Wait until the last pushed frame has been sent to the server."""
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            if self.error is not None:
                return False
            if int(self.slot.get(SHOWN)) >= self.slot.seq():
                return True
            time.sleep(0.005)
        return False

    def close(self) -> None:
        """Stop the sender and the meshcat server processes (idempotent)."""
        if self._closed:
            return
        self._sent_at_close = int(self.slot.get(SENT))
        self.slot.set(STOP, 1.0)
        try:
            self._proc.wait(5.0)
        except subprocess.TimeoutExpired:
            self._proc.kill()
            self._proc.wait(5.0)
        self._drain.join(5.0)
        self._closed = True
        self.server.close()
        self.slot.unlink()
        atexit.unregister(self.close)

    def __enter__(self) -> LiveViewer:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def _drain_stderr(self) -> None:
        for raw in iter(self._proc.stderr.readline, b""):
            self.log.append(raw.decode("utf-8", "replace").rstrip())
        self._proc.stderr.close()


def _arr(x, shape: tuple[int, ...], name: str, finite: bool = False) -> np.ndarray | None:
    if x is None:
        if finite:
            raise ConfigError(name, f"is required, shape {shape}")
        return None
    a = np.asarray(x, dtype=float)
    if a.shape != shape:
        raise ConfigError(name, f"must have shape {shape}, got {a.shape}")
    if finite and not np.all(np.isfinite(a)):
        raise ConfigError(name, f"must be finite, got {a}")
    return a


def _parse(items, record_type, parser):
    items = list(items)
    if all(isinstance(x, record_type) for x in items):
        return items
    return parser(items)


__all__ = ["LiveViewer", "ViewerError"]
