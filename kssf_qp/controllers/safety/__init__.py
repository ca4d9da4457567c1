"""The safety front end the field-based controllers share (they are in the parent package).

Each tick, in this order (:class:`~kssf_qp.controllers.safety.front.SafetyFront`):
the fail-safe screens the sources (``failsafe.py``: tracker rules, protective stops), the
evasion turns the field into displacements and the evasive joint velocity (``evasion.py``,
compiled in ``_evasion_kernels.py``; eqs. 3-4, 2, 6, 11-12), the relaxation scalar m
follows from SF (``relaxation.py``, figs. 9-10), and the end-effector references come from
the targets, holds and the task recovery (``references.py``, ``recovery.py``).
"""

from kssf_qp.controllers.safety.evasion import Evasion, EvasionResult
from kssf_qp.controllers.safety.failsafe import FailSafe, ScreenedSources
from kssf_qp.controllers.safety.front import Front, SafetyFront
from kssf_qp.controllers.safety.recovery import ArmRecovery
from kssf_qp.controllers.safety.references import EEReferences, EERefs
from kssf_qp.controllers.safety.relaxation import Relaxation

__all__ = [
    "ArmRecovery",
    "EEReferences",
    "EERefs",
    "Evasion",
    "EvasionResult",
    "FailSafe",
    "Front",
    "Relaxation",
    "SafetyFront",
    "ScreenedSources",
]
