"""Output paths of a command (``--out DIR``, ``--record FILE``, ...), checked before it runs.

A simulation can take minutes; a path that cannot be written must fail at once, in one line
that names the option, not in a traceback after the run. Nothing is left behind here: the
check walks up to the first folder that exists and creates and removes a file in it (a
permission test alone passes for root on folders nobody can write into, such as /proc).
"""

from __future__ import annotations

import os
import tempfile
from pathlib import Path

from kssf_qp.errors import ConfigError


def _creatable(path: Path, option: str) -> None:
    """``path`` (absent) could be created: its first existing ancestor is a writable folder."""
    parent = path.absolute().parent
    while not parent.exists():
        parent = parent.parent
    if not parent.is_dir():
        raise ConfigError(option, f"cannot create {path}: {parent} is a file, not a folder")
    if not _writable_folder(parent):
        raise ConfigError(option, f"cannot create {path}: folder {parent} is not writable")


def _writable_folder(folder: Path) -> bool:
    """A file can be created in ``folder`` (tried: created and removed at once)."""
    try:
        fd, name = tempfile.mkstemp(prefix=".kssf-qp-write-test-", dir=folder)
    except OSError:
        return False
    os.close(fd)
    try:
        os.unlink(name)
    except OSError:
        pass
    return True


def check_out_dir(path: Path | None, option: str) -> None:
    """``path`` is a folder (existing or to be created) the run may write into."""
    if path is None:
        return
    if path.exists():
        if not path.is_dir():
            raise ConfigError(option, f"{path} exists and is not a folder; give a folder "
                                      "(existing or new) for the outputs")
        if not _writable_folder(path):
            raise ConfigError(option, f"folder {path} is not writable")
        return
    _creatable(path, option)


def check_out_file(path: Path | None, option: str) -> None:
    """``path`` is a file (existing, to be replaced, or new) the run may write."""
    if path is None:
        return
    if path.is_dir():
        raise ConfigError(option, f"{path} is a folder; give a file name")
    if path.exists():
        if not _writable_file(path):
            raise ConfigError(option, f"file {path} is not writable")
        return
    _creatable(path, option)


def _writable_file(path: Path) -> bool:
    """The existing file ``path`` can be opened for writing (tried without truncating it:
    a permission test alone passes for root on files nobody can write, such as /proc's)."""
    try:
        fd = os.open(path, os.O_WRONLY)
    except OSError:
        return False
    os.close(fd)
    return True


def new_folder(path: Path) -> Path | None:
    """The folder of the file ``path`` if it does not exist yet (writing the file creates
    it, with any missing folders above it), else None."""
    parent = Path(path).parent
    return None if parent.exists() else parent


def wrote(path: Path, created: Path | None) -> str:
    """The line that reports a written file, naming the folder its writing created."""
    return f"wrote {path}" + (f" (created the folder {created})" if created else "")


def write_reported(path: Path, write, *args) -> None:
    """Call ``write(path, *args)`` (which writes the file ``path``, creating its folder)
    and report it, naming the folder it created (:func:`wrote`)."""
    created = new_folder(path)
    write(path, *args)
    print(wrote(path, created))


def write_text(path: Path, text: str) -> None:
    """Write ``text`` to the file ``path`` (creating its folder) and report it."""

    def write(p: Path, t: str) -> None:
        p.parent.mkdir(parents=True, exist_ok=True)
        p.write_text(t)

    write_reported(path, write, text)
