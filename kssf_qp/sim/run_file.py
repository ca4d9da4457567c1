"""The run file ``run.npz``: its array list, the validated record :class:`RunData`, save, load.

A run is one numpy ``.npz`` archive holding the arrays of :data:`RUN_ARRAYS` (the one list
of what a run file contains; the simulator fills exactly these, the viewer and the plots
read them) and a JSON string ``meta`` (:mod:`kssf_qp.sim.run_meta`). Shapes use T samples,
n joints, A arms, S sources and P control points. Units: seconds, metres, radians,
microseconds for ``tick_us``. ``dp0`` is the evasive displacement of eq. 11 (summed over
sources) in the world frame; its unit is the inverse of the field's (s/m^4 for gamma in
m^2/s), the viewer uses only its direction and relative length.

Validation happens where the record is built (:meth:`RunData.from_arrays`, hence also on
:func:`save_run` and :func:`load_run`): a missing array, an inconsistent shape or a
non-finite value where none is allowed raises :class:`~kssf_qp.errors.ConfigError` whose
path names the array (``run.q``). Arrays marked ``nan`` may hold NaN ("not applicable",
or "not measured on this tick"; ``dp0``/``cp_pos`` NaN rows draw no arrow), never +-inf.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Any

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


@dataclass(frozen=True)
class ArraySpec:
    """One array of a run file: name, shape (symbols T, n, A, S, P or integers), kind
    (``"float"``, ``"int"`` or ``"bool"``), whether NaN is allowed, and what it holds."""

    name: str
    shape: tuple[str | int, ...]
    kind: str
    nan: bool
    doc: str


#: The arrays of a run file, in this order (docs/ARCHITECTURE.md, "run file", lists them).
RUN_ARRAYS: tuple[ArraySpec, ...] = (
    ArraySpec("t", ("T",), "float", False, "time of the sample [s], strictly increasing"),
    ArraySpec("q", ("T", "n"), "float", False, "joint positions the command was computed from"),
    ArraySpec("qdot", ("T", "n"), "float", False, "commanded joint velocities [rad/s | m/s]"),
    ArraySpec("m", ("T", "A"), "float", True, "relaxation scalar per arm, in [0, 1]"),
    ArraySpec("sf", ("T", "A"), "float", True, "safety index SF = sum |dp0| per arm"),
    ArraySpec("ee_pos_err", ("T", "A"), "float", True, "end-effector distance to the task [m]"),
    ArraySpec("ee_rot_err", ("T", "A"), "float", True, "end-effector rotation error [rad]"),
    ArraySpec("ee_pos", ("T", "A", 3), "float", True, "end-effector position, world [m]"),
    ArraySpec("ee_pos_des", ("T", "A", 3), "float", True, "task position, world [m]"),
    ArraySpec("d_human", ("T",), "float", True, "smallest distance to any human source [m]"),
    ArraySpec("d_obstacle", ("T",), "float", True, "smallest distance to any obstacle [m]"),
    ArraySpec("d_self", ("T",), "float", True, "smallest arm-arm distance [m]"),
    ArraySpec("d_source", ("T", "S"), "float", True,
              "distance to each source [m] (NaN: a 'self' source or not measured)"),
    ArraySpec("tick_us", ("T",), "float", True, "wall time of the control tick [us]"),
    ArraySpec("stopped", ("T",), "bool", False, "protective stop (qdot = 0) on this tick"),
    ArraySpec("nonfinite", ("T",), "bool", False, "the controller returned a non-finite qdot"),
    ArraySpec("slack", ("T",), "float", True,
              "largest slack the hard safety rows needed on this tick (0: all held)"),
    ArraySpec("fallback", ("T",), "bool", False,
              "the solve with safety rows failed; the last command, scaled, was sent"),
    ArraySpec("constraint_rows", ("T",), "int", False, "hard safety rows in this tick's QP"),
    ArraySpec("escape", ("T",), "bool", False,
              "the escape planner's motion was sent instead of the command"),
    ArraySpec("source_T", ("T", "S", 4, 4), "float", False, "true pose T_wl of each source"),
    ArraySpec("dp0", ("T", "P", 3), "float", True, "evasive displacement per control point"),
    ArraySpec("cp_pos", ("T", "P", 3), "float", True, "control point positions, world [m]"),
)

#: Names of :data:`RUN_ARRAYS`, in order.
ARRAY_NAMES: tuple[str, ...] = tuple(a.name for a in RUN_ARRAYS)

#: The array that defines each size symbol (checked first, so that a mismatch is reported
#: on the array that disagrees with it).
SIZE_SOURCES = {"T": "t", "n": "q", "A": "m", "S": "source_T", "P": "dp0"}

#: Keys the ``meta`` JSON must hold for the viewer and plots (the run file also carries
#: ``robot_yaml``, ``joint_names``, ``period_s``, ``controller``, ``task``, ``q_min``,
#: ``q_max``, ``qdot_max``, ``stops``; they are optional here).
META_KEYS = ("arms", "sources", "control_points")


@dataclass(frozen=True)
class RunData:
    """A validated run: one read-only array per entry of :data:`RUN_ARRAYS` plus ``meta``."""

    t: np.ndarray
    q: np.ndarray
    qdot: np.ndarray
    m: np.ndarray
    sf: np.ndarray
    ee_pos_err: np.ndarray
    ee_rot_err: np.ndarray
    ee_pos: np.ndarray
    ee_pos_des: np.ndarray
    d_human: np.ndarray
    d_obstacle: np.ndarray
    d_self: np.ndarray
    d_source: np.ndarray
    tick_us: np.ndarray
    stopped: np.ndarray
    nonfinite: np.ndarray
    slack: np.ndarray
    fallback: np.ndarray
    constraint_rows: np.ndarray
    escape: np.ndarray
    source_T: np.ndarray
    dp0: np.ndarray
    cp_pos: np.ndarray
    meta: dict[str, Any] = field(default_factory=dict)

    # ---- derived, read from meta -------------------------------------------------------
    @property
    def n_samples(self) -> int:
        return int(self.t.shape[0])

    @property
    def arrays(self) -> dict[str, np.ndarray]:
        """The arrays by name, in the order of :data:`ARRAY_NAMES`."""
        return {k: getattr(self, k) for k in ARRAY_NAMES}

    @property
    def arms(self) -> list[ArmMeta]:
        return parse_arms(self.meta.get("arms", []), self.m.shape[1])

    @property
    def sources(self) -> list[SourceMeta]:
        return parse_sources(self.meta.get("sources", []), self.source_T.shape[1])

    @property
    def control_points(self) -> list[ControlPointMeta]:
        return parse_control_points(
            self.meta.get("control_points", []), self.cp_pos.shape[1], self.arms
        )

    @property
    def qdot_max(self) -> np.ndarray | None:
        """(n,) joint speed limits [rad/s] if the run's meta holds ``qdot_max``, else None."""
        v = self.meta.get("qdot_max")
        if v is None:
            return None
        arr = np.asarray(v, dtype=float).reshape(-1)
        if arr.shape != (self.q.shape[1],) or not np.all(np.isfinite(arr)):
            raise ConfigError(
                "run.meta.qdot_max",
                f"must be {self.q.shape[1]} finite numbers, got shape {arr.shape}",
            )
        return arr

    @property
    def period_s(self) -> float | None:
        """The control period [s] from meta, or None when the run does not say."""
        p = self.meta.get("period_s")
        return float(p) if isinstance(p, int | float) and p > 0 else None

    @property
    def label(self) -> str:
        return str(self.meta.get("controller", "run"))

    # ---- construction -----------------------------------------------------------------
    @classmethod
    def from_arrays(cls, arrays: dict[str, Any], meta: dict[str, Any] | str) -> RunData:
        """Build and validate a run from a mapping of arrays and its meta (dict or JSON)."""
        if isinstance(meta, str | bytes):
            try:
                meta = json.loads(meta)
            except json.JSONDecodeError as exc:
                raise ConfigError("run.meta", f"is not valid JSON: {exc}") from exc
        if not isinstance(meta, dict):
            raise ConfigError("run.meta", f"must be a JSON object, got {type(meta).__name__}")
        missing = [k for k in ARRAY_NAMES if k not in arrays]
        if missing:
            raise ConfigError(
                "run", f"missing arrays {missing}; a run file holds {list(ARRAY_NAMES)}"
            )
        missing_meta = [k for k in META_KEYS if k not in meta]
        if missing_meta:
            raise ConfigError(
                "run.meta", f"missing keys {missing_meta}; meta holds {list(META_KEYS)}"
            )
        sizes: dict[str, int] = {}
        first = [s for s in RUN_ARRAYS if s.name in SIZE_SOURCES.values()]
        rest = [s for s in RUN_ARRAYS if s.name not in SIZE_SOURCES.values()]
        done = {s.name: _check(s, np.asarray(arrays[s.name]), sizes) for s in first + rest}
        checked = {k: done[k] for k in ARRAY_NAMES}
        t = checked["t"]
        if t.shape[0] < 1:
            raise ConfigError("run.t", "must hold at least one sample, got 0")
        if np.any(np.diff(t) <= 0):
            raise ConfigError("run.t", "must be strictly increasing")
        rec = cls(**checked, meta=meta)
        # parse once so that malformed meta fails here, not in the viewer
        _ = rec.arms, rec.sources, rec.control_points, rec.qdot_max
        return rec

    def save(self, path: str | Path) -> Path:
        """Write the run as ``.npz`` (the format above); returns the path written."""
        path = Path(path)
        np.savez_compressed(path, meta=np.array(json.dumps(self.meta)), **self.arrays)
        return path if path.suffix == ".npz" else path.with_name(path.name + ".npz")


