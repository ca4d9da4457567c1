"""Live meshcat view of a running simulation, streamed from its own thread.

The control loop (250 Hz) calls :meth:`LiveViewer.update` with the tick's state; that call
only copies the arrays into a one-frame slot (replacing any frame not yet shown -- stale
frames are dropped, counted in ``frames_dropped``) and returns: it never waits on the
network or the browser. A daemon thread takes the newest frame at most ``fps`` times a
second, runs Pinocchio's forward kinematics and sends meshcat ``set_transform`` commands
(and ``set_object`` for the markers whose m colour changed, quantised to 0.05).

Content (see :mod:`kssf_qp.viz.scene`): robot meshes, sources, control points, dp0 arrows
(eq. 11), m by colour. Arrow length is ``arrow_max_len_m * |dp0| / max |dp0| seen so far``.
"""

from __future__ import annotations

import threading
import time
import webbrowser
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from kssf_qp.errors import ConfigError
from kssf_qp.viz.run_data import (
    ArmMeta,
    ControlPointMeta,
    SourceMeta,
    parse_arms,
    parse_control_points,
    parse_sources,
)
from kssf_qp.viz.scene import SceneLayout, mc_path
from kssf_qp.viz.server import MeshcatClient, MeshcatServer, ViewerError


@dataclass(frozen=True)
class LiveFrame:
    """One pushed state: q (nq,), source_T (S,4,4), cp_pos/dp0 (P,3), m (A,), seq number."""

    q: np.ndarray
    source_T: np.ndarray | None
    cp_pos: np.ndarray | None
    dp0: np.ndarray | None
    m: np.ndarray | None
    seq: int


class LiveViewer:
    """Stream a robot + sources scene to a meshcat server (started and owned here).

    ``sources_meta``/``control_points``/``arms``: the run meta entries (dicts as in the run
    file, or the parsed ``SourceMeta``/``ControlPointMeta``/``ArmMeta``). ``fps``: maximum
    frames sent per second. ``open_browser``: open ``web_url`` in the default browser.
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
    ):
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
        self._q0 = None if q0 is None else np.asarray(q0, dtype=float).reshape(-1)
        self.period_s = 1.0 / float(fps)
        self._cond = threading.Condition()
        self._slot: LiveFrame | None = None
        self._seq_pushed = 0
        self._seq_shown = 0
        self._closing = False
        self.frames_sent = 0
        self.frames_dropped = 0
        self.error: BaseException | None = None
        self._dp0_peak = 0.0
        self._colour_level: dict[str, int] = {}
        self.server = MeshcatServer()
        self.web_url = self.server.web_url
        self.zmq_url = self.server.zmq_url
        self._ready = threading.Event()
        self._thread = threading.Thread(target=self._run, name="kssf-live-viewer", daemon=True)
        self._thread.start()
        if open_browser:
            webbrowser.open(self.web_url, new=2)

    # ---- called from the control loop -------------------------------------------------
    def update(self, q, source_T=None, cp_pos=None, dp0=None, m=None) -> None:
        """Push the newest state; returns immediately. Shapes as in :class:`LiveFrame`.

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
        frame_args = [
            None if x is None else np.array(x, dtype=float) for x in (source_T, cp_pos, dp0, m)
        ]
        qa = np.array(q, dtype=float).reshape(-1)
        if qa.shape != (self.layout.model.nq,) or not np.all(np.isfinite(qa)):
            raise ConfigError(
                "q", f"must be {self.layout.model.nq} finite numbers, got shape {qa.shape}"
            )
        with self._cond:
            if self._slot is not None:
                self.frames_dropped += 1
            self._seq_pushed += 1
            self._slot = LiveFrame(qa, *frame_args, seq=self._seq_pushed)
            self._cond.notify()

    # ---- helpers for callers and tests --------------------------------------------------
    def wait_ready(self, timeout_s: float = 60.0) -> bool:
        """Wait until the scene objects have been sent to the server."""
        return self._ready.wait(timeout_s)

    def wait_shown(self, timeout_s: float = 10.0) -> bool:
        """Wait until the last pushed frame has been sent to the server."""
        deadline = time.monotonic() + timeout_s
        with self._cond:
            while self._seq_shown < self._seq_pushed and self.error is None:
                left = deadline - time.monotonic()
                if left <= 0:
                    return False
                self._cond.wait(left)
        return self.error is None

    def close(self) -> None:
        """Stop the streaming thread and the meshcat server process."""
        with self._cond:
            self._closing = True
            self._cond.notify_all()
        self._thread.join(10.0)
        self.server.close()

    def __enter__(self) -> LiveViewer:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    # ---- the streaming thread -----------------------------------------------------------
    def _run(self) -> None:
        client = MeshcatClient(self.zmq_url)
        try:
            q0 = self._q0 if self._q0 is not None else _neutral(self.layout.model)
            for cmd in self.layout.static_commands() + self.layout.camera_commands(q0):
                client.send(cmd)
            self._ready.set()
            last = 0.0
            while True:
                with self._cond:
                    while self._slot is None and not self._closing:
                        self._cond.wait(0.5)
                    if self._closing:
                        return
                    frame, self._slot = self._slot, None
                wait = last + self.period_s - time.monotonic()
                if wait > 0:
                    time.sleep(wait)
                    with self._cond:  # a newer frame may have arrived meanwhile
                        if self._slot is not None:
                            frame, self._slot = self._slot, None
                            self.frames_dropped += 1
                last = time.monotonic()
                self._send(client, frame)
                with self._cond:
                    self._seq_shown = frame.seq
                    self.frames_sent += 1
                    self._cond.notify_all()
        except (ViewerError, ConfigError) as exc:
            self.error = exc
        finally:
            self._ready.set()
            with self._cond:
                self._cond.notify_all()
            client.close()

    def _send(self, client: MeshcatClient, f: LiveFrame) -> None:
        from meshcat.commands import SetObject, SetTransform

        lay = self.layout
        if f.dp0 is not None:
            norms = np.linalg.norm(np.nan_to_num(f.dp0, nan=0.0, posinf=0.0, neginf=0.0), axis=1)
            self._dp0_peak = max(self._dp0_peak, float(norms.max(initial=0.0)))
            lay.arrow_ref = self._dp0_peak if self._dp0_peak > 0 else None
        T = lay.transforms(f.q, f.source_T, f.cp_pos, f.dp0)
        for path, Ti in zip(lay.node_paths, T, strict=True):
            client.send(SetTransform(Ti, mc_path(path)))
        if f.m is not None:
            for nc in lay.colors:
                if nc.arm >= len(f.m):
                    continue
                m_arm = f.m[nc.arm]
                level = -1 if not np.isfinite(m_arm) else round(np.clip(m_arm, 0, 1) * 20)
                if self._colour_level.get(nc.path) != level:
                    self._colour_level[nc.path] = level
                    m_shown = np.array(f.m, dtype=float)
                    m_shown[nc.arm] = np.nan if level < 0 else level / 20.0
                    rgb = lay.color_of(nc, m_shown)
                    client.send(SetObject(lay.marker_object(nc.path, rgb), path=mc_path(nc.path)))


def _neutral(model) -> np.ndarray:
    import pinocchio as pin

    return pin.neutral(model)


def _parse(items, record_type, parser):
    items = list(items)
    if all(isinstance(x, record_type) for x in items):
        return items
    return parser(items)
