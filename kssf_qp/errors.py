"""The project's exceptions: one base class, one subclass per kind of bad input.

Every input error raised by ``kssf_qp`` is a :class:`KssfError`. Messages say what was
wrong and what is allowed; configuration errors name the key path
(``tasks.ee_left.gain: must be > 0, got -1``). Input that is accepted but suspicious gives
a :class:`KssfWarning` (through :mod:`warnings`).
"""

from __future__ import annotations


class KssfError(Exception):
    """Base class of every error the package raises on bad input."""


class MeshError(KssfError):
    """A mesh that cannot define a safety field (empty, degenerate, non-finite, bad indices)."""


class MeshFileError(MeshError):
    """A mesh file that is missing or cannot be read as a triangle mesh."""


class FieldInputError(KssfError):
    """Bad arguments to a field evaluation: wrong shapes, non-finite numbers, bad gamma."""


class LibraryFormatError(KssfError):
    """A coefficient-library file of unknown version, with missing keys or bad values."""


class ConfigError(KssfError):
    """A bad configuration value. ``path`` is the dotted key path in the YAML file."""

    def __init__(self, path: str, message: str):
        self.path = path
        self.message = message
        super().__init__(f"{path}: {message}" if path else message)


class RobotDataError(KssfError):
    """Robot model data that cannot be found or loaded (e.g. example-robot-data missing)."""


class SolverError(KssfError):
    """A QP backend that is unknown or unavailable."""


class StateError(KssfError):
    """A robot state (q, qdot) of the wrong shape or with non-finite entries."""


class KssfWarning(UserWarning):
    """Input that is accepted but probably not what was meant (an open mesh, a source that
    overlaps the robot at t = 0, an arm without redundancy for its task). The message is
    one line that names the file and key path, like a :class:`ConfigError`'s."""