def save_run(path: str | Path, arrays: dict[str, Any], meta: dict[str, Any]) -> Path:
    """Validate ``arrays`` + ``meta`` as a run and write it as ``.npz``; returns the path."""
    return RunData.from_arrays(arrays, meta).save(path)


def load_run(path: str | Path) -> RunData:
    """Read and validate a ``run.npz`` file."""
    path = Path(path)
    if not path.is_file():
        raise ConfigError(str(path), "run file not found")
    try:
        with np.load(path, allow_pickle=False) as z:
            arrays = {k: z[k] for k in z.files}
    except (OSError, ValueError) as exc:
        raise ConfigError(str(path), f"cannot be read as a .npz run file: {exc}") from exc
    if "meta" not in arrays:
        raise ConfigError(f"{path}:meta", "missing; a run file holds a JSON string 'meta'")
    meta = str(arrays.pop("meta"))
    return RunData.from_arrays(arrays, meta)


def as_run(run: RunData | dict | str | Path) -> RunData:
    """Accept a RunData, a path to ``run.npz`` or a dict of arrays with a ``meta`` entry."""
    if isinstance(run, RunData):
        return run
    if isinstance(run, str | Path):
        return load_run(run)
    if isinstance(run, dict):
        if "meta" not in run:
            raise ConfigError("run.meta", "missing; a run dict holds its arrays and 'meta'")
        return RunData.from_arrays({k: v for k, v in run.items() if k != "meta"}, run["meta"])
    raise ConfigError(
        "run", f"must be a RunData, a run.npz path or a dict, got {type(run).__name__}"
    )


