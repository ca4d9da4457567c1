# Boxes (edges 0.1-0.3 m, random orientation) sweeping across random points of the Panda's
# arm at 0.25-1.5 m/s, plus a randomized evasion gain for both field controllers.
#   kssf-qp sweep sweeps/panda_obstacle.yaml --n 200 --out runs/panda_obstacle
name: panda_obstacle
description: Obstacles sweeping through the Panda's arm; randomized evasion gains.
seed: 5
n: 200
controllers: [none, pinv, hqp]
task: ../tasks/panda_moving_obstacle.yaml
family:
  type: obstacle
  size_m: [0.1, 0.3]
  distance_m: [0.5, 0.9]
  speed_mps: [0.25, 1.5]
params:
  controllers.pinv.evasion.k_v: {loguniform: [0.02, 0.3]}
  controllers.hqp.evasion.k_v: {loguniform: [0.02, 0.3]}
speed_bands: [0.5, 1.0]
