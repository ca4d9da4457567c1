"""The YAML schema of the world layer as data: the ``sources:`` list of a task file (box,
mesh and human sources), their motions, poses, the human body, motion and tracker.

The readers are the ``from_config`` constructors of :mod:`kssf_qp.world` (``box.py``,
``mesh_source.py``, ``motion.py``, ``human/``); these tables describe them for the
reference pages and the JSON Schema (:mod:`kssf_qp.schema`), and ``tests/test_schema.py``
probes every table against its reader (keys, bounds, choices), so a key added to a reader
without its row here fails the tests.
"""

from __future__ import annotations

from kssf_qp.schema.keys import REQUIRED, Block, Key
from kssf_qp.world.human.body import PART_NAMES
from kssf_qp.world.human.skeleton import KEYPOINT_NAMES
from kssf_qp.world.human.tracker import FAULT_KINDS

_KINDS = ("obstacle", "human", "self")

POSE = Block("pose", "pose", (
    Key("position", "vector3", "position of the frame's origin", [0.0, 0.0, 0.0], unit="m"),
    Key("rpy", "vector3", "orientation as roll, pitch, yaw about the fixed x, y, z axes "
        "(URDF convention, R = Rz(yaw) Ry(pitch) Rx(roll))", [0.0, 0.0, 0.0], unit="rad"),
), doc="A rigid pose in the world frame (or in the frame named by its key).",
    example="{position: [0.6, 0.0, 0.3], rpy: [0.0, 0.0, 1.5708]}")

_POSE_KEY = Key("pose", "mapping", "the pose (at t0 / t_start for a moving body)",
                {}, default_doc="the world frame", block=POSE)


def _tag(tag: str, doc: str) -> Key:
    return Key("type", "string", doc, REQUIRED, allowed=(tag,), example=tag)


MOTION = Block("motion", "motion", variants=(
    ("static", Block("motion-static", "static motion", (
        _tag("static", "a fixed pose"), _POSE_KEY,
    ), example="{type: static, pose: {position: [0.6, 0.0, -0.05]}}")),
    ("constant_twist", Block("motion-constant-twist", "constant_twist motion", (
        _tag("constant_twist", "the origin translates at v while the body spins about its "
             "own origin at omega (world frame), for all t: p(t) = p0 + v (t - t0), "
             "R(t) = exp([omega]x (t - t0)) R0"),
        _POSE_KEY,
        Key("v", "vector3", "velocity of the origin, world frame", [0.0, 0.0, 0.0],
            unit="m/s"),
        Key("omega", "vector3", "angular velocity, world frame", [0.0, 0.0, 0.0],
            unit="rad/s"),
        Key("t0", "number", "time at which the body is at pose", 0.0, unit="s"),
    ), example="{type: constant_twist, pose: {position: [0.5, 0.5, 0.5]}, "
               "v: [0.0, -0.05, 0.0], omega: [0.0, 0.0, 0.5]}")),
    ("linear_trapezoid", Block("motion-linear-trapezoid", "linear_trapezoid motion", (
        _tag("linear_trapezoid", "a straight line at constant orientation, from rest to "
             "rest with a trapezoidal speed profile (the virtual forearm of the paper's "
             "experiment #2); give goal, or direction and distance"),
        _POSE_KEY,
        Key("goal", "vector3", "end position of the origin", None, unit="m",
            default_doc="(direction + distance)"),
        Key("direction", "vector3", "direction of travel (normalised; non-zero)", None,
            default_doc="(goal)"),
        Key("distance", "number", "length of travel along direction", None, unit="m", ge=0,
            default_doc="(goal)"),
        Key("v_max", "number", "cruise speed", REQUIRED, unit="m/s", gt=0, example=0.5),
        Key("a_max", "number", "acceleration and deceleration", REQUIRED, unit="m/s^2", gt=0,
            example=1.0),
        Key("t_start", "number", "start time (at rest at pose before)", 0.0, unit="s"),
    ), example="{type: linear_trapezoid, pose: {position: [0.9, -0.4, 0.3]}, "
               "direction: [-1, 0, 0], distance: 0.4, v_max: 0.5, a_max: 1.0, t_start: 1.0}")),
    ("waypoints", Block("motion-waypoints", "waypoints motion", (
        _tag("waypoints", "poses reached at given times, each segment rest to rest "
             "(position on a straight line, rotation about a fixed axis, < pi per segment)"),
        Key("poses", "list", "the poses, one per time", REQUIRED, block=POSE,
            example=[{"position": [0.4, 0.6, 0.4]}]),
        Key("times", "vector", "times the poses are reached, strictly increasing (held "
            "before the first and after the last)", REQUIRED, unit="s", example=[1.0]),
        Key("accel_fraction", "number", "share of each segment spent accelerating (and "
            "again decelerating)", 0.25, gt=0, le=0.5),
    ), example="{type: waypoints, poses: [{position: [0.4, 0.6, 0.4]}, {position: "
               "[0.4, 0.2, 0.4], rpy: [0, 0, 1.0]}], times: [1.0, 3.0]}")),
), doc="How a rigid source moves: pose and exact twist at every t.")

