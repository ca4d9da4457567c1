"""Task files: the YAML schema and building simulations from it."""

from kssf_qp.scenario.build import build_simulation
from kssf_qp.scenario.task import TaskFile, load_task, parse_task

__all__ = ["TaskFile", "build_simulation", "load_task", "parse_task"]
