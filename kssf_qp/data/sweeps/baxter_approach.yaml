# Randomized approaches on Baxter: a human-kind box (forearm- or hand-sized, random
# orientation) starts 0.6-1.0 m from a random point on a random link of either arm, flies
# at it on a trapezoid peaking at 0.25-2.0 m/s and stops 5 cm beyond it; half retract.
# Draws that would not hit the frozen arms or that pass through the pedestal, torso or head
# are rejected and counted. Base task: exp4 (both grippers hold; its controller settings).
#   kssf-qp sweep sweeps/baxter_approach.yaml --n 1000 --out runs/baxter_approach
name: baxter_approach
description: Human-kind boxes flying at random points of Baxter's arms, 0.25-2.0 m/s.
seed: 2
n: 1000
controllers: [none, pinv, hqp, hqp_field_only]
task: ../tasks/exp4_task_relaxation.yaml
family:
  type: approach
  sizes: {forearm: [0.08, 0.08, 0.2555], hand: [0.09, 0.03, 0.189]}
  distance_m: [0.6, 1.0]
  speed_mps: [0.25, 2.0]
  depth_m: 0.05
  retract: 0.5
speed_bands: [0.5, 1.0, 1.5]
