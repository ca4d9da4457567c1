# Experiment #3 of the paper (sec. 4.3, fig. 17) on Baxter, the 14-DOF stand-in for ABB
# FRIDA: a human moves toward the robot from several directions -- to its left side, to
# its front, to its right side -- and reaches toward the arms (the left hand to the left
# elbow, both hands in between the arms, the right hand to the right elbow). Both end
# effectors hold their pose (m = 1, no relaxation); the null-space motion must keep the
# arms away from the human's eight boxes (fig. 15) and from each other (self-collision
# sources on). As in the paper, the tracked human acts through the static field only
# (eq. 7, field.kinetic false: "due to the inaccuracy in human velocity estimation"); the
# robot's own links keep the kinetostatic field (their velocities are known exactly).
# With the robot frozen (`none`) the human comes within 1.5 cm (sides) and 3.3 cm (front).
#
# gamma = 2.75 m^2/s by the rule of sec. 4.1: eq. 2 with a human-robot distance of 1 m, the
# ISO 10218 TCP speed 0.25 m/s and the human walking speed 2.5 m/s gives gamma >= 2.75.
name: exp3_human_coexistence
description: A human comes to the left side, the front, the right side and reaches toward the arms; EEs hold.
robot: baxter
duration_s: 26.0
period_s: 0.004
# the fail-safe's compute-time limit per tick is lifted to 1 s: a simulated result must not
# depend on the host's load (the default, the period, stops the robot on an overrun).
tick_budget_s: 1.0
# "ready" posture: both grippers pointing down in front of the robot, 0.6 m apart,
# at (0.75, +-0.30, 0.15) m in the base frame.
initial_q: {left_s0: -0.6037, left_s1: -0.9547, left_e0: -0.199, left_e1: 1.2688,
            left_w0: 0.1199, left_w1: 1.2682, left_w2: -0.0173,
            right_s0: 0.6037, right_s1: -0.9547, right_e0: 0.199, right_e1: 1.2688,
            right_w0: -0.1199, right_w1: 1.2682, right_w2: 0.0173}
field:
  gamma: 2.75            # sec. 4.1: eq. 2 with 1 m x (0.25 + 2.5) m/s
  weighting: triangle    # eq. 8
  kinetic: false         # the human: static field, eq. 7 (sec. 4.3)
self_collision: true
targets:
  left: hold
  right: hold
