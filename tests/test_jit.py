"""The numba switch and the source-keyed disk cache of :mod:`kssf_qp._jit`."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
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


def test_cache_dir_layout(tmp_path):
    assert _jit.cache_dir("abc", {"NUMBA_CACHE_DIR": str(tmp_path)}) == tmp_path / "numba-abc"
    # a child process inherits the parent's numba-<key> directory: no nesting
    inherited = {"NUMBA_CACHE_DIR": str(tmp_path / "numba-old")}
    assert _jit.cache_dir("new", inherited) == tmp_path / "numba-new"
    assert _jit.cache_dir("abc", {}).name == "numba-abc"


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
        jit = jit.replace("CACHE_DIR = configure_cache()", "CACHE_DIR = None")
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
        assert any(Path(cache).rglob("caller.g-*.nbi"))  # g was cached there
    _edit(root / "callee.py", "x + 1", "x + 2")
    second, _ = _run(tmp_path)
    assert second == ("3" if keyed else "2")
