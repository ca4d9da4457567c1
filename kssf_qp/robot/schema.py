"""The robot-file schema (``robots/*.yaml``) as data: every key read by
:func:`kssf_qp.robot.config.parse_robot_config`.

``kssf-qp schema robot --markdown`` renders it as ``docs/ROBOTS.md``, ``kssf-qp schema
robot`` as a JSON Schema; ``tests/test_schema.py`` probes it against the reader. Names that
only the URDF can check (joints, frames, links) are checked when the model is built.
"""

from __future__ import annotations

from kssf_qp.schema.keys import REQUIRED, Block, Key

LIMITS = Block("limits", "limits", (
    Key("q_min", "map", "lower joint limits by joint name, overriding the URDF's", {},
        values="number", unit="rad"),
    Key("q_max", "map", "upper joint limits by joint name, overriding the URDF's", {},
        values="number", unit="rad"),
    Key("qdot_max", "map", "joint speed limits by joint name, overriding the URDF's", {},
        values="number", unit="rad/s", gt=0),
), doc="Overrides of the URDF's joint limits (prismatic joints: m, m/s).")

ARM = Block("arm", "arm", (
    Key("joints", "names", "the arm's joints (controlled joints, each in one arm only)",
        REQUIRED, example=["j1"]),
    Key("ee_frame", "string", "the URDF frame of the end effector (its pose is the task)",
        REQUIRED, example="tool"),
), example="""\
arm:
  joints: [panda_joint1, panda_joint2, panda_joint3, panda_joint4, panda_joint5,
           panda_joint6, panda_joint7]
  ee_frame: panda_hand_tcp""")

POINT = Block("control-point", "control point", (
    Key("name", "string", "the point's name (required with frame)", None,
        default_doc="the link's name"),
    Key("link", "string", "the point is this link's centre of mass", None,
        default_doc="(frame)"),
    Key("frame", "string", "the point is at offset in this URDF frame (instead of link)", None,
        default_doc="(link)"),
    Key("offset", "vector3", "position of the point in frame", [0.0, 0.0, 0.0], unit="m"),
))

CONTROL_POINTS = Block("control-points", "control points", (
    Key("com", "string", "the default points: the centre of mass of each link's own URDF "
        "inertial (link), or of everything rigid with the link's joint (joint)", "link",
        allowed=("link", "joint")),
    Key("points", "list|null", "explicit control points instead of the defaults", None,
        block=POINT, default_doc="one per moving arm link"),
    Key("extra", "list|null", "control points added to the defaults (or to points), e.g. "
        "at the hand or the far end of a long link, where contact happens", None,
        block=POINT, default_doc="none"),
), doc="The points of the arm that evade (where the field acts, eqs. 11-12). The defaults "
       "(one per link, at its centre of mass) are the paper's; a hand or the end of a long "
       "link is where a box often meets the arm first, and `extra` puts points there "
       "without listing the defaults.")

LINK_SOURCES = Block("link-sources", "link sources", (
    Key("geometry", "string", "which URDF geometry becomes a link's field mesh", "visual",
        allowed=("visual", "collision")),
    Key("gamma", "number", "gamma of the link fields (a task file sets it to its "
        "field.gamma)", 2.75, unit="m^2/s", gt=0),
    Key("weighting", "string", "triangle weighting of the link fields (eq. 8)", "triangle",
        allowed=("triangle", "area")),
    Key("links", "names|null", "the links that are sources", None,
        default_doc="every moving arm link with geometry"),
    Key("merge", "map", "link -> extra links rigid with it, baked into its field "
        "(e.g. a hand into the last link)", {}, values="names"),
), doc="The robot's links as danger sources for the other arm (self-collision).")

SELF_COLLISION = Block("self-collision", "self collision", (
    Key("acting", "map", "arm -> the arms (or link source names) whose fields act on it",
        None, values="names", default_doc="dual arm: every other arm"),
    Key("exclude_pairs", "list", "link pairs [a, b] ignored by the ground-truth self "
        "distance", [], default_doc="none"),
    Key("touch_margin_m", "number", "link pairs closer than this at q_neutral are excluded "
        "(they touch by design)", 1e-3, unit="m", ge=0),
))

ROBOT_EXAMPLE = """\
name: panda
urdf: package://example-robot-data/robots/panda_description/urdf/panda.urdf
controlled_joints: [panda_joint1, panda_joint2, panda_joint3, panda_joint4,
                    panda_joint5, panda_joint6, panda_joint7]
locked_joints: {panda_finger_joint1: 0.02, panda_finger_joint2: 0.02}
q_neutral: {panda_joint2: -0.785398, panda_joint4: -2.35619, panda_joint6: 1.5707,
            panda_joint7: 0.785398}
arms:
  arm:
    joints: [panda_joint1, panda_joint2, panda_joint3, panda_joint4, panda_joint5,
             panda_joint6, panda_joint7]
    ee_frame: panda_hand_tcp
link_sources:
  merge: {panda_link7: [panda_hand, panda_leftfinger, panda_rightfinger]}"""

ROBOT = Block("robot", "robot file", (
    Key("name", "string", "the robot's name", REQUIRED, example="r"),
    Key("urdf", "string", "the URDF file: package://PKG/PATH (looked up in the package "
        "dirs) or a path relative to the robot file's folder", REQUIRED,
        example="package://example-robot-data/robots/panda_description/urdf/panda.urdf"),
    Key("package_dirs", "names", "folders holding ROS packages (PKG/...) for package:// "
        "URIs, relative to the robot file; searched after the URDF's folder and before "
        "example-robot-data's", [], default_doc="none"),
    Key("controlled_joints", "names", "the joints of q, in the URDF's order", REQUIRED,
        example=["j1"]),
    Key("locked_joints", "map", "joints held fixed at these values; every other joint that "
        "is not controlled is locked at its neutral value", {}, values="number",
        unit="rad or m"),
    Key("q_neutral", "map", "the neutral posture by joint name (unlisted joints: 0 clipped "
        "to the limits)", {}, values="number", unit="rad"),
    Key("limits", "mapping|null", "overrides of the URDF limits", {}, block=LIMITS),
    Key("arms", "map", "arm name -> its joints and end-effector frame; at least one arm",
        REQUIRED, block=ARM, example={"a": {"joints": ["j1"], "ee_frame": "tool"}}),
    Key("control_points", "mapping|null", "the points that evade", {}, block=CONTROL_POINTS),
    Key("link_sources", "mapping|null", "the links as danger sources", {},
        block=LINK_SOURCES),
    Key("self_collision", "mapping|null", "which arms act on which", {},
        block=SELF_COLLISION),
), doc="A robot: its URDF, the controlled joints, the arms and their end effectors, and "
       "how its links take part in the safety field. Unknown keys are rejected; every error "
       "names the file and the key path.", example=ROBOT_EXAMPLE)
