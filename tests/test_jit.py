"""The numba switch and the source-keyed disk cache of :mod:`kssf_qp._jit`."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import time
from pathlib import Path

import pytest

from kssf_qp import _jit

PKG = Path(_jit.__file__).resolve().parent


def _copy_package(dst: Path) -> Path:
    root = dst / "kssf_qp"
    shutil.copytree(PKG, root, ignore=shutil.ignore_patterns("__pycache__", "*.pyc"))
    return root


def _edit(path: Path, old: str, new: str) -> None:
    text = path.read_text()
    assert text.count(old) == 1, (path, old)
    path.write_text(text.replace(old, new))


def test_kernel_module_list_matches_the_sources():
    assert sorted(_jit.KERNEL_MODULES) == _jit.scan_kernel_modules()


def test_only_jit_reads_the_switch():
    readers = [
        p.relative_to(PKG).as_posix() for p in PKG.rglob("*.py")
        if '"KSSF_QP_NO_NUMBA"' in p.read_text()
    ]
    assert readers == ["_jit.py"]


def test_switch_is_read_at_call_time(monkeypatch):
    monkeypatch.setenv(_jit.ENV_DISABLE, "1")
    assert not _jit.enabled()
    assert _jit.kernels("kssf_qp.controllers._finite") is None


@pytest.mark.parametrize(
    ("module", "old", "new"),
    [
        # an inline="always" helper of the kinematics kernel (same module)
        ("robot/kinematics.py", "= 0.0, 0.0, 0.0, 1.0", "= 0.0, 0.0, 0.0, 2.0"),
        # the per-row field formula, compiled into the evasion kernel of another module
        ("field/_numba_kernel.py", "def csf_row(", "def csf_row(  "),
        # a constant frozen into the cascade kernels from the task layer
        ("controllers/tasks/base.py", "CODE_EE_POSE", "CODE_EE_POSE_"),
        # the numba options
        ("_jit.py", '"nogil": True', '"nogil": False'),
    ],
)
def test_editing_compiled_code_changes_the_key(tmp_path, module, old, new):
    root = _copy_package(tmp_path)
    before = _jit.source_key(root)
    assert before == _jit.source_key(PKG)
    _edit(root / module, old, new)
    assert _jit.source_key(root) != before


def test_editing_code_no_kernel_reads_keeps_the_key(tmp_path):
    root = _copy_package(tmp_path)
    before = _jit.source_key(root)
    assert "kssf_qp.cli.main" not in _jit.kernel_sources(root)
    _edit(root / "cli" / "main.py", "The ``kssf-qp`` command line.", "The command line.")
    assert _jit.source_key(root) == before


def test_module_keys_follow_what_each_kernel_compiles(tmp_path):
    """A kernel module's key changes with the modules it compiles in, and only with them."""
    root = _copy_package(tmp_path)
    mods = ("controllers._cascade_kernels", "controllers._clik_kernels",
            "world.human._body_kernels")

    def keys():
        return [_jit.source_key(root, (f"kssf_qp.{m}",)) for m in mods]

    k0 = keys()
    _edit(root / "controllers" / "_pose_kernels.py", "nq = math.sqrt(", "nq = 1.0 * math.sqrt(")
    k1 = keys()
    assert k1[0] != k0[0] and k1[1] != k0[1] and k1[2] == k0[2]
    _edit(root / "world" / "human" / "_body_kernels.py", "def _mm3(", "def _mm3(  ")
    k2 = keys()
    assert k2[:2] == k1[:2] and k2[2] != k1[2]


def test_cache_dir_layout(tmp_path):
    env = {"NUMBA_CACHE_DIR": str(tmp_path)}
    assert _jit.cache_dir("all", "abc", env) == tmp_path / "numba-all-abc"
    # a child process inherits the parent's numba-all-<key> directory: no nesting
    inherited = {"NUMBA_CACHE_DIR": str(tmp_path / "numba-all-old")}
    assert _jit.cache_dir("all", "new", inherited) == tmp_path / "numba-all-new"
    assert _jit.cache_dir("x.y", "abc", {}).name == "numba-x.y-abc"


def test_prune_keeps_current_and_other_modules(tmp_path):
    old = time.time() - 2 * _jit.STALE_AFTER_S
    names = ("numba-a-1", "numba-a-2", "numba-a-3", "numba-b-1")
    for name in names:
        (tmp_path / name).mkdir()
    for name in ("numba-a-1", "numba-a-3", "numba-b-1"):
        os.utime(tmp_path / name, (old, old))
    _jit._prune(tmp_path, "a", "numba-a-3")
    # a-1: stale; a-2: recent (maybe in use); a-3: current; b-1: another module's
    assert sorted(p.name for p in tmp_path.iterdir()) == ["numba-a-2", "numba-a-3", "numba-b-1"]


_INIT = "from kssf_qp import _jit  # noqa: F401\n"
_CALLEE = "from kssf_qp._jit import njit\n\n\n@njit(inline='always')\ndef f(x):\n    return x + 1\n"
_CALLER = (
    "from kssf_qp._jit import njit\nfrom kssf_qp.callee import f\n\n\n"
    "@njit\ndef g(x):\n    return f(x)\n"
)
_RUN = "import os, kssf_qp.caller as c; print(c.g(1), os.environ.get('NUMBA_CACHE_DIR', '-'))"


