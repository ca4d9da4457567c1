"""Protective-stop kinds and messages (``controllers/stops.py``)."""

from __future__ import annotations

import pytest

from kssf_qp.controllers.stops import Stop, StopReason

#: every message text the controllers log, with its kind and detail
MESSAGES = [
    ("invalid source human/forearm_left", StopReason.INVALID_SOURCE, "human/forearm_left"),
    ("stale source box", StopReason.STALE_SOURCE, "box"),
    ("non-finite kinematics", StopReason.NONFINITE_KINEMATICS, ""),
    ("non-finite task data on level 2", StopReason.NONFINITE_TASK_DATA, "on level 2"),
    ("non-finite constraint rows", StopReason.NONFINITE_CONSTRAINT_ROWS, ""),
    ("non-finite target left", StopReason.NONFINITE_TARGET, "left"),
    ("non-finite evasion", StopReason.NONFINITE_EVASION, ""),
    ("solver", StopReason.SOLVER, ""),
    ("solver: level 1 MaxIterReached", StopReason.SOLVER, "level 1 MaxIterReached"),
    ("non-finite qdot", StopReason.NONFINITE_QDOT, ""),
    ("tick overrun 5210 us > 4000 us", StopReason.TICK_OVERRUN, "5210 us > 4000 us"),
    ("Cartesian repulsion has 9 rows, the kinematics 2 control points", StopReason.OTHER,
     "Cartesian repulsion has 9 rows, the kinematics 2 control points"),
]


@pytest.mark.parametrize(("message", "kind", "detail"), MESSAGES)
def test_message_round_trip(message, kind, detail):
    stop = Stop.parse(message)
    assert stop == Stop(kind, detail)
    assert stop.message == message


def test_every_kind_has_a_message():
    assert {kind for _, kind, _ in MESSAGES} == set(StopReason)


@pytest.mark.parametrize("message", ["solverx", "solver level 1", "non-finite",
                                     "stale sources x", "tick"])
def test_text_of_no_kind_is_other(message):
    """Near misses of a kind's words are not that kind."""
    assert Stop.parse(message) == Stop(StopReason.OTHER, message)
    assert Stop.parse(message).message == message
