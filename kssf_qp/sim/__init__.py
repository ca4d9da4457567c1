"""Fixed-step kinematic simulation, run files and metrics."""

from kssf_qp.sim.metrics import METRIC_NAMES, compute_metrics
from kssf_qp.sim.run_file import RUN_ARRAYS, RunData, load_run, save_run
from kssf_qp.sim.simulator import RunResult, Simulation, TickFrame
from kssf_qp.sim.targets import TargetTrajectory, Waypoint

__all__ = ["METRIC_NAMES", "RUN_ARRAYS", "RunData", "RunResult", "Simulation", "TargetTrajectory",
           "TickFrame", "Waypoint", "compute_metrics", "load_run", "save_run"]