def _toy_package(tmp_path: Path, keyed: bool) -> Path:
    """A package ``kssf_qp`` with this ``_jit`` and a kernel ``caller.g`` that inlines
    ``callee.f`` from another module; ``keyed`` False: numba's own file-stamped cache."""
    root = tmp_path / "kssf_qp"
    root.mkdir()
    jit = (PKG / "_jit.py").read_text()
    jit = jit.replace('KERNEL_MODULES = (\n', 'KERNEL_MODULES = (\n    "kssf_qp.caller",\n', 1)
    if not keyed:
        for old, new in (("CACHE_DIR = configure_cache()", "CACHE_DIR = None"),
                         ("path = module_cache_dir(f.__module__)", "path = None")):
            assert jit.count(old) == 1
            jit = jit.replace(old, new)
    (root / "_jit.py").write_text(jit)
    (root / "__init__.py").write_text(_INIT)
    (root / "callee.py").write_text(_CALLEE)
    (root / "caller.py").write_text(_CALLER)
    return root


def _run(tmp_path: Path) -> tuple[str, str]:
    env = {k: v for k, v in os.environ.items() if k not in ("NUMBA_CACHE_DIR", _jit.ENV_DISABLE)}
    env["PYTHONPATH"] = str(tmp_path)
    out = subprocess.run([sys.executable, "-c", _RUN], env=env, cwd=tmp_path, check=True,
                         capture_output=True, text=True, timeout=300).stdout.split()
    return out[0], out[1]


@pytest.mark.skipif(not _jit.enabled(), reason="numba disabled (KSSF_QP_NO_NUMBA=1)")
@pytest.mark.parametrize("keyed", [True, False])
def test_edited_inlined_function_is_recompiled(tmp_path, keyed):
    """With the keyed cache an edit of the inlined callee reaches the caller in the next
    process; numba's own cache (keyed on the caller's file) replays the old code."""
    root = _toy_package(tmp_path, keyed)
    first, cache = _run(tmp_path)
    assert first == "2"
    if keyed:
        assert Path(cache).parent == root / "__pycache__"
        # g was cached in its module's directory
        assert [p.parent.parent.name.rsplit("-", 1)[0]
                for p in (root / "__pycache__").rglob("caller.g-*.nbi")] == ["numba-caller"]
    _edit(root / "callee.py", "x + 1", "x + 2")
    second, _ = _run(tmp_path)
    assert second == ("3" if keyed else "2")


@pytest.mark.skipif(not _jit.enabled(), reason="numba disabled (KSSF_QP_NO_NUMBA=1)")
def test_a_cold_cache_is_told_apart_from_a_warm_one(tmp_path, monkeypatch):
    """``cache_is_cold``: True while some kernel module has no index file cached for its
    current sources (the CLI then says that it compiles), False once every one has."""
    import shutil

    monkeypatch.setenv("NUMBA_CACHE_DIR", str(tmp_path))
    _jit.module_cache_dir.cache_clear()
    try:
        assert _jit.cache_is_cold()
        for m in _jit.CORE_MODULES:
            d = _jit.module_cache_dir(m) / "src"
            d.mkdir(parents=True)
            (d / "kernel-1.py311.nbi").write_bytes(b"")
        # the on-demand modules (the field barrier, off in every shipped task) do not count
        assert set(_jit.ON_DEMAND_MODULES) < set(_jit.KERNEL_MODULES)
        none = tmp_path / "no-shared-dir"  # (not the process's real shared cache)
        assert not _jit.cache_is_cold(shared=none)
        assert _jit.cache_is_cold(_jit.KERNEL_MODULES, shared=none)
        # a module that defines kernels only on some installs counts only where it does
        daqp_c = "kssf_qp.controllers.backends._daqp_c"
        shutil.rmtree(_jit.module_cache_dir(daqp_c))
        assert _jit.cache_is_cold(shared=none) == _jit.importlib.import_module(daqp_c).bound()
        monkeypatch.setattr(_jit.importlib.import_module(daqp_c), "bound", lambda: False)
        assert not _jit.cache_is_cold(shared=none)
        shutil.rmtree(_jit.module_cache_dir(_jit.CORE_MODULES[-1]))
        assert _jit.cache_is_cold(shared=none)
        # a module whose kernels use numba.njit directly is cached in the shared ``all``
        # directory, under its file's name: that counts, another module's file does not
        shared = tmp_path / "numba-all-test"
        (shared / "robot_x").mkdir(parents=True)
        stem = _jit.CORE_MODULES[-1].rsplit(".", 1)[-1]
        (shared / "robot_x" / "other_module.f-3.py311.nbi").write_bytes(b"")
        assert _jit.cache_is_cold(shared=shared)
        (shared / "robot_x" / f"{stem}.f-3.py311.nbi").write_bytes(b"")
        assert not _jit.cache_is_cold(shared=shared)
    finally:
        _jit.module_cache_dir.cache_clear()

