# Experiment #4 of the paper (sec. 4.3, figs. 18-19) on Baxter, the 14-DOF stand-in for ABB
# FRIDA: both end effectors hold their pose while a human standing in front of the robot's
# left arm deliberately moves his right forearm onto it (collision would occur with the
# robot frozen) and then retracts it. Task relaxation is on, with SF counted over the human
# sources only (sec. 4.3: SF = sum_S |dp0^human|, evasion.sf_sources: human): m drops
# below 1 during the intrusion, the arm gives way, and when the forearm is withdrawn m
# returns to 1 and the end effector regains its pose through the on-line trajectory
# generator (ruckig standing in for the Reflexxes library, fig. 12; recovery enabled).
# The human acts through the static field only (eq. 7), as in the paper.
#
# gamma = 2.75 m^2/s by the rule of sec. 4.1: eq. 2 with a human-robot distance of 1 m, the
# ISO 10218 TCP speed 0.25 m/s and the human walking speed 2.5 m/s gives gamma >= 2.75.
name: exp4_task_relaxation
description: A human forearm intrudes onto the left arm and retracts; m < 1, then 1; ruckig recovery.
robot: baxter
duration_s: 13.0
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
    # human frame h: origin on the floor (z = -0.93 m in the base frame), facing the robot
    # (yaw pi: h x = world -x, h y = world -y), 1.2 m ahead of the base, in line with the
    # left arm (y = 0.30 m): the torso's front face is 0.33 m ahead of the left gripper.
    placement: {position: [1.20, 0.30, -0.93], rpy: [0.0, 0.0, 3.1416]}
    motion:
      type: script
      # the right arm (frame h [m]; standing pose: elbow/wrist/hand at z 1.106/0.851/0.662,
      # y -0.177) reaches in 2 s to a hand position 0.68 m ahead at shoulder height, i.e.
      # world (0.52, 0.30, 0.43): the forearm lies across the robot's left wrist and
      # forearm; it stays 2 s and is withdrawn in 2 s. Bone lengths are respected.
      keypoints:
        elbow_right:
          - {t: 2.0, position: [0.0, -0.177, 1.106]}
          - {t: 4.0, position: [0.263, -0.108, 1.251]}
          - {t: 6.0, position: [0.263, -0.108, 1.251]}
          - {t: 8.0, position: [0.0, -0.177, 1.106]}
        wrist_right:
          - {t: 2.0, position: [0.0, -0.177, 0.851]}
          - {t: 4.0, position: [0.503, -0.046, 1.314]}
          - {t: 6.0, position: [0.503, -0.046, 1.314]}
          - {t: 8.0, position: [0.0, -0.177, 0.851]}
        hand_right:
          - {t: 2.0, position: [0.0, -0.177, 0.662]}
          - {t: 4.0, position: [0.68, 0.0, 1.36]}
          - {t: 6.0, position: [0.68, 0.0, 1.36]}
          - {t: 8.0, position: [0.0, -0.177, 0.662]}
      accel_fraction: 0.25
    # a Kinect-like tracker: 30 Hz frames, 50 ms latency, 5 mm keypoint noise (seeded)
    tracker: {rate_hz: 30.0, latency_s: 0.05, noise_std_m: 0.005, seed: 4,
              tracking_timeout_s: 0.1, running_before_start: true}   # already on before t = 0
controllers:
  # SF (human boxes only) on the left arm, robot frozen: 29 with the human's arm at rest,
  # 65-69 with the forearm across the left arm (18.8-24 on the right arm throughout).
  # delta 42, eps 0.2: m = 1 below SF 33.6, m = 0 above 50.4 (figs. 9-10), so only the
  # intrusion relaxes the left arm's task (tests/reproduce/test_human_tasks.py checks it).
  pinv:
    evasion: {k_v: 0.2, sf_sources: human}
    relaxation: {delta: 42.0, eps: 0.2}
    recovery: {enabled: true}
  hqp:
    # ours: the field objective of pinv's settings plus hard distance constraints on
    # every level (the task yields only as far as safety needs), the reversed-gradient
    # guard and a self-collision activation range; the same block in every shipped scene
    evasion: {k_v: 0.2, sf_sources: human, gradient_guard: true, self_range_m: 0.4}
    relaxation: {delta: 42.0, eps: 0.2}
    recovery: {enabled: true}
    constraints:
      distance: {d_s: 0.05, d_i: 0.4, xi: 1.0, lookahead_s: 0.1}
  hqp_field_only:        # hqp as the field objective only (no hard constraints)
    type: hqp
    evasion: {k_v: 0.2, sf_sources: human}
    relaxation: {delta: 42.0, eps: 0.2}
    recovery: {enabled: true}
    constraints: {distance: {enabled: false}}
metrics:
  self_distance: true
