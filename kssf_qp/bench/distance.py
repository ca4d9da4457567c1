"""``kssf-qp bench distance``: per-tick cost of the distance constraints' rows.

Scene: the robot at states near its neutral posture (64 states, joint noise 0.2 rad),
eight human-kind boxes (forearm- to torso-sized) centred 5-30 cm beyond the surface of
random capsules, and one obstacle box, all moving (0.5 m/s, 1 rad/s), so that many pairs
are inside ``d_i`` (0.3 m) and some penetrate; Baxter adds its arm-arm pairs. Timed:
:meth:`DistanceLimit.compute_qp_inequalities` (packing the sources, the pairs and the
rows), and, on the same states at the same moment, the kinematics of the tick
(``robot.kinematics``), whose documented cost makes the figure comparable on a loaded
machine.

JSON keys per robot: ``capsules``, ``arm_pairs``, ``boxes``, ``rows_mean`` (rows per
tick), ``distance_us`` ``{median, p99}``, ``kinematics_us`` ``{median, p99}``,
``ratio_to_kinematics`` (median over median); and ``clock``, ``wall_s``.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np

BENCH_NAME = "distance"
BENCH_HELP = "per-tick cost of the distance constraint rows (capsules vs boxes, arm-arm)"
REPO = Path(__file__).resolve().parents[2]


def _scene(robot, rng, n_states: int):
    import pinocchio as pin

    from kssf_qp.controllers.limits.constraint import ConstraintTick
    from kssf_qp.world import BoxSource, ConstantTwist

    caps = robot.capsules
    qs = [np.clip(robot.q_neutral + rng.normal(size=robot.n) * 0.2, robot.q_min, robot.q_max)
          for _ in range(n_states)]  # fmt: skip
    kin0 = robot.kinematics(robot.q_neutral)
    sizes = [(0.1, 0.1, 0.3), (0.12, 0.12, 0.3), (0.1, 0.1, 0.3), (0.12, 0.12, 0.3),
             (0.1, 0.1, 0.1), (0.1, 0.1, 0.1), (0.35, 0.5, 0.6), (0.22, 0.2, 0.25)]  # fmt: skip
    sources = []
    for i, size in enumerate([*sizes, (0.3, 0.3, 0.05)]):
        c = int(rng.integers(caps.C))
        E = kin0.capsule_endpoints[c]
        u = rng.normal(size=3)
        u /= np.linalg.norm(u)
        T = np.eye(4)
        T[:3, :3] = pin.exp3(rng.normal(size=3))
        T[:3, 3] = 0.5 * (E[0] + E[1]) + u * (caps.radius[c] + 0.5 * min(size)
                                              + rng.uniform(0.05, 0.3))  # fmt: skip
        v = rng.normal(size=3)
        twist = ConstantTwist(T, 0.5 * v / np.linalg.norm(v), rng.normal(size=3) / np.sqrt(3))
        kind = "human" if i < len(sizes) else "obstacle"
        sources.append(BoxSource(f"{kind}_{i}", kind, size, twist, gamma=2.75))
    states = [s.state(0.0) for s in sources]
    ticks = [ConstraintTick(robot.kinematics(q), q, states, 0.004) for q in qs]
    return qs, ticks, len(sources)


def _stats(us: np.ndarray) -> dict:
    return {"median": float(np.median(us)), "p99": float(np.percentile(us, 99))}


def bench_robot(robot, n_calls: int, *, seed: int = 0, clock: str = "wall") -> dict:
    """The figures of one robot (module docstring)."""
    from kssf_qp.bench.timing import CLOCKS
    from kssf_qp.controllers.limits.distance import DistanceLimit

    rng = np.random.default_rng(seed)
    qs, ticks, n_boxes = _scene(robot, rng, 64)
    lim = DistanceLimit(robot, 0.05, 0.3, 0.5)
    rows = [lim.compute_qp_inequalities(t).m for t in ticks]  # also compiles
    now = CLOCKS[clock]
    dist, kin = np.empty(n_calls), np.empty(n_calls)
    for i in range(n_calls):
        t, q = ticks[i % len(ticks)], qs[i % len(qs)]
        t0 = now()
        lim.compute_qp_inequalities(t)
        t1 = now()
        robot.kinematics(q)
        t2 = now()
        dist[i], kin[i] = (t1 - t0) * 1e6, (t2 - t1) * 1e6
    d, k = _stats(dist), _stats(kin)
    return {"capsules": robot.capsules.C, "arm_pairs": len(robot.capsules.pairs),
            "boxes": n_boxes, "rows_mean": float(np.mean(rows)), "distance_us": d,
            "kinematics_us": k, "ratio_to_kinematics": d["median"] / k["median"]}  # fmt: skip


def add_arguments(parser: argparse.ArgumentParser) -> None:
    from kssf_qp.bench.timing import add_clock_arguments

    add_clock_arguments(parser)


def run(args: argparse.Namespace) -> dict:
    from kssf_qp.robot import RobotModel

    clock = getattr(args, "clock", "wall")
    n = 200 if getattr(args, "quick", False) else 5000
    t0 = time.perf_counter()
    out: dict = {}
    for name in ("baxter", "panda"):
        robot = RobotModel.from_yaml(REPO / "robots" / f"{name}.yaml", build_fields=False)
        out[name] = row = bench_robot(robot, n, clock=clock)
        print(f"{name:7s} {row['capsules']} capsules, {row['arm_pairs']} arm pairs, "
              f"{row['boxes']} boxes, {row['rows_mean']:.1f} rows: distance "
              f"{row['distance_us']['median']:.1f} us median "
              f"(p99 {row['distance_us']['p99']:.1f}), kinematics "
              f"{row['kinematics_us']['median']:.1f} us")  # fmt: skip
    out["clock"] = clock
    out["wall_s"] = time.perf_counter() - t0
    return out
