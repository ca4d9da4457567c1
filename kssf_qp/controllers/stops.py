"""Why a tick ended in a protective stop: :class:`StopReason` (the kinds) and
:class:`Stop` (a kind with its detail, e.g. which source or which level).

Every controller reports a stop through ``failsafe.FailSafe``; its ``ControlOutput``
carries both the kind (``stop_reason``) and the message (``reason``,
:attr:`Stop.message`), the text logs, run files and metrics keep. The message of a kind
is its value followed by the detail (``"stale source human/forearm_left"``, ``"tick
overrun 5210 us > 4000 us"``; the solver's detail after a colon: ``"solver: level 1
MaxIterReached"``). :meth:`Stop.parse` reads a message back into its kind; a message of
no kind is ``OTHER`` (its detail is the whole text), so a controller that reports a
failure only as text still stops, never raises.
"""

from __future__ import annotations

import enum
from typing import NamedTuple


class StopReason(enum.Enum):
    """The kinds of protective stop (the value is the message's leading words)."""

    INVALID_SOURCE = "invalid source"  # the tracker marked a source invalid
    STALE_SOURCE = "stale source"  # non-finite source data older than the timeout
    NONFINITE_KINEMATICS = "non-finite kinematics"  # q, or the numbers pinv uses
    NONFINITE_TASK_DATA = "non-finite task data"  # a task's rows on a cascade level
    NONFINITE_CONSTRAINT_ROWS = "non-finite constraint rows"
    NONFINITE_TARGET = "non-finite target"  # an end-effector target
    NONFINITE_EVASION = "non-finite evasion"
    SOLVER = "solver"  # a QP level did not solve
    NONFINITE_QDOT = "non-finite qdot"
    TICK_OVERRUN = "tick overrun"  # the tick exceeded its time budget
    OTHER = ""  # described by its detail only


class Stop(NamedTuple):
    """One protective stop: its kind and the detail its message adds (may be empty)."""

    reason: StopReason
    detail: str = ""

    @property
    def message(self) -> str:
        """The log text: the kind's value, then the detail (after ``": "`` for SOLVER)."""
        if not self.detail or self.reason is StopReason.OTHER:
            return self.detail or self.reason.value
        sep = ": " if self.reason is StopReason.SOLVER else " "
        return f"{self.reason.value}{sep}{self.detail}"

    @classmethod
    def parse(cls, message: str) -> Stop:
        """The stop whose :attr:`message` is ``message`` (the longest kind that prefixes
        it; ``OTHER`` with the whole text if none does)."""
        for kind in sorted(StopReason, key=lambda k: -len(k.value)):
            if kind is StopReason.OTHER:
                continue
            v = kind.value
            if message == v:
                return cls(kind)
            sep = ": " if kind is StopReason.SOLVER else " "
            if message.startswith(v + sep):
                return cls(kind, message[len(v) + len(sep):])
        return cls(StopReason.OTHER, message)
