"""Coefficient libraries (Remark 3.3): a safety field saved to and loaded from disk.

File format, version 1
----------------------
An uncompressed numpy ``.npz`` archive (a zip of ``.npy`` arrays, read with
``allow_pickle=False``; any file name is kept as given) with exactly these keys:

=================  ==============  ===================================================
key                dtype / shape   meaning
=================  ==============  ===================================================
``format``         str ()          ``"kssf-qp.field-library"``
``version``        int64 ()        ``1``
``unit``           str ()          length unit of every array, always ``"m"``
``weighting``      str ()          ``"triangle"`` (eq. 8, 1/N) or ``"area"``
``gamma``          float64 ()      eq. 1's gamma [m^2/s], ``> 0``
``m1``             float64 (3,)    ``E[r_s]`` [m]
``cov``            float64 (3, 3)  ``E[(r_s - m1)(r_s - m1)^T]`` [m^2] (symmetric)
``k3``             float64 (3,)    ``E[|r_s - m1|^2 (r_s - m1)]`` [m^3]
``M2``             float64 (3, 3)  ``E[r_s r_s^T]`` [m^2] (= cov + m1 m1^T)
``m3``             float64 (3,)    ``E[|r_s|^2 r_s]`` [m^3]
``n_triangles``    int64 ()        kept triangles N (the 1/N of eq. 8)
``n_dropped``      int64 ()        degenerate triangles dropped from the source mesh
``area``           float64 ()      kept surface area [m^2]
``bounding_radius``float64 ()      ``max |vertex - m1|`` [m]
``mesh_hash``      str ()          :func:`mesh_hash` of ``vertices`` / ``faces``
``vertices``       float64 (V, 3)  kept mesh, body frame [m]
``faces``          int64 (N, 3)    kept triangles
=================  ==============  ===================================================

The field is rebuilt from the centred moments ``m1, cov, k3`` (the evaluation form), so
a save/load round trip is bit-exact. ``M2`` and ``m3`` are there for other readers and
are checked against the centred ones on load. Loading a file that is missing, not an
npz archive, of another format or version, with missing keys, wrong shapes, non-finite
numbers or a mesh that does not match its hash raises
:class:`~kssf_qp.errors.LibraryFormatError`. Extra keys are ignored (forward-compatible
additions must bump the version only when they change the meaning of existing keys).
"""

from __future__ import annotations

import hashlib
import zipfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from kssf_qp.errors import LibraryFormatError
from kssf_qp.field.moments import WEIGHTINGS, SurfaceMoments

FORMAT = "kssf-qp.field-library"
VERSION = 1
UNIT = "m"
KEYS = (
    "format", "version", "unit", "weighting", "gamma", "m1", "cov", "k3", "M2", "m3",
    "n_triangles", "n_dropped", "area", "bounding_radius", "mesh_hash", "vertices", "faces",
)  # fmt: skip


def mesh_hash(vertices: np.ndarray, faces: np.ndarray) -> str:
    """SHA-256 (hex) of a mesh: ``b"kssf-mesh-v1"``, V and F as little-endian int64,
    then ``vertices`` as little-endian float64 and ``faces`` as little-endian int64."""
    v = np.ascontiguousarray(vertices, dtype="<f8")
    f = np.ascontiguousarray(faces, dtype="<i8")
    h = hashlib.sha256(b"kssf-mesh-v1")
    h.update(np.array([v.shape[0], f.shape[0]], dtype="<i8").tobytes())
    h.update(v.tobytes())
    h.update(f.tobytes())
    return h.hexdigest()


@dataclass(frozen=True)
class LibraryContents:
    """What a library file holds: the moments (kept mesh included), gamma, the hash."""

    moments: SurfaceMoments
    gamma: float
    mesh_hash: str


def write_library(path, moments: SurfaceMoments, gamma: float, hash_hex: str) -> Path:
    """Write a version-1 library to ``path`` (exact name, no suffix added)."""
    path = Path(path)
    arrays = {
        "format": np.array(FORMAT),
        "version": np.array(VERSION, dtype=np.int64),
        "unit": np.array(UNIT),
        "weighting": np.array(moments.weighting),
        "gamma": np.array(float(gamma)),
        "m1": np.asarray(moments.m1, dtype=np.float64),
        "cov": np.asarray(moments.cov, dtype=np.float64),
        "k3": np.asarray(moments.k3, dtype=np.float64),
        "M2": np.asarray(moments.M2, dtype=np.float64),
        "m3": np.asarray(moments.m3, dtype=np.float64),
        "n_triangles": np.array(moments.n_triangles, dtype=np.int64),
        "n_dropped": np.array(moments.n_dropped, dtype=np.int64),
        "area": np.array(float(moments.area)),
        "bounding_radius": np.array(float(moments.bounding_radius)),
        "mesh_hash": np.array(hash_hex),
        "vertices": np.asarray(moments.vertices, dtype=np.float64),
        "faces": np.asarray(moments.faces, dtype=np.int64),
    }
    try:
        with open(path, "wb") as fh:
            np.savez(fh, **arrays)
    except OSError as exc:
        raise LibraryFormatError(f"cannot write field library {path}: {exc}") from None
    return path


