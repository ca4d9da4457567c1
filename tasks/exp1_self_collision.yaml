# Experiment #1 of the paper (sec. 4.2, figs. 13-14) on Baxter, the 14-DOF stand-in for
# ABB FRIDA: the right end effector performs three "dangerous" approaching motions toward
# the left arm (position and orientation task), while the left end effector holds its
# pose. The danger sources are the links of the opposite arm (self_collision: true): the
# null-space motion must keep the elbows apart.
name: exp1_self_collision
description: Right EE approaches the left arm three times; left EE holds; self-collision sources.
robot: baxter
duration_s: 14.0
period_s: 0.004
# the fail-safe's compute-time limit per tick is lifted to 1 s so that a simulated result
# does not depend on the host's load (the default, the period, stops the robot on an
# overrun); overruns are still counted in deadline_misses.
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
  kinetic: true          # link sources move: kinetostatic field, eq. 6
self_collision: true
targets:
  left: hold
  right:
    waypoints:            # offsets from the start pose [m], world axes
      - {t: 2.0, offset: [0.00, 0.34, 0.00]}
      - {t: 4.0, offset: [0.00, 0.00, 0.00]}
      - {t: 6.0, offset: [-0.10, 0.32, 0.15]}
      - {t: 8.0, offset: [0.00, 0.00, 0.00]}
      - {t: 10.0, offset: [-0.05, 0.34, -0.05]}
      - {t: 12.0, offset: [0.00, 0.00, 0.00]}
controllers:
  pinv:
    evasion: {k_v: 0.05}
    relaxation: {enabled: false}     # experiment #1 keeps the task (m = 1)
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
