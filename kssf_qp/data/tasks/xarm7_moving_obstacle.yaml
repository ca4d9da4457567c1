# The xArm7 holds its flange pose while a 20 cm box sweeps toward its elbow along a straight
# line (trapezoidal velocity profile) and back: the 7-DOF arm has one degree of redundancy
# to keep its elbow away without moving the flange.
name: xarm7_moving_obstacle
description: xArm7 holds its flange pose while a box sweeps toward its elbow and back.
robot: xarm7
duration_s: 8.0
period_s: 0.004
# the fail-safe's compute-time limit per tick is lifted to 1 s so that a simulated result
# does not depend on the host's load; overruns are still counted in deadline_misses.
tick_budget_s: 1.0
field:
  gamma: 2.75            # eq. 2 with 1 m, 0.25 m/s and 2.5 m/s (sec. 4.1)
  weighting: triangle
  kinetic: true
targets:
  arm: hold
sources:
  - type: box
    name: box
    kind: obstacle
    size: [0.2, 0.2, 0.2]
    motion:
      type: waypoints
      poses:
        - {position: [0.05, 0.65, 0.62]}
        - {position: [0.05, 0.16, 0.62]}
        - {position: [0.05, 0.65, 0.62]}
      times: [1.0, 3.5, 6.5]
      accel_fraction: 0.25
# k_v: the gain of the evasive joint velocity qdot0 = k_v sum J_v^T dp0 (eq. 12). delta: SF is 5.0
# with the box far and about 17 at its closest; (1 - eps) delta = 22.5 is not reached, so
# the flange pose is held throughout and the arm evades in its null space alone. A box that
# came closer would relax the pose (m < 1) above SF = 22.5.
controllers:
  pinv:
    evasion: {k_v: 2.0}
    relaxation: {delta: 30.0, eps: 0.25}
  hqp:                   # the shipped hqp block (see panda_moving_obstacle.yaml)
    evasion: {k_v: 2.0, gradient_guard: true, self_range_m: 0.4}
    relaxation: {delta: 30.0, eps: 0.25}
    constraints:
      distance: {d_s: 0.05, d_i: 0.4, xi: 1.0, lookahead_s: 0.1}
  hqp_field_only:        # hqp as the field objective only (no hard constraints)
    type: hqp
    evasion: {k_v: 2.0}
    relaxation: {delta: 30.0, eps: 0.25}
    constraints: {distance: {enabled: false}}
