"""Why a tick ended in a protective stop: :class:`StopReason` (the kinds) and
:class:`Stop` (a kind with its detail, e.g. which source or which level).

Every controller reports a stop through ``failsafe.FailSafe``; its ``ControlOutput``
carries both the kind (``stop_reason``) and the message (``reason``,
:attr:`Stop.message`), the text logs, run files and metrics keep. The message of a kind
is its value followed by the detail (``"stale source human/forearm_left"``, ``"tick
overrun 5210 us > 4000 us"``; the solver's detail after a colon: ``"solver: level 1
MaxIterReached"``). :meth:`Stop.parse` reads a message back into its kind.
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


class Stop(NamedTuple):
    """One protective stop: its kind and the detail its message adds (may be empty)."""

    reason: StopReason
    detail: str = ""

    @property
    def message(self) -> str:
        """The log text: the kind's value, then the detail (after ``": "`` for SOLVER)."""
        if not self.detail:
            return self.reason.value
        sep = ": " if self.reason is StopReason.SOLVER else " "
        return f"{self.reason.value}{sep}{self.detail}"

    @classmethod
    def parse(cls, message: str) -> Stop:
        """The stop whose :attr:`message` is ``message`` (the longest kind that prefixes
        it); ValueError for a message of no kind."""
        for kind in sorted(StopReason, key=lambda k: -len(k.value)):
            v = kind.value
            if message == v:
                return cls(kind)
            sep = ": " if kind is StopReason.SOLVER else " "
            if message.startswith(v + sep):
                return cls(kind, message[len(v) + len(sep):])
        raise ValueError(f"not a protective-stop message: {message!r}")
