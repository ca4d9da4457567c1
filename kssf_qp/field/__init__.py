"""The kinetostatic safety field (paper sec. 2): off-line moments, on-line evaluation.

Public API (docs/ARCHITECTURE.md)::

    SafetyField.from_mesh / from_file / box / load, .value, .gradient,
        .evasive_displacement, .gamma_lower_bound, .save
    FieldBank(fields).evaluate(index, r, v) -> FieldEvaluation(value, gradient, valid, bound_ok)
    to_local(T_wl, v_o_w, omega_w, r_w, v_w) -> LocalPoint(r, v)      (eqs. 3-4)
    gradient_reversal_speed(field, r, direction=None) -> speed above which grad CSF
        points toward the source (``reversal``)

Modules: ``moments`` (closed-form surface moments, O(N)), ``evaluate`` (the on-line
formulas), ``safety_field``, ``bank`` (+ ``_numba_kernel``), ``frames``, ``library``
(file format), ``reversal`` (gradient reversal speed), ``mesh_io`` (trimesh),
``mesh_check``, ``shapes``, ``elementary`` (eq. 1).
"""

from kssf_qp.field.bank import FieldBank, FieldEvaluation
from kssf_qp.field.elementary import elementary_field
from kssf_qp.field.frames import LocalPoint, to_local
from kssf_qp.field.moments import WEIGHTINGS, SurfaceMoments, surface_moments
from kssf_qp.field.reversal import gradient_reversal_speed
from kssf_qp.field.safety_field import SafetyField

__all__ = [
    "WEIGHTINGS",
    "FieldBank",
    "FieldEvaluation",
    "LocalPoint",
    "SafetyField",
    "SurfaceMoments",
    "elementary_field",
    "gradient_reversal_speed",
    "surface_moments",
    "to_local",
]
