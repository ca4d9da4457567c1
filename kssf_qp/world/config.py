"""Build danger sources from the ``sources:`` list of a task file (what YAML gives).

Each entry is a mapping with a ``type``: ``box`` (:meth:`BoxSource.from_config`), ``mesh``
(:meth:`MeshSource.from_config`) or ``human`` (:meth:`HumanSource.from_config`, one
source per body box). ``gamma``, ``weighting`` and ``kinetic`` are the task's field
defaults; a source's own ``kinetic`` key overrides the default (the human's default is
the static field unless ``human_kinetic`` says otherwise, as in the paper's sec. 4.3).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from kssf_qp.errors import ConfigError
from kssf_qp.world._checks import as_str, join
from kssf_qp.world.box import BoxSource
from kssf_qp.world.human.human_source import HumanSource
from kssf_qp.world.mesh_source import MeshSource
from kssf_qp.world.source import Source

SOURCE_TYPES = ("box", "mesh", "human")


def sources_from_config(
    cfg: Sequence[Mapping[str, Any]],
    path: str,
    gamma: float,
    weighting: str = "triangle",
    kinetic: bool = True,
    human_kinetic: bool = False,
    base_dir: str | Path | None = None,
) -> tuple[list[Source], list[HumanSource]]:
    """All sources of the list ``cfg`` (at YAML ``path``), and the humans among them.

    Returns ``(sources, humans)``: ``sources`` flat (a human contributes its eight part
    sources), ``humans`` the :class:`HumanSource` objects (for ``true_boxes`` and viz).
    Source names must be unique.
    """
    if not isinstance(cfg, Sequence) or isinstance(cfg, str):
        raise ConfigError(path, f"must be a list of source mappings, got {cfg!r}")
    sources: list[Source] = []
    humans: list[HumanSource] = []
    for i, sc in enumerate(cfg):
        where = join(path, i)
        if not isinstance(sc, Mapping):
            raise ConfigError(where, f"must be a mapping with a 'type' key, got {sc!r}")
        kind = as_str(sc.get("type"), join(where, "type"), SOURCE_TYPES)
        if kind == "box":
            sources.append(BoxSource.from_config(sc, where, gamma, weighting, kinetic))
        elif kind == "mesh":
            sources.append(MeshSource.from_config(sc, where, gamma, weighting, kinetic, base_dir))
        else:
            h = HumanSource.from_config(sc, where, gamma, weighting, human_kinetic, base_dir)
            humans.append(h)
            sources.extend(h.sources)
    seen: dict[str, int] = {}
    for j, s in enumerate(sources):
        if s.name in seen:
            raise ConfigError(path, f"duplicate source name {s.name!r}; names must be unique")
        seen[s.name] = j
    return sources, humans
