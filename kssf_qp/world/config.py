"""Build danger sources from the ``sources:`` list of a task file (what YAML gives).

Each entry is a mapping with a ``type``: ``box`` (:meth:`BoxSource.from_config`), ``mesh``
(:meth:`MeshSource.from_config`) or ``human`` (:meth:`HumanSource.from_config`, one
source per body box). ``gamma``, ``weighting`` and ``kinetic`` are the task's field
defaults; a source's own ``kinetic`` key overrides the default (the human's default is
the static field unless ``human_kinetic`` says otherwise, as in the paper's sec. 4.3).

:data:`EXAMPLE_YAML` shows every kind (it is parsed and built by the tests). Poses are
``{position: [x, y, z] m, rpy: [roll, pitch, yaw] rad}`` (URDF convention); motion types
are ``static``, ``constant_twist``, ``linear_trapezoid``, ``waypoints``
(:func:`~kssf_qp.world.motion.motion_from_config`); human motions are ``static``,
``script``, ``csv`` (:meth:`~kssf_qp.world.human.human_source.HumanSource.from_config`).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from kssf_qp.config_reader import join
from kssf_qp.errors import ConfigError
from kssf_qp.world._checks import as_str
from kssf_qp.world.box import BoxSource
from kssf_qp.world.human.human_source import HumanSource
from kssf_qp.world.mesh_source import MeshSource
from kssf_qp.world.source import Source

SOURCE_TYPES = ("box", "mesh", "human")

#: A ``sources:`` list using every source kind and motion type.
EXAMPLE_YAML = """\
sources:
  - type: box                      # the virtual forearm of the paper's experiment #2
    name: virtual_forearm
    kind: obstacle                 # obstacle | human | self
    size: [0.08, 0.08, 0.26]       # [m], box frame x, y, z
    kinetic: true                  # false: static field (eq. 7)
    motion:
      type: linear_trapezoid
      pose: {position: [0.9, -0.4, 0.3], rpy: [0.0, 1.5708, 0.0]}
      direction: [-1.0, 0.0, 0.0]  # or goal: [x, y, z]
      distance: 0.4                # [m]
      v_max: 0.5                   # [m/s]
      a_max: 1.0                   # [m/s^2]
      t_start: 1.0                 # [s]
  - type: box
    name: spinning_box
    size: [0.2, 0.2, 0.2]
    motion: {type: constant_twist, pose: {position: [0.5, 0.5, 0.5]},
             v: [0.0, -0.05, 0.0], omega: [0.0, 0.0, 0.5], t0: 0.0}
  - type: box
    name: shuttle
    size: [0.1, 0.3, 0.1]
    motion:
      type: waypoints
      poses: [{position: [0.4, 0.6, 0.4]}, {position: [0.4, 0.2, 0.4], rpy: [0, 0, 1.0]}]
      times: [1.0, 3.0]            # [s], each segment rest-to-rest (trapezoid)
      accel_fraction: 0.25
  - type: box
    name: table
    size: [1.0, 0.8, 0.05]
    motion: {type: static, pose: {position: [0.6, 0.0, -0.05]}}
  - type: human
    name: human                    # parts: human.head, human.torso, human.forearm_right, ...
    body: {stature_m: 1.75}        # sizes: {forearm_right: [0.08, 0.08, 0.26]}
    placement: {position: [1.3, 0.0, -0.9], rpy: [0.0, 0.0, 3.1416]}
    motion:
      type: script                 # positions in the human frame (x forward, y left, z up)
      keypoints:
        wrist_right: [{t: 1.0, position: [0.0, -0.18, 0.85]}, {t: 2.5, position: [0.45, -0.2, 1.2]}]
        hand_right: [{t: 1.0, position: [0.0, -0.18, 0.66]}, {t: 2.5, position: [0.63, -0.2, 1.22]}]
      translation: [{t: 4.0, offset: [-0.2, 0.0, 0.0]}]   # world frame [m]
    tracker: {rate_hz: 30.0, latency_s: 0.05, noise_std_m: 0.005, seed: 1,
              tracking_timeout_s: 0.1}
"""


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