_MOTION_KEY = Key("motion", "mapping", "how the source moves", {"type": "static"},
                  default_doc="static at the world origin", block=MOTION)
_KINETIC_DOC = "false: the static field (eq. 7, the source's velocity ignored)"

BOX = Block("source-box", "box source", (
    _tag("box", "a box centred on its frame's origin"),
    Key("name", "string", "unique source name", REQUIRED, example="box"),
    Key("kind", "string", "what the source is (human sources count in SF with "
        "evasion.sf_sources: human; self: a part of the robot, no distance rows)",
        "obstacle", allowed=_KINDS),
    Key("size", "vector3", "edge lengths along the box frame's x, y, z", REQUIRED, unit="m",
        gt=0, example=[0.1, 0.1, 0.1]),
    _MOTION_KEY,
    Key("kinetic", "boolean", _KINETIC_DOC, True, default_doc="the task's field.kinetic"),
), example="""\
- type: box
  name: table
  size: [1.0, 0.8, 0.05]
  motion: {type: static, pose: {position: [0.6, 0.0, -0.05]}}""")

MESH = Block("source-mesh", "mesh source", (
    _tag("mesh", "any triangle mesh file trimesh reads (STL, OBJ, PLY, ...)"),
    Key("name", "string", "unique source name", REQUIRED, example="mesh"),
    Key("kind", "string", "what the source is (self: a part of the robot, no distance "
        "rows)", "obstacle", allowed=_KINDS),
    Key("file", "string", "the mesh file; a relative path is relative to the task file's "
        "folder", REQUIRED, example="part.stl"),
    Key("scale", "number", "file units to metres (0.001 for a file in mm)", 1.0, gt=0),
    _MOTION_KEY,
    Key("kinetic", "boolean", _KINETIC_DOC, True, default_doc="the task's field.kinetic"),
), example="""\
- type: mesh
  name: fixture
  file: meshes/fixture.stl
  scale: 0.001
  motion: {type: static, pose: {position: [0.5, 0.3, 0.0]}}""")

BODY = Block("human-body", "human body", (
    Key("stature_m", "number", "stature; sets the default box sizes of every part", 1.75,
        unit="m", gt=0),
    Key("sizes", "map", f"box sizes [x, y, z] per part, overriding the defaults; parts: "
        f"{', '.join(PART_NAMES)}", {}, values="vector3", unit="m"),
), doc="Eight boxes on a 15-keypoint skeleton.", example="{stature_m: 1.75, sizes: "
       "{forearm_right: [0.08, 0.08, 0.26]}}")

TIMED_POSITION = Block("timed-position", "timed keypoint position", (
    Key("t", "number", "time the keypoint is there", REQUIRED, unit="s", example=1.0),
    Key("position", "vector3", "keypoint position in the human frame (x forward, y left, "
        "z up)", REQUIRED, unit="m", example=[0.0, -0.18, 0.85]),
))
TIMED_OFFSET = Block("timed-offset", "timed whole-body offset", (
    Key("t", "number", "time the offset is reached", REQUIRED, unit="s", example=1.0),
    Key("offset", "vector3", "offset of the whole body, world frame", REQUIRED, unit="m",
        example=[-0.2, 0.0, 0.0]),
))