sources:
  - type: human
    name: human
    body: {stature_m: 1.75}
    # human frame h: origin on the floor (z = -0.93 m in the robot base frame) between the
    # feet, facing the robot's workspace (yaw pi: h x = world -x, h y = world -y), the
    # same orientation throughout. Starts at the robot's front-left, 1.55 m ahead.
    placement: {position: [1.55, 0.90, -0.93], rpy: [0.0, 0.0, 3.1416]}
    motion:
      type: script
      # whole-body walk, world-frame offsets from the placement [m] (position of frame h in
      # the base frame): to the left side (0.45, 0.95) beside the left elbow; out to
      # (1.30, 0.80) and to the front (1.15, 0.0), torso face 0.28 m ahead of the grippers;
      # out to (1.30, -0.80) and to the right side (0.45, -0.95); away (1.50, -1.30).
      # Average speed per leg at most 0.58 m/s (slow walking; peak 0.77 m/s).
      translation:
        - {t: 0.5, offset: [0.00, 0.00, 0.0]}
        - {t: 3.5, offset: [-1.10, 0.05, 0.0]}
        - {t: 7.0, offset: [-1.10, 0.05, 0.0]}
        - {t: 8.5, offset: [-0.25, -0.10, 0.0]}
        - {t: 10.5, offset: [-0.40, -0.90, 0.0]}
        - {t: 15.5, offset: [-0.40, -0.90, 0.0]}
        - {t: 17.0, offset: [-0.25, -1.70, 0.0]}
        - {t: 19.5, offset: [-1.10, -1.85, 0.0]}
        - {t: 23.0, offset: [-1.10, -1.85, 0.0]}
        - {t: 25.5, offset: [-0.05, -2.20, 0.0]}
      # arm keypoints in frame h [m] (x forward, y the person's left, z up); the standing
      # pose (body.py) has elbow/wrist/hand at z 1.106/0.851/0.662, y +-0.177. Each reach
      # keeps the bone lengths (0.326 / 0.256 / 0.189 m). Left side (t 3.5-7): the left
      # hand raised sideways to h (0.05, 0.55, 1.62), world (0.40, 0.40, 0.69), at the
      # robot's left elbow; front (t 10.5-15.5): both hands between the robot's arms at
      # shoulder height, world (0.55, +-0.16, 0.55); right side (t 19.5-23): the mirror
      # image of the left-side reach, at the right elbow.
      keypoints:
        elbow_left:
          - {t: 3.5, position: [0.0, 0.177, 1.106]}
          - {t: 4.5, position: [0.03, 0.404, 1.2]}
          - {t: 5.5, position: [0.03, 0.404, 1.2]}
          - {t: 7.0, position: [0.0, 0.177, 1.106]}
          - {t: 10.5, position: [0.0, 0.177, 1.106]}
          - {t: 12.5, position: [0.243, 0.17, 1.214]}
          - {t: 14.0, position: [0.243, 0.17, 1.214]}
          - {t: 15.5, position: [0.0, 0.177, 1.106]}
        wrist_left:
          - {t: 3.5, position: [0.0, 0.177, 0.851]}
          - {t: 4.5, position: [0.042, 0.488, 1.442]}
          - {t: 5.5, position: [0.042, 0.488, 1.442]}
          - {t: 7.0, position: [0.0, 0.177, 0.851]}
          - {t: 10.5, position: [0.0, 0.177, 0.851]}
          - {t: 12.5, position: [0.448, 0.164, 1.367]}
          - {t: 14.0, position: [0.448, 0.164, 1.367]}
          - {t: 15.5, position: [0.0, 0.177, 0.851]}
        hand_left:
          - {t: 3.5, position: [0.0, 0.177, 0.662]}
          - {t: 4.5, position: [0.05, 0.55, 1.62]}
          - {t: 5.5, position: [0.05, 0.55, 1.62]}
          - {t: 7.0, position: [0.0, 0.177, 0.662]}
          - {t: 10.5, position: [0.0, 0.177, 0.662]}
          - {t: 12.5, position: [0.6, 0.16, 1.48]}
          - {t: 14.0, position: [0.6, 0.16, 1.48]}
          - {t: 15.5, position: [0.0, 0.177, 0.662]}
        elbow_right:
          - {t: 10.5, position: [0.0, -0.177, 1.106]}
          - {t: 12.5, position: [0.243, -0.17, 1.214]}
          - {t: 14.0, position: [0.243, -0.17, 1.214]}
          - {t: 15.5, position: [0.0, -0.177, 1.106]}
          - {t: 19.5, position: [0.0, -0.177, 1.106]}
          - {t: 20.5, position: [0.03, -0.404, 1.2]}
          - {t: 21.5, position: [0.03, -0.404, 1.2]}
          - {t: 23.0, position: [0.0, -0.177, 1.106]}
        wrist_right:
          - {t: 10.5, position: [0.0, -0.177, 0.851]}
          - {t: 12.5, position: [0.448, -0.164, 1.367]}
          - {t: 14.0, position: [0.448, -0.164, 1.367]}
          - {t: 15.5, position: [0.0, -0.177, 0.851]}
          - {t: 19.5, position: [0.0, -0.177, 0.851]}
          - {t: 20.5, position: [0.042, -0.488, 1.442]}
          - {t: 21.5, position: [0.042, -0.488, 1.442]}
          - {t: 23.0, position: [0.0, -0.177, 0.851]}
        hand_right:
          - {t: 10.5, position: [0.0, -0.177, 0.662]}
          - {t: 12.5, position: [0.6, -0.16, 1.48]}
          - {t: 14.0, position: [0.6, -0.16, 1.48]}
          - {t: 15.5, position: [0.0, -0.177, 0.662]}
          - {t: 19.5, position: [0.0, -0.177, 0.662]}
          - {t: 20.5, position: [0.05, -0.55, 1.62]}
          - {t: 21.5, position: [0.05, -0.55, 1.62]}
          - {t: 23.0, position: [0.0, -0.177, 0.662]}
      accel_fraction: 0.25
    # a Kinect-like tracker: 30 Hz frames, 50 ms latency, 5 mm keypoint noise (seeded)
    tracker: {rate_hz: 30.0, latency_s: 0.05, noise_std_m: 0.005, seed: 3,
              tracking_timeout_s: 0.1, running_before_start: true}   # already on before t = 0
controllers:
  # experiment #3 keeps the task: relaxation off.
  pinv:
    evasion: {k_v: 0.05}
    relaxation: {enabled: false}
  hqp:
    # ours: the field objective of pinv's settings plus hard distance constraints on
    # every level (the task yields only as far as safety needs), the reversed-gradient
    # guard and a self-collision activation range; the same block in every shipped scene
    evasion: {k_v: 0.05, gradient_guard: true, self_range_m: 0.4}
    relaxation: {enabled: false}
    constraints:
      distance: {d_s: 0.05, d_i: 0.4, xi: 1.0, lookahead_s: 0.1}
  hqp_field_only:        # hqp as the field objective only (no hard constraints)
    type: hqp
    evasion: {k_v: 0.05}
    relaxation: {enabled: false}
    constraints: {distance: {enabled: false}}
metrics:
  self_distance: true
