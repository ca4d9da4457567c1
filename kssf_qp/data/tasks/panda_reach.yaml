# The Panda hand moves to three reachable poses in turn; no danger source. The smallest
# task file: it exercises the robot, the targets and the harness with any controller.
name: panda_reach
description: Panda end effector visits three poses (no danger source).
robot: panda
duration_s: 6.0
period_s: 0.004          # 250 Hz, as the paper's FRIDA controller
# the fail-safe's compute-time limit per tick is lifted to 1 s: a simulated result must not
# depend on the host's load (the default, the period, stops the robot on an overrun)
tick_budget_s: 1.0
field:
  gamma: 2.75            # sec. 4.1, eq. 2: 1 m x (0.25 + 2.5) m/s
targets:
  arm:
    waypoints:
      - {t: 1.5, offset: [0.10, 0.15, -0.05]}
      - {t: 3.0, offset: [0.10, -0.15, 0.05]}
      - {t: 4.5, offset: [0.0, 0.0, 0.0]}
controllers:
  hqp:                   # the shipped hqp block (see tasks/panda_moving_obstacle.yaml)
    evasion: {gradient_guard: true, self_range_m: 0.4}
    constraints:
      distance: {d_s: 0.05, d_i: 0.4, xi: 1.0, lookahead_s: 0.1}
    escape: {enabled: true}
  hqp_field_only:        # hqp as the field objective only (no hard constraints)
    type: hqp
    constraints: {distance: {enabled: false}}
