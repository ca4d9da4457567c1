# Baxter (Rethink Robotics) from example-robot-data: the 14-DOF dual arm that stands in for
# the paper's ABB FRIDA. Schema: docs/ROBOTS.md.
name: baxter
urdf: package://example-robot-data/robots/baxter_description/urdf/baxter.urdf

# q = [q_left (7); q_right (7)] as in sec. 4.2 of the paper.
controlled_joints: [left_s0, left_s1, left_e0, left_e1, left_w0, left_w1, left_w2,
                    right_s0, right_s1, right_e0, right_e1, right_w0, right_w1, right_w2]

# Head and gripper fingers held fixed [rad | m].
locked_joints:
  head_pan: 0.0
  l_gripper_l_finger_joint: 0.0
  l_gripper_r_finger_joint: 0.0
  r_gripper_l_finger_joint: 0.0
  r_gripper_r_finger_joint: 0.0

# Rethink's "neutral" posture (baxter_interface move_to_neutral) [rad].
q_neutral:
  left_s0: 0.0
  left_s1: -0.55
  left_e0: 0.0
  left_e1: 0.75
  left_w0: 0.0
  left_w1: 1.26
  left_w2: 0.0
  right_s0: 0.0
  right_s1: -0.55
  right_e0: 0.0
  right_e1: 0.75
  right_w0: 0.0
  right_w1: 1.26
  right_w2: 0.0

# URDF limits are used as they are; overrides per joint would go here.
limits:
  q_min: {}
  q_max: {}
  qdot_max: {}

arms:
  left:
    joints: [left_s0, left_s1, left_e0, left_e1, left_w0, left_w1, left_w2]
    ee_frame: left_gripper
  right:
    joints: [right_s0, right_s1, right_e0, right_e1, right_w0, right_w1, right_w2]
    ee_frame: right_gripper

# One control point per moving link: its centre of mass from the URDF inertial (sec. 3.2).
control_points:
  com: link
  points: null

# One danger source per moving link, from its visual mesh; the wrist source also carries
# the hand and the (locked) electric gripper, which are rigid with joint w2.
link_sources:
  geometry: visual
  gamma: 2.75            # sec. 4.1: 1 m x (0.25 + 2.5) m/s
  weighting: triangle    # eq. 8, the paper's definition
  links: null
  merge:
    left_wrist: [left_gripper_base_link, l_gripper_l_finger, l_gripper_l_finger_tip,
                 l_gripper_r_finger, l_gripper_r_finger_tip]
    right_wrist: [right_gripper_base_link, r_gripper_l_finger, r_gripper_l_finger_tip,
                  r_gripper_r_finger, r_gripper_r_finger_tip]

# Sec. 4.2: the links of each arm act on the control points of the other.
self_collision:
  acting:
    left: [right]
    right: [left]
  exclude_pairs: []
  touch_margin_m: 0.001
