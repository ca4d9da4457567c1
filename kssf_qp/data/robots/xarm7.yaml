# UFACTORY xArm7 from example-robot-data: a 7-DOF single arm (no gripper; the end effector
# is the tool flange, link7). Schema: docs/ROBOTS.md.
name: xarm7
urdf: package://example-robot-data/robots/xarm_description/urdf/xarm7.urdf

controlled_joints: [joint1, joint2, joint3, joint4, joint5, joint6, joint7]

# A bent-elbow ready posture [rad] (the SRDF's "home", all zeros, is the stretched-up arm:
# a singular configuration).
q_neutral:
  joint1: 0.0
  joint2: -0.3
  joint3: 0.0
  joint4: 1.0
  joint5: 0.0
  joint6: 1.3
  joint7: 0.0

arms:
  arm:
    joints: [joint1, joint2, joint3, joint4, joint5, joint6, joint7]
    ee_frame: link7
