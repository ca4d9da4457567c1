# A person (stature 1.6-1.9 m) standing near Baxter reaches a random point of either arm
# with the right or left hand (hand speed peaking at 0.25-2.0 m/s), tracked at 30 Hz with
# 50 ms latency and 5 mm noise; half of the reaches are withdrawn after 0.3 s. Base task:
# exp4 (both grippers hold; its controller settings).
#   kssf-qp sweep sweeps/baxter_reach.yaml --n 1000 --out runs/baxter_reach
name: baxter_reach
description: A tracked person reaching random points of Baxter's arms.
seed: 3
n: 1000
controllers: [none, pinv, hqp, hqp_field_only]
task: ../tasks/exp4_task_relaxation.yaml
family:
  type: reach
  stature_m: [1.6, 1.9]
  side: random
  reach_fraction: [0.6, 0.9]
  speed_mps: [0.25, 2.0]
  depth_m: 0.05
  retract: 0.5
  tracker: {rate_hz: 30.0, latency_s: 0.05, noise_std_m: 0.005, tracking_timeout_s: 0.1,
            running_before_start: true}
speed_bands: [0.5, 1.0, 1.5]
