"""The layer rules of docs/ARCHITECTURE.md, checked on the package's import statements
(module level and inside functions)."""

from __future__ import annotations

import re
from pathlib import Path

import kssf_qp

PKG = Path(kssf_qp.__file__).resolve().parent

#: imported by every layer; they import only each other
UTILITIES = {"errors", "config_reader", "schema", "_jit", "_sections", "yaml_file", "data"}
#: layer -> the layers it may import besides the utilities (top layers are not listed)
ALLOWED = {
    "field": set(),
    "robot": {"field"},
    "world": {"field"},
    "controllers": {"field", "robot", "world"},
    "sim": {"field", "robot", "world", "controllers"},
    "viz": {"sim"},  # the run-file record (sim.run_file, sim.run_meta)
    "scenario": {"field", "robot", "world", "controllers", "sim", "viz"},
    "sweep": {"field", "robot", "world", "controllers", "sim", "viz", "scenario"},
}
TOP = {"cli", "plots", "reproduce", "bench", "__main__", "__init__"}

_IMPORT = re.compile(r"^\s*(?:from|import)\s+kssf_qp\.(\w+)", re.M)


def _layer(path: Path) -> str:
    rel = path.relative_to(PKG).parts
    return rel[0] if len(rel) > 1 else rel[0][:-3]


def test_every_module_belongs_to_a_known_layer():
    layers = {_layer(p) for p in PKG.rglob("*.py")}
    assert layers <= UTILITIES | set(ALLOWED) | TOP, layers - (UTILITIES | set(ALLOWED) | TOP)


def test_layers_import_only_layers_below():
    bad = []
    for path in sorted(PKG.rglob("*.py")):
        layer = _layer(path)
        if layer in TOP:
            continue
        allowed = UTILITIES if layer in UTILITIES else UTILITIES | ALLOWED[layer]
        for target in set(_IMPORT.findall(path.read_text(encoding="utf-8"))):
            if target != layer and target not in allowed:
                bad.append(f"{path.relative_to(PKG)} imports kssf_qp.{target}")
    assert not bad, "\n".join(bad)