HUMAN_MOTION = Block("human-motion", "human motion", variants=(
    ("static", Block("human-motion-static", "static human motion", (
        _tag("static", "the neutral standing pose"),
    ), example="{type: static}")),
    ("script", Block("human-motion-script", "script human motion", (
        _tag("script", "keypoints moving through timed positions (each segment rest to "
             "rest), bones kept at their lengths; unlisted keypoints follow the body"),
        Key("keypoints", "map", f"keypoint -> list of timed positions; keypoints: "
            f"{', '.join(KEYPOINT_NAMES)}", {}, block=TIMED_POSITION, values="list"),
        Key("translation", "list", "timed offsets of the whole body", None,
            block=TIMED_OFFSET, default_doc="none"),
        Key("accel_fraction", "number", "share of each segment spent accelerating", 0.25,
            gt=0, le=0.5),
    ), example="""\
type: script
keypoints:
  hand_right: [{t: 1.0, position: [0.0, -0.18, 0.66]}, {t: 2.5, position: [0.63, -0.2, 1.22]}]
translation: [{t: 4.0, offset: [-0.2, 0.0, 0.0]}]""")),
    ("csv", Block("human-motion-csv", "csv human motion", (
        _tag("csv", "a recorded keypoint file: header t (optional) and <keypoint>_x, _y, _z "
             "for every keypoint, positions in the human frame [m]"),
        Key("file", "string", "the CSV file; relative to the task file's folder", REQUIRED,
            example="walk.csv"),
        Key("rate_hz", "number", "sample rate when the file has no t column", 30.0,
            unit="Hz", gt=0),
    ), example="{type: csv, file: walk.csv, rate_hz: 30}")),
), doc="How the human's keypoints move.")

FAULT = Block("tracker-fault", "tracker fault", (
    Key("kind", "string", "nan: the listed keypoints (all if none) are NaN in the frames "
        "captured in the window; freeze: the tracker repeats the last frame before it",
        REQUIRED, allowed=FAULT_KINDS, example="nan"),
    Key("t_start", "number", "window start", REQUIRED, unit="s", example=1.0),
    Key("t_end", "number", "window end (> t_start)", REQUIRED, unit="s", example=2.0),
    Key("keypoints", "names", "keypoints of a nan fault", [], default_doc="all"),
))

TRACKER = Block("tracker", "tracker", (
    Key("rate_hz", "number", "frame rate", 30.0, unit="Hz", gt=0),
    Key("latency_s", "number", "delay from capture to arrival", 0.0, unit="s", ge=0),
    Key("noise_std_m", "number", "standard deviation of the keypoint noise", 0.0, unit="m",
        ge=0),
    Key("seed", "integer", "seed of the noise", 0, ge=0),
    Key("tracking_timeout_s", "number", "how long the last valid frame is held when data "
        "is missing, before the source is marked invalid (a protective stop)", 0.1,
        unit="s", gt=0),
    Key("history_s", "number", "how far back a valid frame is searched (>= "
        "tracking_timeout_s)", 2.0, unit="s", gt=0),
    Key("running_before_start", "boolean", "frames before t = 0 exist (the tracker ran "
        "before the run began)", False),
    Key("faults", "list", "injected tracking faults", [], block=FAULT),
), doc="What the controller sees of the human: frames at a rate, with latency and noise "
       "(null: ideal tracking, the true keypoints every tick).",
   example="{rate_hz: 30.0, latency_s: 0.05, noise_std_m: 0.005, seed: 1}")

HUMAN = Block("source-human", "human source", (
    _tag("human", "a human: one box source per body part, named <name>.<part>"),
    Key("name", "string", "prefix of the part source names", "human"),
    Key("body", "mapping", "body sizes", {}, block=BODY, default_doc="stature 1.75 m"),
    Key("placement", "mapping", "pose of the human frame h (x forward, y left, z up, "
        "origin between the feet)", {}, block=POSE, default_doc="the world frame"),
    Key("motion", "mapping", "how the keypoints move", {"type": "static"}, block=HUMAN_MOTION,
        default_doc="static"),
    Key("tracker", "mapping|null", "the tracker between the human and the controller; null: "
        "ideal", {}, block=TRACKER, default_doc="30 Hz, no latency, no noise"),
    Key("kinetic", "boolean", _KINETIC_DOC, False,
        default_doc="the task's field.kinetic if given there, else false (sec. 4.3)"),
), example="""\
- type: human
  name: human
  placement: {position: [1.3, 0.0, -0.9], rpy: [0.0, 0.0, 3.1416]}
  motion:
    type: script
    keypoints:
      hand_right: [{t: 1.0, position: [0.0, -0.18, 0.66]}, {t: 2.5, position: [0.63, -0.2, 1.22]}]
  tracker: {rate_hz: 30.0, latency_s: 0.05, noise_std_m: 0.005, seed: 1}""")

SOURCE = Block("source", "source", variants=(("box", BOX), ("mesh", MESH), ("human", HUMAN)),
               doc="A danger source: a rigid box or mesh with a motion, or a human.")