def _get(data, key: str, shape: tuple | None, kind: str, path: Path) -> np.ndarray:
    a = data[key]
    if a.dtype.kind not in kind:
        raise LibraryFormatError(
            f"{path}: key {key!r} must have dtype kind {kind!r}, got {a.dtype}"
        )
    if shape is not None and a.shape != shape:
        raise LibraryFormatError(f"{path}: key {key!r} must have shape {shape}, got {a.shape}")
    if a.dtype.kind == "f" and not np.isfinite(a).all():
        raise LibraryFormatError(f"{path}: key {key!r} has non-finite values")
    return a


def read_library(path) -> LibraryContents:
    """Read and check a library written by :func:`write_library`."""
    path = Path(path)
    if not path.is_file():
        raise LibraryFormatError(f"field library {path} does not exist (or is not a file)")
    try:
        with np.load(path, allow_pickle=False) as npz:
            data = {k: npz[k] for k in npz.files}
    except (OSError, ValueError, zipfile.BadZipFile, EOFError) as exc:
        raise LibraryFormatError(
            f"{path} is not a kssf-qp field library (not a readable .npz archive: {exc})"
        ) from None
    if "format" not in data or str(data["format"]) != FORMAT:
        raise LibraryFormatError(
            f"{path}: not a kssf-qp field library (format key must be {FORMAT!r}, got "
            f"{str(data['format']) if 'format' in data else 'none'!r})"
        )
    if "version" not in data:
        raise LibraryFormatError(f"{path}: missing key 'version'")
    version = data["version"]
    if version.shape != () or version.dtype.kind not in "iu" or int(version) != VERSION:
        raise LibraryFormatError(
            f"{path}: unknown library version {version.tolist()!r}; this build reads version "
            f"{VERSION}"
        )
    missing = [k for k in KEYS if k not in data]
    if missing:
        raise LibraryFormatError(
            f"{path}: missing keys {missing} (version {VERSION} needs {list(KEYS)})"
        )
    unit = str(_get(data, "unit", (), "U", path))
    if unit != UNIT:
        raise LibraryFormatError(f"{path}: unit must be {UNIT!r}, got {unit!r}")
    weighting = str(_get(data, "weighting", (), "U", path))
    if weighting not in WEIGHTINGS:
        raise LibraryFormatError(
            f"{path}: weighting must be one of {list(WEIGHTINGS)}, got {weighting!r}"
        )
    gamma = float(_get(data, "gamma", (), "f", path))
    if not gamma > 0:
        raise LibraryFormatError(f"{path}: gamma must be > 0, got {gamma}")
    m1 = _get(data, "m1", (3,), "f", path)
    cov = _get(data, "cov", (3, 3), "f", path)
    k3 = _get(data, "k3", (3,), "f", path)
    M2 = _get(data, "M2", (3, 3), "f", path)
    m3 = _get(data, "m3", (3,), "f", path)
    n_tri = int(_get(data, "n_triangles", (), "iu", path))
    n_drop = int(_get(data, "n_dropped", (), "iu", path))
    area = float(_get(data, "area", (), "f", path))
    radius = float(_get(data, "bounding_radius", (), "f", path))
    hash_hex = str(_get(data, "mesh_hash", (), "U", path))
    verts = _get(data, "vertices", None, "f", path)
    faces = _get(data, "faces", None, "iu", path)
    if verts.ndim != 2 or verts.shape[1] != 3 or faces.ndim != 2 or faces.shape[1] != 3:
        raise LibraryFormatError(
            f"{path}: vertices and faces must be (V, 3) and (N, 3), got "
            f"{verts.shape}, {faces.shape}"
        )
    if faces.shape[0] != n_tri or n_tri < 1 or n_drop < 0 or area <= 0 or radius < 0:
        raise LibraryFormatError(
            f"{path}: inconsistent counts: n_triangles={n_tri}, faces {faces.shape[0]}, "
            f"n_dropped={n_drop}, area={area}, bounding_radius={radius}"
        )
    if faces.size and (faces.min() < 0 or faces.max() >= verts.shape[0]):
        raise LibraryFormatError(f"{path}: faces index past the {verts.shape[0]} vertices")
    if mesh_hash(verts, faces) != hash_hex:
        raise LibraryFormatError(
            f"{path}: the stored mesh does not match its mesh_hash (corrupt file?)"
        )
    moments = SurfaceMoments(
        weighting=weighting,
        m1=np.array(m1, dtype=np.float64),
        cov=np.array(cov, dtype=np.float64),
        k3=np.array(k3, dtype=np.float64),
        area=area,
        n_triangles=n_tri,
        n_dropped=n_drop,
        bounding_radius=radius,
        vertices=np.array(verts, dtype=np.float64),
        faces=np.array(faces, dtype=np.intp),
    )
    scale = max(1.0, float(np.abs(M2).max()), float(np.abs(m3).max()))
    if np.abs(moments.M2 - M2).max() > 1e-9 * scale or np.abs(moments.m3 - m3).max() > 1e-9 * scale:
        raise LibraryFormatError(f"{path}: raw moments M2/m3 disagree with the centred m1/cov/k3")
    return LibraryContents(moments, gamma, hash_hex)
