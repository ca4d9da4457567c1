"""Link meshes -> safety fields, cached on disk as coefficient libraries.

Building a link's field is O(N) in its triangles (eq. 8; a Baxter visual link has 10-40 k),
so each field is built once and saved with :meth:`SafetyField.save` under

    <cache dir>/link_fields/<key>.npz
    key = sha256(mesh vertex+face bytes, gamma, weighting, CACHE_VERSION)

The cache dir is ``$KSSF_QP_CACHE`` if set, else ``~/.cache/kssf-qp``. A later start with the
same mesh, gamma and weighting loads the library instead (no rebuild); a file that cannot be
read back (:class:`LibraryFormatError`) is rebuilt and overwritten; an unwritable cache
only warns. :class:`LinkFieldCache`
counts ``hits`` and ``builds`` so callers and tests can see which happened.
"""

from __future__ import annotations

import hashlib
import os
import warnings
from pathlib import Path

from kssf_qp.errors import LibraryFormatError
from kssf_qp.robot.link_meshes import LinkMesh

CACHE_ENV = "KSSF_QP_CACHE"
#: Bump when the meaning of a cached library changes (invalidates old entries).
CACHE_VERSION = "1"


def default_cache_dir() -> Path:
    """``$KSSF_QP_CACHE`` or ``~/.cache/kssf-qp``."""
    env = os.environ.get(CACHE_ENV)
    if env:
        return Path(env).expanduser()
    return Path.home() / ".cache" / "kssf-qp"


def field_key(mesh: LinkMesh, gamma: float, weighting: str) -> str:
    """Cache key of the field of ``mesh`` with ``gamma`` [m/s * m] and ``weighting``."""
    h = hashlib.sha256()
    h.update(mesh.digest().encode())
    h.update(f"|gamma={float(gamma)!r}|weighting={weighting}|v{CACHE_VERSION}".encode())
    return h.hexdigest()


class LinkFieldCache:
    """Disk cache of link fields. ``hits`` / ``builds`` count loads and fresh builds."""

    def __init__(self, directory: str | Path | None = None):
        self.directory = Path(directory) if directory is not None else default_cache_dir()
        self.hits = 0
        self.builds = 0

    def path_for(self, key: str) -> Path:
        return self.directory / "link_fields" / f"{key}.npz"

    def get(self, mesh: LinkMesh, gamma: float, weighting: str):
        """The SafetyField of ``mesh``: loaded from the cache, else built and stored."""
        from kssf_qp.field import SafetyField  # the field layer; imported when first needed

        key = field_key(mesh, gamma, weighting)
        path = self.path_for(key)
        if path.is_file():
            try:
                f = SafetyField.load(path)
            except (LibraryFormatError, OSError, ValueError):
                f = None  # unreadable or stale entry: rebuild below
            if f is not None and float(f.gamma) == float(gamma) and f.weighting == weighting:
                self.hits += 1
                return f
        f = SafetyField.from_mesh(mesh.vertices, mesh.faces, gamma, weighting=weighting)
        self.builds += 1
        try:
            path.parent.mkdir(parents=True, exist_ok=True)
            tmp = path.with_name(f"{key}.{os.getpid()}.tmp.npz")
            f.save(tmp)
            os.replace(tmp, path)
        except OSError as exc:  # a read-only cache must not stop a run: warn, go on uncached
            warnings.warn(
                f"cannot write the link-field cache {path.parent}: {exc.strerror or exc}; "
                f"set ${CACHE_ENV} to a writable folder to avoid rebuilding next time",
                RuntimeWarning,
                stacklevel=2,
            )
        return f