def _check(spec: ArraySpec, x: np.ndarray, sizes: dict[str, int]) -> np.ndarray:
    """``x`` checked against ``spec`` (binding the size symbols on first use), read-only."""
    key = spec.name
    where = f"run.{key}"
    if not np.issubdtype(x.dtype, np.number) and x.dtype != bool:
        raise ConfigError(where, f"must be numeric, got dtype {x.dtype}")
    if x.ndim != len(spec.shape):
        raise ConfigError(where, f"must have {len(spec.shape)} dimensions, got shape {x.shape}")
    for axis, (dim, got) in enumerate(zip(spec.shape, x.shape, strict=True)):
        want = dim if isinstance(dim, int) else sizes.setdefault(dim, got)
        if got != want:
            shape = "(" + ",".join(str(d) for d in spec.shape) + ")"
            if axis == 0 and dim == "T":
                raise ConfigError(where, f"must have T={want} rows like run.t, got {got}")
            raise ConfigError(where, f"must have shape {shape} with {dim}={want}, got {x.shape}")
    if spec.kind == "bool":
        x = x.astype(bool)
    elif spec.kind == "int":
        if not (np.issubdtype(x.dtype, np.integer) or x.dtype == bool):
            raise ConfigError(where, f"must hold integers, got dtype {x.dtype}")
        x = x.astype(np.int64)
    else:
        x = np.ascontiguousarray(x, dtype=float)
        if spec.nan:
            if np.any(np.isinf(x)):
                raise ConfigError(where, "must not hold +-inf (NaN marks 'not applicable')")
        elif not np.all(np.isfinite(x)):
            bad = np.argwhere(~np.isfinite(x))[0]
            raise ConfigError(where, f"must be finite, got {x[tuple(bad)]} at {tuple(bad)}")
    x.setflags(write=False)
    return x


if tuple(f.name for f in fields(RunData)) != (*ARRAY_NAMES, "meta"):  # one list, kept in step
    raise ImportError("RunData's fields must be RUN_ARRAYS' names followed by meta")
