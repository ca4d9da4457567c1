"""The task-file schema as data: the top-level keys read by :func:`kssf_qp.scenario.task.
parse_task`, with the controller blocks (from the fields of the records of
:mod:`kssf_qp.controllers.config`) and the ``sources:`` list (:mod:`kssf_qp.world.schema`)
below them.

``kssf-qp schema task --markdown`` renders it as ``docs/TASKS.md``, ``kssf-qp schema task``
as a JSON Schema; ``tests/test_schema.py`` probes it against the readers.
"""

from __future__ import annotations

from functools import lru_cache

from kssf_qp.schema.keys import REQUIRED, Block, Key, dataclass_block

#: The controllers a task file may configure (the ``controllers:`` keys).
CONTROLLER_KINDS = ("none", "pinv", "hqp")

FIELD = Block("field", "field", (
    Key("gamma", "number", "gamma of eq. 1, SF = rho^2 (gamma - (r_i - r)^T v): the "
        "velocity term weighs against gamma; eq. 2 asks gamma >= the largest distance x the "
        "largest relative speed (sec. 4.1: 1 m x (0.25 + 2.5) m/s = 2.75)", 2.75,
        unit="m^2/s", gt=0),
    Key("weighting", "string", "how the triangles of a mesh are weighted in the field: "
        "triangle (eq. 8) or area", "triangle", allowed=("triangle", "area")),
    Key("kinetic", "boolean", "false: every source uses the static field (eq. 7); human "
        "sources use the static field unless this key is given", True),
), doc="Defaults of the safety field of every source (and of the robot's links).",
    example="{gamma: 2.75, weighting: triangle, kinetic: true}")

WAYPOINT = Block("waypoint", "target waypoint", (
    Key("t", "number", "time the pose is reached (strictly increasing; the move from the "
        "previous pose is a trapezoidal profile)", REQUIRED, unit="s", ge=0, example=1.0),
    Key("position", "vector3", "end-effector position, world frame", None, unit="m",
        default_doc="the previous waypoint's"),
    Key("offset", "vector3", "end-effector position relative to its position at t = 0 "
        "(instead of position)", None, unit="m", default_doc="(position)"),
    Key("rpy", "vector3", "end-effector orientation (roll, pitch, yaw)", None, unit="rad",
        default_doc="the previous waypoint's"),
))

TARGET = Block("target", "arm target", (
    Key("waypoints", "list", "timed poses of the end effector", REQUIRED, block=WAYPOINT,
        example=[{"t": 1.0, "offset": [0.0, 0.1, 0.0]}]),
), doc="What one arm's end effector does: hold (the string) keeps its pose at t = 0; a "
       "mapping with waypoints moves it.",
   example="""\
right:
  waypoints:
    - {t: 2.0, offset: [0.0, 0.2, 0.0]}
    - {t: 4.0, position: [0.7, -0.2, 0.3], rpy: [3.14, 0, 0]}
left: hold""")

METRICS = Block("metrics", "metrics", (
    Key("self_distance", "boolean", "measure the arm-arm distance (dual arm)", True),
    Key("distance_every", "integer", "ground-truth distances every k ticks", 1, ge=1),
))


@lru_cache(maxsize=1)
def controller_blocks() -> tuple[tuple[str, Block], ...]:
    """``(name, Block)`` of every controller's parameter block, from its config record."""
    from kssf_qp.controllers.config import HqpConfig, NoneConfig, PinvConfig, TaskSpec

    nested: dict[str, Block] = {}
    typ = Key("type", "string", "the controller type (none, pinv, hqp); a block named "
              "after a type defaults to it, a named variant (any other name, e.g. "
              "hqp_field_only) must give it", None, default_doc="the block's name")
    task = dataclass_block(TaskSpec, "hqp-task", "hqp task")
    blocks = []
    for name, cls, example in (
        ("none", NoneConfig, "{ee_gain: 10.0}"),
        ("pinv", PinvConfig, "{evasion: {k_v: 0.05}, relaxation: {delta: 12.0, eps: 0.25}}"),
        ("hqp", HqpConfig, """\
levels:
  - [ee_pose]
  - [repulsion_joint, {type: posture, weight: 0.01}]
evasion: {k_v: 0.05}
relaxation: {delta: auto}
failsafe: {max_tick_s: 0.01}"""),
    ):
        b = dataclass_block(cls, f"controller-{name}", f"controllers.{name}", skip=("period_s",),
                            extra=(typ,), nested=nested, example=example)
        if name == "hqp":
            keys = tuple(Key(**{**_fields(k), "type": "levels", "block": task})
                         if k.name == "levels" else k for k in b.keys)
            b = Block(**{**_fields(b), "keys": keys})
        blocks.append((name, b))
    return tuple(blocks)


