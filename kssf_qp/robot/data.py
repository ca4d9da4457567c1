"""Locating the robot models of the ``example-robot-data`` wheel.

The wheel installs its data as ``<site-packages>/cmeel.prefix/share/example-robot-data/robots``
(there is no importable Python module). URDFs there reference meshes as
``package://example-robot-data/robots/...``; Pinocchio resolves such URIs against a list of
*package dirs*, each the folder that *contains* ``example-robot-data`` (here ``.../share``).

Nothing here is copied into the repository: every path is resolved at run time, and a missing
wheel gives a :class:`~kssf_qp.errors.RobotDataError` that says what to install.
"""

from __future__ import annotations

import os
import site
import sys
import sysconfig
from functools import lru_cache
from pathlib import Path

from kssf_qp.errors import RobotDataError

#: Environment variable that, when set, points straight at a ``robots`` folder (tests, or an
#: unusual install); it takes precedence over the search of the Python install.
ROBOTS_DIR_ENV = "KSSF_QP_ROBOTS_DIR"

_RELATIVE = Path("cmeel.prefix") / "share" / "example-robot-data" / "robots"
_INSTALL_HINT = "install it with `pip install example-robot-data`"


def _candidate_roots() -> list[Path]:
    """Folders that may hold ``cmeel.prefix``: site-packages of this interpreter, in order."""
    roots: list[str] = []
    for key in ("purelib", "platlib"):
        p = sysconfig.get_paths().get(key)
        if p:
            roots.append(p)
    try:
        roots.extend(site.getsitepackages())
    except AttributeError:  # virtualenvs built with old tools
        pass
    user = site.getusersitepackages() if hasattr(site, "getusersitepackages") else None
    if user:
        roots.append(user)
    roots.extend(p for p in sys.path if p)
    seen: set[str] = set()
    out: list[Path] = []
    for r in roots:
        if r not in seen:
            seen.add(r)
            out.append(Path(r))
    return out


@lru_cache(maxsize=8)
def _find_robots_dir(env_value: str | None) -> Path:
    if env_value:
        p = Path(env_value).expanduser()
        if not p.is_dir():
            raise RobotDataError(
                f"{ROBOTS_DIR_ENV}={env_value!r} is not a directory; unset it to search the "
                f"installed example-robot-data wheel, or {_INSTALL_HINT}"
            )
        return p.resolve()
    searched = []
    for root in _candidate_roots():
        cand = root / _RELATIVE
        searched.append(str(cand))
        if cand.is_dir():
            return cand.resolve()
    raise RobotDataError(
        "example-robot-data not found (looked for "
        f"{_RELATIVE} under: {', '.join(searched[:6])}{' ...' if len(searched) > 6 else ''}); "
        f"{_INSTALL_HINT}"
    )


def robots_dir() -> Path:
    """The ``.../share/example-robot-data/robots`` folder of the installed wheel.

    Honours ``$KSSF_QP_ROBOTS_DIR`` when set. Raises :class:`RobotDataError` when missing.
    """
    return _find_robots_dir(os.environ.get(ROBOTS_DIR_ENV) or None)


def package_dirs() -> list[str]:
    """Package dirs for Pinocchio so that ``package://example-robot-data/robots/X`` resolves.

    That URI is looked up as ``<dir>/example-robot-data/robots/X``, so the dir is the parent of
    ``example-robot-data`` (the wheel's ``share`` folder).
    """
    return [str(robots_dir().parent.parent)]


def resolve_robot_file(relative: str, *, what: str = "file") -> Path:
    """Absolute path of ``relative`` (e.g. ``baxter_description/urdf/baxter.urdf``).

    ``relative`` is interpreted relative to :func:`robots_dir`; an absolute path is accepted
    as is. Raises :class:`RobotDataError` naming the path and the robots folder if missing.
    """
    rel = Path(relative)
    path = rel if rel.is_absolute() else robots_dir() / rel
    if not path.is_file():
        raise RobotDataError(
            f"{what} {relative!r} not found (resolved to {path}); paths are relative to the "
            f"example-robot-data robots folder {robots_dir()}; if that is incomplete, "
            f"{_INSTALL_HINT}"
        )
    return path


def resolve_package_uri(uri: str) -> Path:
    """Resolve ``package://example-robot-data/robots/...`` (or a plain path) to a file path."""
    prefix = "package://"
    if uri.startswith(prefix):
        rest = uri[len(prefix) :]
        for d in package_dirs():
            cand = Path(d) / rest
            if cand.exists():
                return cand
        raise RobotDataError(f"cannot resolve {uri!r} under package dirs {package_dirs()}")
    return Path(uri)
