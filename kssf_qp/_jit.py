"""The switch between the numba-compiled kernels and their numpy references, the numba
options every kernel is compiled with, and a numba disk cache that cannot go stale.

Switch: :func:`enabled` is true when numba is importable and the environment variable
``KSSF_QP_NO_NUMBA`` (:data:`ENV_DISABLE`) is not ``1``. Modules with a compiled and a
numpy implementation ask it (or :func:`kernels`, which imports a kernel module only when
it is true); nothing else in the package reads the variable.

Options: :func:`njit` is ``numba.njit`` with :data:`OPTIONS` (on-disk cache, GIL
released) plus per-kernel extras (``inline="always"``, ``error_model="numpy"``).
:func:`jitable` marks a plain-Python function that kernels call (compiled into them) and
that the numpy references call as it is: one implementation serves both paths.

Cache: numba keys a cached kernel on the source file that defines it, so a kernel that
inlines a function or freezes a constant from another module would load stale machine
code after that module changed. Here a kernel made by :func:`njit` is cached under
``numba-<module>-<key>/``, where ``key`` (:func:`source_key`) hashes the source of its
module and of every package module that one imports names from, transitively (and of
this module). Any edit that can change the compiled code changes the key, and the next
process compiles afresh into a new directory; an edit elsewhere leaves the kernel cached.
Kernels defined with ``numba.njit`` directly go to ``numba-all-<key>/``, the key of all
:data:`KERNEL_MODULES` together (the process-wide ``NUMBA_CACHE_DIR``, set when
``kssf_qp`` is imported, before any kernel exists). The directories live in
``kssf_qp/__pycache__/`` (``~/.cache/kssf-qp/`` if that is not writable, or under a
user-set ``NUMBA_CACHE_DIR``); a module's directories of other keys untouched for a day
are removed. numba itself is imported only by the kernels.
"""

from __future__ import annotations

import functools
import hashlib
import importlib
import importlib.util
import os
import re
import shutil
import sys
import time
from collections.abc import Mapping
from pathlib import Path
from types import ModuleType

ENV_DISABLE = "KSSF_QP_NO_NUMBA"
#: numba options of every kernel: cached on disk, GIL released while it runs.
OPTIONS = {"cache": True, "nogil": True}
#: prefix of the cache directories (``numba-<module>-<key>``)
CACHE_PREFIX = "numba-"
#: a module's directory of another key unmodified for this long [s] is deleted
STALE_AFTER_S = 86400.0

PACKAGE_ROOT = Path(__file__).resolve().parent

_IMPORT = re.compile(
    r"^[ \t]*(?:from[ \t]+(kssf_qp(?:\.\w+)*)[ \t]+import[ \t]+(\([^)]*\)|[^\n]*)"
    r"|import[ \t]+(kssf_qp(?:\.\w+)*))",
    re.M,
)

_NJIT_CALL = re.compile(r"@[ \t]*(?:numba\.)?njit\b|njit\(|@[ \t]*compiled\b|\bcompiled\(")


def enabled() -> bool:
    """True if numba is importable and not disabled by ``KSSF_QP_NO_NUMBA=1`` (read now)."""
    if os.environ.get(ENV_DISABLE, "") == "1":
        return False
    return importlib.util.find_spec("numba") is not None


def kernels(module: str) -> ModuleType | None:
    """The kernel module ``module`` (dotted name), imported, or None when numba is off."""
    return importlib.import_module(module) if enabled() else None


def njit(fn=None, /, **options):
    """``numba.njit`` with :data:`OPTIONS` updated by ``options``, cached in the directory
    of the function's module (:func:`module_cache_dir`); as ``@njit``,
    ``@njit(inline="always")`` or ``njit(f)``."""
    import numba

    decorator = numba.njit(**{**OPTIONS, **options})

    def compile_cached(f):
        path = module_cache_dir(f.__module__)
        if path is None:
            return decorator(f)
        saved = numba.config.CACHE_DIR
        numba.config.CACHE_DIR = str(path)  # read when the dispatcher sets up its cache
        try:
            return decorator(f)
        finally:
            numba.config.CACHE_DIR = saved

    return compile_cached if fn is None else compile_cached(fn)


def compiled(fn):
    """``fn`` compiled by :func:`njit` when the switch is on, else ``fn`` itself: one
    implementation, written in the subset of Python numba compiles, serves the compiled
    path and the ``KSSF_QP_NO_NUMBA=1`` path (as a decorator or ``compiled(f)``)."""
    return njit(fn) if enabled() else fn


