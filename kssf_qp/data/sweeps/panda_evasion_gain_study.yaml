# A parameter study: the Panda's evasion gain k_v x the relaxation threshold delta of hqp,
# each of the 3 x 3 grid cells on the same 100 randomized approaches (common random
# numbers: scenario i of every cell is the same encounter). The approach speed is at most
# 1.0 m/s, where a link that can move away should.
#   kssf-qp sweep sweeps/panda_evasion_gain_study.yaml --out runs/panda_gain_study
name: panda_evasion_gain_study
description: hqp's evasion gain k_v x relaxation threshold delta on Panda approaches.
seed: 4
n: 100
controllers: [hqp]
task: ../tasks/panda_moving_obstacle.yaml
family:
  type: approach
  distance_m: [0.6, 1.0]
  speed_mps: [0.25, 1.0]
  retract: 0.5
grid:
  controllers.hqp.evasion.k_v: [0.05, 0.15, 0.4]
  controllers.hqp.relaxation.delta: [6.0, 12.0, 24.0]
speed_bands: [0.5, 0.75]
