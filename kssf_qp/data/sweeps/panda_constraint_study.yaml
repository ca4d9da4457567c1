# A parameter study of hqp's hard distance constraints: the closing speed allowed at the
# influence distance (xi) x the safety distance (d_s), each of the 3 x 3 grid cells on the
# same randomized approaches (common random numbers: scenario i of every cell is the same
# encounter) at 0.25-2.0 m/s. What it shows: how much clearance each setting keeps, and
# what it costs the end-effector task.
#   kssf-qp sweep sweeps/panda_constraint_study.yaml --out runs/panda_constraint_study
name: panda_constraint_study
description: hqp's distance constraints, xi x d_s, on Panda approaches.
seed: 7
n: 100
controllers: [hqp]
task: ../tasks/panda_moving_obstacle.yaml
family:
  type: approach
  distance_m: [0.6, 1.0]
  speed_mps: [0.25, 2.0]
  retract: 0.5
grid:
  controllers.hqp.constraints.distance.xi: [0.5, 1.0, 2.0]
  controllers.hqp.constraints.distance.d_s: [0.03, 0.05, 0.08]
speed_bands: [0.5, 1.0, 1.5]