def jitable(fn):
    """``fn`` itself, made callable from compiled kernels too when the switch is on
    (``numba.extending.register_jitable``): Python callers run the plain function, a
    kernel compiles it into its own code."""
    if not enabled():
        return fn
    from numba.extending import register_jitable

    return register_jitable(fn)


#: the modules that compile code with numba (a test checks this list against the sources)
KERNEL_MODULES = (
    "kssf_qp.controllers._cascade_kernels",
    "kssf_qp.controllers._clik_kernels",
    "kssf_qp.controllers._finite",
    "kssf_qp.controllers._pose_kernels",
    "kssf_qp.controllers.backends._daqp_c",
    "kssf_qp.controllers.backends._daqp_kernels",
    "kssf_qp.controllers.limits._barrier_kernels",
    "kssf_qp.controllers.limits._distance_rows",
    "kssf_qp.controllers.safety._escape_kernels",
    "kssf_qp.controllers.safety._evasion_kernels",
    "kssf_qp.controllers.safety._recovery_kernels",
    "kssf_qp.field._numba_kernel",
    "kssf_qp.field._numba_moments",
    "kssf_qp.robot._broad_phase_kernels",
    "kssf_qp.robot._distance_kernels",
    "kssf_qp.robot.kinematics",
    "kssf_qp.world._pose_rows",
    "kssf_qp.world.human._body_kernels",
    "kssf_qp.world.human.keypoint_motion",
)
#: kernel modules that only a feature off by default (the field barrier) or on in some
#: tasks only (the escape planner, about 15 s to compile) compiles: the CLI's cold-cache
#: notice does not wait for them (a run that does not use them never caches them)
ON_DEMAND_MODULES = ("kssf_qp.controllers.limits._barrier_kernels",
                     "kssf_qp.controllers.safety._escape_kernels")
#: what :func:`cache_is_cold` checks by default
CORE_MODULES = tuple(m for m in KERNEL_MODULES if m not in ON_DEMAND_MODULES)
#: kernel modules that define kernels only on some installs: module -> its predicate
#: (DAQP's compiled call needs a daqp of a verified struct layout)
CONDITIONAL_MODULES = {"kssf_qp.controllers.backends._daqp_c": "bound"}


def module_file(name: str, root: Path = PACKAGE_ROOT) -> Path | None:
    """The file of package module ``name`` (dotted, starting with the package name) under
    ``root``, or None if there is none."""
    base = os.path.join(str(root.parent), *name.split("."))
    for path in (base + ".py", os.path.join(base, "__init__.py")):
        if os.path.isfile(path):
            return Path(path)
    return None


def _imports(source: str, root: Path) -> set[str]:
    """The package modules ``source`` imports names from (``from a.b import c`` gives
    ``a.b``, and ``a.b.c`` if that is a module; a package's ``__init__`` defines nothing
    a kernel reads unless it is imported from)."""
    out = set()
    for frm, names, imp in _IMPORT.findall(source):
        if frm:
            cands = [frm] + [f"{frm}.{n}" for n in re.findall(r"\w+", names)]
        else:
            cands = [imp]
        out.update(c for c in cands if module_file(c, root) is not None)
    return out


def scan_kernel_modules(root: Path = PACKAGE_ROOT) -> list[str]:
    """Names of the modules under ``root`` (except this one) that call ``njit`` or
    :func:`compiled`."""
    out = []
    for d, _, files in os.walk(root):
        for f in files:
            if f.endswith(".py") and not (d == str(root) and f == "_jit.py"):
                path = os.path.join(d, f)
                with open(path, encoding="utf-8") as fh:
                    if _NJIT_CALL.search(fh.read()):
                        rel = os.path.relpath(path, root.parent)[:-3].split(os.sep)
                        out.append(".".join(rel[:-1] if rel[-1] == "__init__" else rel))
    return sorted(out)


def _read(path: str) -> bytes:
    """A file's bytes (read once per version of the file)."""
    st = os.stat(path)
    return _read_version(path, st.st_mtime_ns, st.st_size)


@functools.cache
def _read_version(path: str, mtime_ns: int, size: int) -> bytes:
    with open(path, "rb") as f:
        return f.read()


def kernel_sources(root: Path = PACKAGE_ROOT, kernels=KERNEL_MODULES) -> dict[str, bytes]:
    """Name -> source bytes of the modules :func:`source_key` hashes: this one, the
    ``kernels`` and every package module they import names from, transitively."""
    todo = [f"{root.name}._jit", *kernels]
    out: dict[str, bytes] = {}
    while todo:
        m = todo.pop()
        path = module_file(m, root)
        if m not in out and path is not None:
            out[m] = _read(str(path))
            todo.extend(_imports(out[m].decode("utf-8"), root))
    return dict(sorted(out.items()))


