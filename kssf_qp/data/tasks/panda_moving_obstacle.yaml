# A single arm and a moving box: the Panda holds its hand pose while a 20 cm box sweeps
# in beside its forearm and hand (the frozen arm's link 5 and hand are grazed) along a
# straight line with a trapezoidal velocity profile, then comes back. The arm must use its redundancy (null space) to keep away from it.
name: panda_moving_obstacle
description: Panda holds its hand pose while a box sweeps in beside its forearm and hand, and back.
robot: panda
duration_s: 8.0
period_s: 0.004
# the fail-safe's compute-time limit per tick is lifted to 1 s so that a simulated result
# does not depend on the host's load (the default, the period, stops the robot on an
# overrun); overruns are still counted in deadline_misses.
tick_budget_s: 1.0
field:
  gamma: 2.75            # eq. 2 with 1 m, 0.25 m/s and 2.5 m/s (sec. 4.1)
  weighting: triangle
  kinetic: true          # eq. 6: the box's velocity shapes its field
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
        - {position: [0.25, 0.65, 0.55]}
        - {position: [0.25, 0.20, 0.55]}
        - {position: [0.25, 0.65, 0.55]}
      times: [1.0, 3.5, 6.5]
      accel_fraction: 0.25
controllers:
  pinv:
    evasion: {k_v: 0.05}
    relaxation: {delta: 12.0, eps: 0.25}   # SF 5.1 at rest, 23.1 at the box's closest unrelaxed
  hqp:
    # ours: the field objective of pinv's settings plus hard distance constraints on
    # every level (the task yields only as far as safety needs), the reversed-gradient
    # guard and a self-collision activation range; the same block in every shipped scene,
    # and on the Panda the escape planner: where a fast box is predicted to reach the arm
    # under hqp's own command, the whole-arm motion that keeps the most clearance from
    # the box's predicted path is sent instead (docs/GUIDE.md, "Escape planner")
    evasion: {k_v: 0.05, gradient_guard: true, self_range_m: 0.4}
    relaxation: {delta: 12.0, eps: 0.25}   # SF 5.1 at rest; unrelaxed 16.3 (the rows keep the arm off)
    constraints:
      distance: {d_s: 0.05, d_i: 0.4, xi: 1.0, lookahead_s: 0.1}
    escape: {enabled: true}
  hqp_field_only:        # hqp as the field objective only (no hard constraints)
    type: hqp
    evasion: {k_v: 0.05}
    relaxation: {delta: 12.0, eps: 0.25}   # SF 5.1 at rest, 23.1 at the box's closest unrelaxed
    constraints: {distance: {enabled: false}}
