"""A recorded run (``run.npz``) as a validated, typed record for the viewer and the plots.

The file format is the one of ``docs/ARCHITECTURE.md`` (section *kssf_qp.sim: run file*):
arrays ``t (T,)``, ``q (T,n)``, ``qdot (T,n)``, ``m (T,A)``, ``sf (T,A)``,
``ee_pos_err (T,A)``, ``ee_rot_err (T,A)``, ``ee_pos (T,A,3)``, ``d_human (T,)``,
``d_obstacle (T,)``, ``d_self (T,)``, ``tick_us (T,)``, ``stopped (T,)``,
``source_T (T,S,4,4)``, ``dp0 (T,P,3)``, ``cp_pos (T,P,3)`` and a JSON string ``meta``.

Units: seconds, metres, radians, microseconds for ``tick_us``. ``dp0`` is the evasive
displacement of eq. 11 (summed over sources) in the world frame; its unit is the inverse
of the field's (s/m^4 for gamma in m^2/s), the viewer only uses its direction and
relative length.

Validation happens here, where the record is built: missing keys, inconsistent shapes and
non-finite values where they are not allowed raise :class:`~kssf_qp.errors.ConfigError`
whose ``path`` names the array (``run.q``). ``d_*`` may hold NaN (not applicable),
``dp0``/``cp_pos`` may hold NaN rows (no arrow drawn); ``t``, ``q`` and ``source_T`` must
be finite.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from kssf_qp.errors import ConfigError

#: Arrays of a run file, in the order of docs/ARCHITECTURE.md.
RUN_ARRAYS = (
    "t",
    "q",
    "qdot",
    "m",
    "sf",
    "ee_pos_err",
    "ee_rot_err",
    "ee_pos",
    "d_human",
    "d_obstacle",
    "d_self",
    "tick_us",
    "stopped",
    "source_T",
    "dp0",
    "cp_pos",
)

#: Keys the ``meta`` JSON must hold for the viewer and plots (the run file also carries
#: ``robot_yaml``, ``joint_names``, ``period_s``, ``controller``, ``task``; they are optional
#: here and only used as labels).
META_KEYS = ("arms", "sources", "control_points")


@dataclass(frozen=True)
class SourceGeometry:
    """Geometry of one danger source in its body frame l [m].

    ``kind`` is ``"box"`` (``size`` (3,) full edge lengths, centred at the origin) or
    ``"mesh"`` (``vertices`` (V,3), ``faces`` (F,3) int).
    """

    kind: str
    size: np.ndarray | None = None
    vertices: np.ndarray | None = None
    faces: np.ndarray | None = None


@dataclass(frozen=True)
class SourceMeta:
    """One danger source of a run: name, kind (``obstacle|human|self``) and geometry."""

    name: str
    kind: str
    geometry: SourceGeometry | None


@dataclass(frozen=True)
class ArmMeta:
    """One arm: its name, end-effector frame and (when known) the indices of its joints in q."""

    name: str
    ee_frame: str | None = None
    joint_idx: tuple[int, ...] = ()


@dataclass(frozen=True)
class ControlPointMeta:
    """One control point: its name and the index of its arm in ``RunData.arms`` (-1: none)."""

    name: str
    arm_index: int = -1


@dataclass(frozen=True)
class RunData:
    """A validated run. Shapes: T samples, n joints, A arms, S sources, P control points."""

    t: np.ndarray  # (T,) [s]
    q: np.ndarray  # (T,n) [rad | m]
    qdot: np.ndarray  # (T,n) [rad/s | m/s]
    m: np.ndarray  # (T,A) relaxation scalar in [0, 1]
    sf: np.ndarray  # (T,A) safety index SF = sum |dp0|
    ee_pos_err: np.ndarray  # (T,A) [m]
    ee_rot_err: np.ndarray  # (T,A) [rad]
    ee_pos: np.ndarray  # (T,A,3) [m] world
    d_human: np.ndarray  # (T,) [m], NaN where not applicable
    d_obstacle: np.ndarray  # (T,) [m]
    d_self: np.ndarray  # (T,) [m]
    tick_us: np.ndarray  # (T,) [us]
    stopped: np.ndarray  # (T,) bool
    source_T: np.ndarray  # (T,S,4,4) T_wl of each source
    dp0: np.ndarray  # (T,P,3) world
    cp_pos: np.ndarray  # (T,P,3) [m] world
    meta: dict[str, Any] = field(default_factory=dict)

    # ---- derived, read from meta -------------------------------------------------------
    @property
    def n_samples(self) -> int:
        return int(self.t.shape[0])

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
        missing = [k for k in RUN_ARRAYS if k not in arrays]
        if missing:
            raise ConfigError(
                "run", f"missing arrays {missing}; a run file holds {list(RUN_ARRAYS)}"
            )
        missing_meta = [k for k in META_KEYS if k not in meta]
        if missing_meta:
            raise ConfigError(
                "run.meta", f"missing keys {missing_meta}; meta holds {list(META_KEYS)}"
            )
        a = {k: np.asarray(arrays[k]) for k in RUN_ARRAYS}
        t = _float(a, "t", 1)
        T = t.shape[0]
        if T < 1:
            raise ConfigError("run.t", "must hold at least one sample, got 0")
        if np.any(np.diff(t) <= 0):
            raise ConfigError("run.t", "must be strictly increasing")
        q = _float(a, "q", 2, T)
        n = q.shape[1]
        m = _float(a, "m", 2, T, allow_nan=True)
        A = m.shape[1]
        source_T = _float(a, "source_T", 4, T)
        if source_T.shape[2:] != (4, 4):
            raise ConfigError("run.source_T", f"must have shape (T,S,4,4), got {source_T.shape}")
        dp0 = _float(a, "dp0", 3, T, allow_nan=True)
        cp_pos = _float(a, "cp_pos", 3, T, allow_nan=True)
        if dp0.shape[2] != 3 or cp_pos.shape != dp0.shape:
            raise ConfigError(
                "run.dp0",
                f"dp0 and cp_pos must both have shape (T,P,3), got {dp0.shape} and {cp_pos.shape}",
            )
        rec = cls(
            t=t,
            q=q,
            qdot=_float(a, "qdot", 2, T, shape=(T, n)),
            m=m,
            sf=_float(a, "sf", 2, T, shape=(T, A), allow_nan=True),
            ee_pos_err=_float(a, "ee_pos_err", 2, T, shape=(T, A), allow_nan=True),
            ee_rot_err=_float(a, "ee_rot_err", 2, T, shape=(T, A), allow_nan=True),
            ee_pos=_float(a, "ee_pos", 3, T, shape=(T, A, 3), allow_nan=True),
            d_human=_float(a, "d_human", 1, T, allow_nan=True),
            d_obstacle=_float(a, "d_obstacle", 1, T, allow_nan=True),
            d_self=_float(a, "d_self", 1, T, allow_nan=True),
            tick_us=_float(a, "tick_us", 1, T, allow_nan=True),
            stopped=_bool(a, "stopped", T),
            source_T=source_T,
            dp0=dp0,
            cp_pos=cp_pos,
            meta=meta,
        )
        # parse once so that malformed meta fails here, not in the viewer
        _ = rec.arms, rec.sources, rec.control_points, rec.qdot_max
        return rec

    def save(self, path: str | Path) -> Path:
        """Write the run as ``run.npz`` (the format above); returns the path."""
        path = Path(path)
        arrays = {k: getattr(self, k) for k in RUN_ARRAYS}
        np.savez_compressed(path, meta=np.array(json.dumps(self.meta)), **arrays)
        return path if path.suffix == ".npz" else path.with_name(path.name + ".npz")


def as_run(run: RunData | dict | str | Path) -> RunData:
    """Accept a RunData, a path to ``run.npz`` or a dict of arrays with a ``meta`` entry
    (what ``kssf_qp.sim.simulator.load_run`` returns)."""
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


def load_run(path: str | Path) -> RunData:
    """Read and validate a ``run.npz`` file (see the module docstring)."""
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


# ---- meta parsing ---------------------------------------------------------------------


def parse_geometry(g: Any, where: str) -> SourceGeometry | None:
    """Parse a source geometry given as any of

    ``{"type": "box", "size": [sx, sy, sz]}``, ``{"box": [sx, sy, sz]}``,
    ``["box", [sx, sy, sz]]``, ``{"type": "mesh", "vertices": [[x,y,z],...],
    "faces": [[i,j,k],...]}``, ``["mesh", vertices, faces]`` or
    ``{"type": "mesh", "path": FILE, "scale": s}`` (read with trimesh). ``None`` -> None.
    """
    if g is None:
        return None
    if isinstance(g, list | tuple) and g:
        if g[0] == "box" and len(g) == 2:
            g = {"type": "box", "size": g[1]}
        elif g[0] == "mesh" and len(g) == 3:
            g = {"type": "mesh", "vertices": g[1], "faces": g[2]}
    if isinstance(g, dict) and "type" not in g and "box" in g:
        g = {"type": "box", "size": g["box"]}
    if not isinstance(g, dict) or g.get("type") not in ("box", "mesh"):
        raise ConfigError(
            where,
            "must be a box {'type': 'box', 'size': [sx, sy, sz]} or a mesh "
            "{'type': 'mesh', 'vertices': ..., 'faces': ...} / {'type': 'mesh', 'path': ...}, "
            f"got {str(g)[:80]}",
        )
    if g["type"] == "box":
        size = np.asarray(g.get("size", g.get("size_xyz")), dtype=float).reshape(-1)
        if size.shape != (3,) or not np.all(np.isfinite(size)) or np.any(size <= 0):
            raise ConfigError(f"{where}.size", f"must be 3 finite numbers > 0 [m], got {size}")
        return SourceGeometry("box", size=size)
    if "path" in g:
        import trimesh

        try:
            mesh = trimesh.load(g["path"], force="mesh")
        except Exception as exc:  # trimesh raises many kinds
            raise ConfigError(f"{where}.path", f"cannot read mesh {g['path']!r}: {exc}") from exc
        vertices = np.asarray(mesh.vertices, dtype=float) * float(g.get("scale", 1.0))
        faces = np.asarray(mesh.faces, dtype=np.int64)
    else:
        vertices = np.asarray(g.get("vertices"), dtype=float)
        faces = np.asarray(g.get("faces"), dtype=np.int64)
    if vertices.ndim != 2 or vertices.shape[1] != 3 or not np.all(np.isfinite(vertices)):
        raise ConfigError(f"{where}.vertices", f"must be (V,3) finite, got {vertices.shape}")
    if faces.ndim != 2 or faces.shape[1] != 3 or faces.size == 0:
        raise ConfigError(f"{where}.faces", f"must be (F,3) with F >= 1, got {faces.shape}")
    if faces.min() < 0 or faces.max() >= len(vertices):
        raise ConfigError(f"{where}.faces", f"indices must be in [0, {len(vertices)})")
    return SourceGeometry("mesh", vertices=vertices, faces=faces)


def parse_sources(items: Any, n_sources: int) -> list[SourceMeta]:
    """Parse ``meta["sources"]``: one entry per column of ``source_T`` (S entries)."""
    if not isinstance(items, list) or len(items) != n_sources:
        raise ConfigError(
            "run.meta.sources",
            f"must be a list of {n_sources} entries (one per source_T column), got "
            f"{len(items) if isinstance(items, list) else type(items).__name__}",
        )
    out = []
    for i, s in enumerate(items):
        where = f"run.meta.sources[{i}]"
        if not isinstance(s, dict) or "name" not in s:
            raise ConfigError(where, "must be an object with 'name', 'kind', 'geometry'")
        kind = str(s.get("kind", "obstacle"))
        if kind not in ("obstacle", "human", "self"):
            raise ConfigError(f"{where}.kind", f"must be obstacle|human|self, got {kind!r}")
        geo = s.get("geometry")
        if isinstance(geo, str):  # {"geometry": "box", "size": [...]} (simulator's form)
            geo = {**{k: v for k, v in s.items() if k not in ("name", "kind")}, "type": geo}
            if geo["type"] == "mesh" and "vertices" not in geo and "path" not in geo:
                geo = None  # mesh data not in the run file: drawn as a small marker
        out.append(SourceMeta(str(s["name"]), kind, parse_geometry(geo, f"{where}.geometry")))
    return out


def parse_arms(items: Any, n_arms: int) -> list[ArmMeta]:
    """Parse ``meta["arms"]``: names or objects ``{name, ee_frame, joint_idx}`` (A entries)."""
    if not isinstance(items, list) or len(items) != n_arms:
        raise ConfigError("run.meta.arms", f"must be a list of {n_arms} arms (one per column of m)")
    out = []
    for i, a in enumerate(items):
        if isinstance(a, str):
            out.append(ArmMeta(a))
        elif isinstance(a, dict) and "name" in a:
            idx = a.get("joint_idx", ())
            try:
                joint_idx = tuple(int(j) for j in idx)
            except (TypeError, ValueError) as exc:
                raise ConfigError(
                    f"run.meta.arms[{i}].joint_idx", f"must be a list of ints, got {idx}"
                ) from exc
            out.append(ArmMeta(str(a["name"]), a.get("ee_frame"), joint_idx))
        else:
            raise ConfigError(f"run.meta.arms[{i}]", "must be a name or {'name': ...}")
    return out


def parse_control_points(items: Any, n_points: int, arms: list[ArmMeta]) -> list[ControlPointMeta]:
    """Parse ``meta["control_points"]``: names or objects ``{name, arm}`` (P entries)."""
    if not isinstance(items, list) or len(items) != n_points:
        raise ConfigError(
            "run.meta.control_points",
            f"must be a list of {n_points} entries (one per cp_pos column)",
        )
    names = [a.name for a in arms]
    out = []
    for i, c in enumerate(items):
        if isinstance(c, str):
            # a bare name: the single arm, or the one arm whose name appears in it
            hits = [k for k, name in enumerate(names) if name and name in c]
            out.append(
                ControlPointMeta(c, 0 if len(arms) == 1 else (hits[0] if len(hits) == 1 else -1))
            )
        elif isinstance(c, dict) and "name" in c:
            arm = c.get("arm")
            if arm is None:
                idx = 0 if len(arms) == 1 else -1
            elif arm in names:
                idx = names.index(arm)
            else:
                raise ConfigError(
                    f"run.meta.control_points[{i}].arm", f"must be one of {names}, got {arm!r}"
                )
            out.append(ControlPointMeta(str(c["name"]), idx))
        else:
            raise ConfigError(f"run.meta.control_points[{i}]", "must be a name or {'name': ...}")
    return out


# ---- array checks ---------------------------------------------------------------------


def _float(
    a: dict[str, np.ndarray],
    key: str,
    ndim: int,
    T: int | None = None,
    shape: tuple[int, ...] | None = None,
    allow_nan: bool = False,
) -> np.ndarray:
    x = a[key]
    if not np.issubdtype(x.dtype, np.number) and x.dtype != bool:
        raise ConfigError(f"run.{key}", f"must be numeric, got dtype {x.dtype}")
    x = np.ascontiguousarray(x, dtype=float)
    if x.ndim != ndim:
        raise ConfigError(f"run.{key}", f"must have {ndim} dimensions, got shape {x.shape}")
    if T is not None and x.shape[0] != T:
        raise ConfigError(f"run.{key}", f"must have T={T} rows like run.t, got {x.shape[0]}")
    if shape is not None and x.shape != shape:
        raise ConfigError(f"run.{key}", f"must have shape {shape}, got {x.shape}")
    if allow_nan:
        if np.any(np.isinf(x)):
            raise ConfigError(f"run.{key}", "must not hold +-inf (NaN marks 'not applicable')")
    elif not np.all(np.isfinite(x)):
        bad = np.argwhere(~np.isfinite(x))[0]
        raise ConfigError(f"run.{key}", f"must be finite, got {x[tuple(bad)]} at {tuple(bad)}")
    x.setflags(write=False)
    return x


def _bool(a: dict[str, np.ndarray], key: str, T: int) -> np.ndarray:
    x = np.asarray(a[key])
    if x.shape != (T,):
        raise ConfigError(f"run.{key}", f"must have shape ({T},), got {x.shape}")
    x = x.astype(bool)
    x.setflags(write=False)
    return x
