"""A one-frame mailbox in shared memory between the control loop and the viewer process.

One writer (the control loop) and one reader (the live view's sender process) share a
float64 file mapping (``/dev/shm`` when available). Writing a frame is a few array copies
(microseconds) under a sequence lock: the writer makes ``seq`` odd, copies, makes it even;
the reader copies and retries if ``seq`` changed or was odd meanwhile. Nobody ever waits
on the other: a newer frame simply overwrites an unread one (a dropped stale frame).

Layout (float64): a header of ``HEADER`` slots (``seq``, ``ready``, ``shown``, ``sent``,
``stop``, four presence flags) then ``q (nq) | source_T (S*16) | cp_pos (P*3) |
dp0 (P*3) | m (A)``.
"""

from __future__ import annotations

import mmap
import os
import tempfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np

HEADER = 16
SEQ, READY, SHOWN, SENT, STOP = 0, 1, 2, 3, 4
HAS = 5  # 5..8: has source_T, cp_pos, dp0, m


@dataclass(frozen=True)
class SlotShape:
    """Sizes of a frame: nq joints, S sources, P control points, A arms."""

    nq: int
    S: int
    P: int
    A: int

    @property
    def size(self) -> int:
        return HEADER + self.nq + 16 * self.S + 6 * self.P + self.A


@dataclass(frozen=True)
class SlotFrame:
    """A frame read back: q (nq,), source_T (S,4,4)|None, cp_pos/dp0 (P,3)|None, m (A,)|None."""

    seq: int
    q: np.ndarray
    source_T: np.ndarray | None
    cp_pos: np.ndarray | None
    dp0: np.ndarray | None
    m: np.ndarray | None


class FrameSlot:
    """The shared mapping. ``FrameSlot.create(shape)`` in the writer, ``FrameSlot(path,
    shape)`` in the reader."""

    def __init__(self, path: str | Path, shape: SlotShape):
        self.path = Path(path)
        self.shape = shape
        with open(self.path, "r+b") as fh:
            self._mm = mmap.mmap(fh.fileno(), 8 * shape.size)
        # a plain ndarray over the mapping (np.memmap's subclass overhead is ~10x per slice)
        self.buf = np.ndarray((shape.size,), dtype=np.float64, buffer=self._mm)
        n, S, P = shape.nq, shape.S, shape.P
        o = HEADER
        self._q = slice(o, o + n)
        self._src = slice(o + n, o + n + 16 * S)
        self._cp = slice(self._src.stop, self._src.stop + 3 * P)
        self._dp = slice(self._cp.stop, self._cp.stop + 3 * P)
        self._m = slice(self._dp.stop, self._dp.stop + shape.A)

    @classmethod
    def create(cls, shape: SlotShape) -> FrameSlot:
        shm = Path("/dev/shm")
        fd, name = tempfile.mkstemp(
            prefix="kssf-live-", suffix=".slot", dir=shm if shm.is_dir() else None
        )
        os.ftruncate(fd, 8 * shape.size)
        os.close(fd)
        return cls(name, shape)

    # ---- header fields --------------------------------------------------------------
    def get(self, idx: int) -> float:
        return float(self.buf[idx])

    def set(self, idx: int, value: float) -> None:
        self.buf[idx] = value

    # ---- writer ---------------------------------------------------------------------
    def write(self, q, source_T=None, cp_pos=None, dp0=None, m=None) -> int:
        """Store a frame (arrays already checked for shape); returns its sequence number."""
        b = self.buf
        seq = int(b[SEQ]) + 1  # odd: writing
        b[SEQ] = seq
        b[self._q] = q
        for k, (sl, x) in enumerate(
            ((self._src, source_T), (self._cp, cp_pos), (self._dp, dp0), (self._m, m))
        ):
            if x is None:
                b[HAS + k] = 0.0
            else:
                b[sl] = np.ravel(x)
                b[HAS + k] = 1.0
        b[SEQ] = seq + 1  # even: complete
        return (seq + 1) // 2

    # ---- reader ---------------------------------------------------------------------
    def seq(self) -> int:
        """Number of complete frames written so far."""
        return int(self.buf[SEQ]) // 2

    def read(self, retries: int = 100) -> SlotFrame | None:
        """A consistent copy of the newest frame (None if none written yet)."""
        for _ in range(retries):
            s1 = int(self.buf[SEQ])
            if s1 == 0:
                return None
            if s1 % 2:
                continue
            copy = np.array(self.buf)
            if int(self.buf[SEQ]) != s1:
                continue
            sh = self.shape
            has = copy[HAS : HAS + 4] > 0.5
            return SlotFrame(
                seq=s1 // 2,
                q=copy[self._q],
                source_T=copy[self._src].reshape(sh.S, 4, 4) if has[0] else None,
                cp_pos=copy[self._cp].reshape(sh.P, 3) if has[1] else None,
                dp0=copy[self._dp].reshape(sh.P, 3) if has[2] else None,
                m=copy[self._m] if has[3] else None,
            )
        return None

    def unlink(self) -> None:
        try:
            self.path.unlink()
        except FileNotFoundError:
            pass
