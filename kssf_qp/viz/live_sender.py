"""The live view's sender process: ``python -m kssf_qp.viz.live_sender SLOT_PATH``.

Runs outside the control loop's process so that forward kinematics, msgpack packing and
the ZeroMQ round trips to the meshcat server never compete with it for the GIL. Reads a
pickled :class:`SenderConfig` from stdin, sends the static scene, then at most ``fps``
times a second takes the newest frame of the :class:`~kssf_qp.viz.frame_slot.FrameSlot`
and sends meshcat ``set_transform`` commands for the nodes that moved (and ``set_object``
for markers whose m colour level changed, quantised to steps of 0.05). It exits when the
slot's ``stop`` flag is set, when its parent dies (then it also removes the slot file the
parent can no longer remove), or on error (message on stderr, ``ready = -1``).
"""

from __future__ import annotations

import os
import pickle
import sys
import time
from dataclasses import dataclass

import numpy as np

from kssf_qp.viz.frame_slot import READY, SENT, SHOWN, STOP, FrameSlot, SlotShape
from kssf_qp.viz.scene import SceneLayout, mc_path

#: m colour steps of the live view (levels 0..M_LEVELS).
M_LEVELS = 20
#: niceness added to the sender and the meshcat server of a live view.
NICE = 10


@dataclass
class SenderConfig:
    """What the sender needs: the scene, the server, the slot shape, rate, the camera's
    q0 and source poses to frame (S,4,4) or None, and the parent's pid."""

    layout: SceneLayout
    zmq_url: str
    shape: SlotShape
    fps: float
    q0: np.ndarray
    parent_pid: int
    source_T0: np.ndarray | None = None


def m_level(m: float) -> int:
    """Quantised colour level of m: 0..M_LEVELS, -1 for a non-finite m."""
    return -1 if not np.isfinite(m) else int(np.round(np.clip(m, 0.0, 1.0) * M_LEVELS))


class Sender:
    """Stateful frame sender (arrow scale peak, last transforms, colour levels)."""

    def __init__(self, cfg: SenderConfig, client):
        self.cfg = cfg
        self.client = client
        self.dp0_peak = 0.0
        self.last_T: np.ndarray | None = None
        self.levels: dict[str, int] = {}

    def send_static(self) -> None:
        lay = self.cfg.layout
        for cmd in lay.static_commands() + lay.camera_commands(self.cfg.q0, self.cfg.source_T0):
            self.client.send(cmd)

    def send_frame(self, f) -> None:
        from meshcat.commands import SetObject, SetTransform

        lay = self.cfg.layout
        if f.dp0 is not None:
            norms = np.linalg.norm(np.nan_to_num(f.dp0, nan=0.0, posinf=0.0, neginf=0.0), axis=1)
            self.dp0_peak = max(self.dp0_peak, float(norms.max(initial=0.0)))
            lay.arrow_ref = self.dp0_peak if self.dp0_peak > 0 else None
        T = lay.transforms(f.q, f.source_T, f.cp_pos, f.dp0)
        moved = (
            np.ones(len(T), dtype=bool)
            if self.last_T is None
            else np.any(np.abs(T - self.last_T) > 1e-9, axis=(1, 2))
        )
        for k in np.flatnonzero(moved):
            self.client.send(SetTransform(T[k], mc_path(lay.node_paths[k])))
        self.last_T = T
        if f.m is None:
            return
        for nc in lay.colors:
            if nc.arm >= len(f.m):
                continue
            level = m_level(f.m[nc.arm])
            if self.levels.get(nc.path) == level:
                continue
            self.levels[nc.path] = level
            m_shown = np.array(f.m, dtype=float)
            m_shown[nc.arm] = np.nan if level < 0 else level / M_LEVELS
            obj = lay.marker_object(nc.path, lay.color_of(nc, m_shown))
            self.client.send(SetObject(obj, path=mc_path(nc.path)))


def _parent_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return os.getppid() == pid


def _lower_priority(increment: int = NICE) -> None:
    """Yield the CPU to the control loop on a busy machine (the view can lag, the loop not)."""
    try:
        os.nice(increment)
    except OSError:
        pass


def main(slot_path: str) -> int:
    from kssf_qp.viz.server import MeshcatClient

    cfg: SenderConfig = pickle.loads(sys.stdin.buffer.read())
    _lower_priority()
    slot = FrameSlot(slot_path, cfg.shape)
    client = MeshcatClient(cfg.zmq_url)
    try:
        sender = Sender(cfg, client)
        sender.send_static()
        slot.set(READY, 1.0)
        period = 1.0 / cfg.fps
        shown, last = 0, 0.0
        while slot.get(STOP) < 0.5:
            if slot.seq() == shown:
                time.sleep(0.004)
                if not _parent_alive(cfg.parent_pid):
                    slot.unlink()
                    return 0
                continue
            wait = last + period - time.monotonic()
            if wait > 0:
                time.sleep(wait)
            frame = slot.read()
            if frame is None:
                continue
            last = time.monotonic()
            sender.send_frame(frame)
            shown = frame.seq
            slot.set(SHOWN, float(shown))
            slot.set(SENT, slot.get(SENT) + 1.0)
        return 0
    except Exception as exc:  # reported to the parent through stderr and READY = -1
        print(f"live view sender failed: {type(exc).__name__}: {exc}", file=sys.stderr, flush=True)
        slot.set(READY, -1.0)
        return 1
    finally:
        client.close()


if __name__ == "__main__":
    sys.exit(main(sys.argv[1]))