def _fields(x) -> dict:
    import dataclasses

    return {f.name: getattr(x, f.name) for f in dataclasses.fields(x)}


@lru_cache(maxsize=1)
def task_schema() -> Block:
    """The whole task-file schema."""
    from kssf_qp.world.schema import SOURCE

    controllers = Block("controllers", "controllers", tuple(
        Key(name, "mapping|null", f"parameters of the {name} controller", {}, block=b,
            default_doc="every key at its default")
        for name, b in controller_blocks()),
        doc="Parameters per controller; a controller not listed runs with its defaults. "
            "Any other key is a named variant, a block of the type it names with `type:` "
            "(`hqp_field_only: {type: hqp, ...}`), run as `--controller hqp_field_only`.")
    return Block("task", "task file", (
        Key("name", "string", "the task's name", None, default_doc="the file name"),
        Key("description", "string", "free text", ""),
        Key("robot", "string", "a shipped robot's name (baxter, panda, xarm7) or the path "
            "of a robot file (relative to the task file)", REQUIRED, example="panda"),
        Key("duration_s", "number", "simulated time", REQUIRED, unit="s", gt=0, example=1.0),
        Key("period_s", "number", "control period (<= duration_s)", 0.004, unit="s", gt=0,
            le=1),
        Key("tick_budget_s", "number", "compute time allowed per tick before the fail-safe "
            "stops the robot for that tick (a controller block's failsafe.max_tick_s "
            "overrides it)", None, unit="s", gt=0, default_doc="period_s"),
        Key("initial_q", "map", "initial joint values by joint name (within the limits); "
            "unnamed joints start at the robot's q_neutral", {}, values="number", unit="rad"),
        Key("field", "mapping", "safety-field defaults", {}, block=FIELD),
        Key("self_collision", "boolean", "the other arm's links act on each arm (dual arm)",
            True),
        Key("controllers", "mapping|null", "controller parameters", {}, block=controllers),
        Key("default_controller", "string", "the controller of run and validate without "
            f"--controller: a type ({', '.join(CONTROLLER_KINDS)}) or a variant named in "
            "controllers", "hqp"),
        Key("targets", "map", "per arm (the robot file's arm names): hold, or a mapping "
            "with waypoints; at least one arm", REQUIRED, block=TARGET, values="string",
            allowed=("hold",), example={"arm": "hold"}),
        Key("sources", "list", "danger sources (obstacles, meshes, humans)", [], block=SOURCE),
        Key("metrics", "mapping|null", "what the run measures", {}, block=METRICS),
    ), doc="A run: the robot, what its end effectors do, the danger sources and the "
           "controllers' parameters. Unknown keys are rejected; every error names the file "
           "and the key path.", example=TASK_EXAMPLE)


TASK_EXAMPLE = """\
name: panda_box
description: Panda holds its hand pose while a box passes beside its hand.
robot: panda
duration_s: 8.0
period_s: 0.004
tick_budget_s: 1.0  # a simulated result independent of the host's load; a real loop: its period
field: {gamma: 2.75}
targets:
  arm:
    waypoints:
      - {t: 2.0, offset: [0.0, 0.1, 0.0]}
sources:
  - type: box
    name: box
    size: [0.2, 0.2, 0.2]
    motion:
      type: linear_trapezoid
      pose: {position: [0.3, 0.6, 0.5]}
      direction: [0.0, -1.0, 0.0]
      distance: 1.2
      v_max: 0.3
      a_max: 0.5
      t_start: 1.0
controllers:
  hqp:
    evasion: {k_v: 0.05}
    relaxation: {delta: auto, eps: 0.2}
default_controller: hqp"""