def source_key(root: Path = PACKAGE_ROOT, kernels=KERNEL_MODULES) -> str:
    """sha256 (hex, 16 digits) of the names and bytes of :func:`kernel_sources` (the key of
    the kernels of the modules ``kernels``)."""
    h = hashlib.sha256()
    for m, src in kernel_sources(root, kernels).items():
        h.update(m.encode() + b"\0" + src + b"\0")
    return h.hexdigest()[:16]


def _writable(path: Path) -> bool:
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError:
        return False
    return os.access(path, os.W_OK)


def _prune(base: Path, tag: str, keep: str) -> None:
    """Delete ``base``'s ``numba-<tag>-*`` directories other than ``keep`` unmodified for
    :data:`STALE_AFTER_S`."""
    now = time.time()
    for d in base.glob(f"{CACHE_PREFIX}{tag}-*"):
        try:
            if d.name != keep and d.is_dir() and now - d.stat().st_mtime > STALE_AFTER_S:
                shutil.rmtree(d, ignore_errors=True)
        except OSError:
            pass


def cache_dir(tag: str, key: str, env: Mapping[str, str] = os.environ) -> Path:
    """Where the kernels of ``tag`` (a module name or ``all``) of source key ``key`` are
    cached (see the module docstring); a ``NUMBA_CACHE_DIR`` that is already a ``numba-*``
    directory (set by a parent process) counts as its parent."""
    user = env.get("NUMBA_CACHE_DIR", "")
    if user:
        base = Path(user)
        if base.name.startswith(CACHE_PREFIX):
            base = base.parent
    else:
        base = PACKAGE_ROOT / "__pycache__"
        if not _writable(base):
            base = Path(env.get("XDG_CACHE_HOME") or Path.home() / ".cache") / "kssf-qp"
    return base / f"{CACHE_PREFIX}{tag}-{key}"


def _prepare(tag: str, key: str) -> Path:
    path = cache_dir(tag, key)
    if _writable(path.parent):
        _prune(path.parent, tag, path.name)
    return path


@functools.cache
def module_cache_dir(module: str) -> Path | None:
    """The cache directory of the kernels of package module ``module`` (None for a module
    outside the package)."""
    if module_file(module) is None:
        return None
    tag = module.split(".", 1)[1] if "." in module else module
    return _prepare(tag, source_key(PACKAGE_ROOT, (module,)))


def _has_index(d: Path | None, pattern: str) -> bool:
    return d is not None and d.is_dir() and any(d.rglob(pattern))


def cache_is_cold(modules=CORE_MODULES, shared: Path | None = None) -> bool:
    """True when numba is on and some kernel module of ``modules`` (default: all but
    :data:`ON_DEMAND_MODULES`; one of :data:`CONDITIONAL_MODULES` only where it defines
    kernels) has nothing cached for
    its current sources (the next process that runs it compiles: seconds per module, a few
    minutes for all of them on a slow machine). A module's index files are in its own
    directory (kernels made by :func:`njit`) or, named after the module's file, in the
    shared ``all`` directory ``shared`` (default: the process's, :data:`CACHE_DIR`; kernels
    defined with ``numba.njit`` directly)."""
    if not enabled():
        return False
    shared = Path(CACHE_DIR) if shared is None and CACHE_DIR is not None else shared
    for m in modules:
        d = module_cache_dir(m)
        if d is None:
            continue
        if _has_index(d, "*.nbi") or _has_index(shared, f"{m.rsplit('.', 1)[-1]}.*.nbi"):
            continue
        if m in CONDITIONAL_MODULES and not getattr(importlib.import_module(m),
                                                    CONDITIONAL_MODULES[m])():
            continue  # it defines no kernel on this install: nothing to cache
        return True
    return False


def configure_cache() -> Path | None:
    """Point numba's process-wide disk cache at the ``all`` directory of the current
    sources (no-op when numba is off); returns the directory."""
    if not enabled():
        return None
    path = _prepare("all", source_key())
    os.environ["NUMBA_CACHE_DIR"] = str(path)
    numba = sys.modules.get("numba")
    if numba is not None:  # imported before kssf_qp: its config was read already
        numba.config.CACHE_DIR = str(path)
    return path


CACHE_DIR = configure_cache()
