# Franka Emika Panda from example-robot-data: a 7-DOF single arm. Schema:
# docs/ROBOTS.md.
name: panda
urdf: package://example-robot-data/robots/panda_description/urdf/panda.urdf

controlled_joints: [panda_joint1, panda_joint2, panda_joint3, panda_joint4,
                    panda_joint5, panda_joint6, panda_joint7]

# Fingers held fixed, slightly open [m].
locked_joints:
  panda_finger_joint1: 0.02
  panda_finger_joint2: 0.02

# The "default" group state of panda.srdf [rad].
q_neutral:
  panda_joint1: 0.0
  panda_joint2: -0.785398
  panda_joint3: 0.0
  panda_joint4: -2.35619
  panda_joint5: 0.0
  panda_joint6: 1.5707
  panda_joint7: 0.785398

limits:
  q_min: {}
  q_max: {}
  qdot_max: {}

arms:
  arm:
    joints: [panda_joint1, panda_joint2, panda_joint3, panda_joint4,
             panda_joint5, panda_joint6, panda_joint7]
    ee_frame: panda_hand_tcp

control_points:
  com: link
  points: null

# Link 7 also carries the hand and the locked fingers.
link_sources:
  geometry: visual
  gamma: 2.75
  weighting: triangle
  links: null
  merge:
    panda_link7: [panda_hand, panda_leftfinger, panda_rightfinger]

self_collision:
  acting: {}
