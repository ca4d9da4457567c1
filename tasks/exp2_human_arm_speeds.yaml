# Experiment #2 of the paper (sec. 4.3, fig. 16) on Baxter, the 14-DOF stand-in for ABB
# FRIDA: a virtual human forearm (a box, kind human) moves in a straight line at constant
# orientation toward the right end effector with a trapezoidal velocity profile, and the
# right arm evades with its position and orientation tasks fully relaxed (m = 0) while the
# box approaches. The paper compares three peak speeds (slow to fast) and the static field
# (eq. 7) against the kinetostatic one (eq. 6). This file is the medium speed with the
# kinetostatic field; `kssf-qp reproduce exp2` (kssf_qp/reproduce/exp2.py) loads it and
# changes `sources[0].motion.v_max` (0.25, 0.5, 1.0 m/s), `field.kinetic` and the duration
# (arrival + 0.5 s), and compares each run with the `none` controller (robot frozen).
#
# gamma = 2.75 m^2/s by the rule of sec. 4.1: eq. 2 with a human-robot distance of 1 m, the
# ISO 10218 TCP speed 0.25 m/s and the human walking speed 2.5 m/s gives gamma >= 2.75.
name: exp2_human_arm_speeds
description: Virtual forearm approaches the right wrist (trapezoid, 0.5 m/s), task relaxed, kinetostatic.
robot: baxter
duration_s: 3.5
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
  kinetic: true          # eq. 6 (false: the static field, eq. 7)
# Only the forearm acts: the experiment isolates the evasion of the right arm from it
# (the left arm, 0.6 m away, would otherwise push the relaxed right arm around too).
self_collision: false
targets:
  left: hold
  right: hold
sources:
  - type: box
    name: virtual_forearm
    kind: human            # measured as the human distance; counted in SF (sf_sources: human)
    size: [0.08, 0.08, 0.28]   # [m] forearm cross-section x length (body.py: 0.08 x 0.08 x 0.256)
    motion:
      type: linear_trapezoid
      # long axis (box z) along world x; aimed at the right wrist (the end effector's
      # flange, 0.25 m above the gripper tip), where the arm's last control point (the
      # wrist COM, z = 0.40 m) is: the evasion acts on link COMs only (sec. 3.2)
      pose: {position: [1.58, -0.30, 0.40], rpy: [0.0, 1.5708, 0.0]}
      direction: [-1.0, 0.0, 0.0]
      distance: 0.60       # [m] stops with its centre at x = 0.98 m: the near face is 3.0 cm
                           # from the wrist of the frozen robot (coal)
      v_max: 0.5           # [m/s] peak speed (exp2.py: 0.25, 0.5, 1.0)
      a_max: 2.0           # [m/s^2]
      t_start: 0.5         # [s]
controllers:
  # k_v as in exp1. SF counts the forearm only (sf_sources: human). With the robot frozen
  # the right arm's SF is 2.2 with the box at its start and 15 at its goal; m = 1 below
  # SF 2.7 and m = 0 above 3.3 (delta 3.0, eps 0.1), i.e. the task is fully relaxed once the
  # box is within about 0.5 m of the wrist (earlier with the kinetostatic field, whose
  # value drops with the approach velocity). The task is not resumed within a run, so the
  # on-line trajectory generator (recovery, fig. 12) is off: the reference is the held pose.
  pinv:
    evasion: {k_v: 0.05, sf_sources: human}
    relaxation: {delta: 3.0, eps: 0.1}
    recovery: {enabled: false}
  hqp:
    # ours: the field objective of pinv's settings plus hard distance constraints on
    # every level (the task yields only as far as safety needs), the reversed-gradient
    # guard and a self-collision activation range; the same block in every shipped scene
    evasion: {k_v: 0.05, sf_sources: human, gradient_guard: true, self_range_m: 0.4}
    relaxation: {delta: 3.0, eps: 0.1}
    recovery: {enabled: false}
    constraints:
      distance: {d_s: 0.05, d_i: 0.4, xi: 1.0, lookahead_s: 0.1}
  hqp_field_only:        # hqp as the field objective only (no hard constraints)
    type: hqp
    evasion: {k_v: 0.05, sf_sources: human}
    relaxation: {delta: 3.0, eps: 0.1}
    recovery: {enabled: false}
    constraints: {distance: {enabled: false}}
metrics:
  self_distance: false
