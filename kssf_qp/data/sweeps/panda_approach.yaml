# Randomized approaches on the Panda: a human-kind box (forearm- or hand-sized, random
# orientation) starts 0.6-1.0 m from a random point on a random link, flies at it on a
# trapezoid peaking at 0.25-2.0 m/s and stops 5 cm beyond it; half of the boxes retract.
# Every draw would hit the frozen arm (checked with coal; others are rejected and counted).
# The controller settings are those of the shipped Panda task.
#   kssf-qp sweep sweeps/panda_approach.yaml --n 1000 --out runs/panda_approach
name: panda_approach
description: Human-kind boxes flying at random points of the Panda, 0.25-2.0 m/s.
seed: 1
n: 1000
controllers: [none, pinv, hqp, hqp_field_only]
task: ../tasks/panda_moving_obstacle.yaml
family:
  type: approach
  sizes: {forearm: [0.08, 0.08, 0.2555], hand: [0.09, 0.03, 0.189]}
  distance_m: [0.6, 1.0]
  speed_mps: [0.25, 2.0]
  depth_m: 0.05
  retract: 0.5
  hold_s: 0.3
  tail_s: 0.3
speed_bands: [0.5, 1.0, 1.5]
