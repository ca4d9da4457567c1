"""``kssf-qp bench tick``: microseconds per full control tick (kinematics + sources +
fields + controller), per case, controller and QP backend.

Cases (issue 4):

* ``baxter_full`` -- Baxter, both arms holding their pose, self-collision sources (the
  7 link sources of each arm acting on the other arm's control points), a human of 8
  boxes (head, torso, upper arms, forearms, hands) whose hands and forearms start
  0.15-0.35 m from both grippers and close in at 2 cm/s, and 1 moving obstacle box
  under the grippers: a hard scene for the constraints (distance rows on both arms and
  between the arms every tick, rows active, slack toward the end, relaxation engaged).
  hqp runs with its default hard constraints (``constraints:``; rows solved by the
  ``constraints.solver`` backend), and once without them (``controller: "hqp-nocons"``);
  with proxsuite as the row solver too (``row_solver``);
* ``panda_free`` -- Panda, frame task + posture + limits, no source;
* ``panda_box`` -- Panda holding its pose with one moving box.

Each row runs a closed loop (``q += qdot dt``) of ``n_ticks`` ticks after ``warmup``
ticks and reports the median, 99th percentile and max of the per-tick wall time [us].
OpenBLAS is switched to one thread first (``controllers/blas_threads.py``).
The JSON is ``{"cases": [{"case", "controller", "backend", "median_us", "p99_us",
"max_us", "shortcut", ...}], "ratios": {case: {"hqp_over_none", "hqp_over_nocons"}},
"host_reference": {"python_loop_1e5_us": [before, after]}, "pink": {...} | null}``
(``host_reference``: a fixed pure-Python loop timed before and after the cases, the
host's speed during the run; ``ratios``: medians of one run over each other, what a noisy
host leaves comparable); every hqp backend is timed twice,
with the exact unconstrained shortcut (default, ``shortcut: true``; the solver is only
called on ticks where a constraint is active) and with every level sent to the solver
(``shortcut: false``). If ``pin-pink`` is importable, a pink
``solve_ik`` step for the Panda frame + posture tasks is timed in the same process
(row ``controller: "pink"``, in ``"pink"``) and the ratio of its median to the
``hqp``/proxsuite one is printed and stored as ``"pink_over_hqp"``.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np

BENCH_NAME = "tick"
BENCH_HELP = "per-tick time of the controllers (kinematics + fields + controller)"

PERIOD_S = 0.004
TARGETS_US = {"baxter_full": {"hqp_median": 150.0, "hqp_p99": 400.0}, "panda_free":
              {"median": 25.0}}


def _box_sources(case: str):
    import pinocchio as pin

    from kssf_qp.world import BoxSource, ConstantTwist

    def T(p, rpy=(0.0, 0.0, 0.0)):
        return pin.SE3(pin.rpy.rpyToMatrix(np.asarray(rpy, float)), np.asarray(p, float)
                       ).homogeneous

    if case == "panda_box":
        return [BoxSource("box", "obstacle", (0.2, 0.2, 0.2),
                          ConstantTwist(T((0.6, -0.6, 0.5)), (0.0, 0.1, 0.0), (0.0, 0.0, 0.2)),
                          gamma=2.75)]
    if case == "baxter_full":
        # the grippers hold at (0.65, +-0.84, 0.06) m (neutral posture)
        parts = [("torso", (0.35, 0.5, 0.6), (1.35, 0.0, 0.3), (0, 0, 0)),
                 ("head", (0.22, 0.2, 0.25), (1.35, 0.0, 0.8), (0, 0, 0)),
                 ("upper_arm_l", (0.12, 0.12, 0.3), (1.25, 0.55, 0.3), (0, 1.2, 0)),
                 ("forearm_l", (0.1, 0.1, 0.28), (1.05, 0.8, 0.15), (0, 1.57, 0)),
                 ("hand_l", (0.08, 0.1, 0.18), (0.86, 0.84, 0.1), (0, 1.57, 0)),
                 ("upper_arm_r", (0.12, 0.12, 0.3), (1.25, -0.55, 0.3), (0, 1.2, 0)),
                 ("forearm_r", (0.1, 0.1, 0.28), (1.05, -0.8, 0.15), (0, 1.57, 0)),
                 ("hand_r", (0.08, 0.1, 0.18), (0.86, -0.84, 0.1), (0, 1.57, 0))]
        src = [BoxSource(f"human_{n}", "human", size,
                         ConstantTwist(T(p, rpy), (-0.02, 0.0, 0.0), (0.0, 0.0, 0.0)),
                         gamma=2.75)
               for n, size, p, rpy in parts]
        src.append(BoxSource("obstacle", "obstacle", (0.5, 1.6, 0.05),
                             ConstantTwist(T((0.65, 0.0, -0.2)), (0.0, 0.0, 0.01),
                                           (0.0, 0.0, 0.0)), gamma=2.75))
        return src
    return []


def _controller(name: str, case: str, robot, backend: str | None, shortcut: bool = True,
                constraints: bool = True, row_solver: str = "daqp"):
    from kssf_qp.controllers.factory import build_controller

    params: dict = {}
    if name == "hqp":
        params["backend"] = backend
        params["shortcut"] = shortcut
        params["constraints"] = {"solver": row_solver,
                                 "distance": {"enabled": bool(constraints)}}
        if case == "panda_free":
            params["levels"] = [[{"type": "ee_pose"}], [{"type": "posture", "weight": 1.0}]]
    if name in ("pinv", "hqp"):
        params["evasion"] = {"k_v": 0.02}
        params["relaxation"] = {"enabled": True, "delta": "auto", "eps": 0.2}
    # the bench measures ticks; a slow tick must not turn into a stop that skips work
    params["failsafe"] = {"max_tick_s": 10.0}
    return build_controller(name, robot, params, f"bench.{case}.{name}")


def _time_loop(robot, ctrl, sources, q0, n_ticks: int, warmup: int) -> np.ndarray:
    from kssf_qp.controllers.base import ControlInput, EETarget

    kin = robot.kinematics(q0, np.zeros(robot.n))
    targets = {a.name: EETarget(np.array(kin.ee_pose(a.name))) for a in robot.arms}
    ctrl.reset(q0.copy())
    q = q0.copy()
    qdot = np.zeros(robot.n)
    clock = time.perf_counter
    out_us = np.empty(n_ticks)
    stops = 0
    rows, slack, fallback, m_min = np.zeros(n_ticks), np.zeros(n_ticks), 0, 1.0
    for k in range(warmup + n_ticks):
        t = k * PERIOD_S
        t0 = clock()
        kin = robot.kinematics(q, qdot)
        states = [s.state(t) for s in sources]
        out = ctrl.step(ControlInput(t=t, kin=kin, targets=targets, sources=states))
        t1 = clock()
        if k >= warmup:
            i = k - warmup
            out_us[i] = (t1 - t0) * 1e6
            stops += int(out.stopped)
            rows[i], slack[i] = out.constraint_rows, out.constraint_slack
            fallback += int(out.fallback)
            m_min = min([m_min, *out.m.values()])
        qdot = out.qdot
        q = q + qdot * PERIOD_S
    stats = {"constraint_rows_median": float(np.median(rows)),
             "constraint_rows_max": int(rows.max()),
             "ticks_with_rows": int((rows > 0).sum()),
             "slack_ticks": int((slack > 0).sum()), "fallbacks": fallback,
             "relaxation_min_m": round(float(m_min), 3)}
    return out_us, stops, stats


def _row(case, controller, backend, us, stops, shortcut=None, stats=None):
    return {"case": case, "controller": controller, "backend": backend, "shortcut": shortcut,
            "median_us": round(float(np.median(us)), 1),
            "p99_us": round(float(np.percentile(us, 99)), 1),
            "max_us": round(float(np.max(us)), 1),
            "n_ticks": len(us), "protective_stops": int(stops), **(stats or {})}


def _loop_row(robot, case: str, sources, q0, duration_s: float) -> dict:
    """The same scene and hqp inside the simulation loop (``kssf_qp.sim.Simulation``, with
    the coal ground truth every tick): the tick as a run reports it."""
    from kssf_qp.robot.collision import CollisionChecker
    from kssf_qp.sim.ground_truth import GroundTruth
    from kssf_qp.sim.simulator import Simulation
    from kssf_qp.sim.targets import TargetTrajectory, Waypoint

    kin = robot.kinematics(q0, np.zeros(robot.n))
    targets = {a.name: TargetTrajectory([Waypoint(0.0, np.array(kin.ee_pose(a.name)))])
               for a in robot.arms}
    ctrl = _controller("hqp", case, robot, "proxsuite")
    gt = GroundTruth(CollisionChecker(robot, [s.geometry() for s in sources]), sources)
    sim = Simulation(robot, ctrl, targets, sources, q0=q0, period_s=PERIOD_S,
                     duration_s=duration_s, ground_truth=gt)
    res = sim.run()
    us = np.asarray(res.arrays["tick_us"])
    row = _row(case, "hqp-in-loop", "proxsuite", us, res.metrics["protective_stops"], True)
    row["min_distance_human_m"] = res.metrics["min_distance_human_m"]
    return row


def _pink_row(robot, n_ticks: int):
    """pink solve_ik on the Panda frame + posture tasks, if pin-pink is installed."""
    try:
        import pink
        from pink.tasks import FrameTask, PostureTask
    except ImportError:
        return None
    import qpsolvers

    q = np.asarray(robot.q_neutral, dtype=float)
    cfg = pink.Configuration(robot.pin_model, robot.pin_model.createData(), q)
    # pink's own loop: Configuration.update(q) (forward kinematics + Jacobians) then
    # solve_ik with its configuration (position + velocity) limits
    ee = robot.arms[0].ee_frame
    ft = FrameTask(ee, position_cost=1.0, orientation_cost=1.0)
    ft.set_target_from_configuration(cfg)
    pt = PostureTask(cost=1e-3)
    pt.set_target_from_configuration(cfg)
    solver = "proxqp" if "proxqp" in qpsolvers.available_solvers else qpsolvers.available_solvers[0]
    us = np.empty(n_ticks)
    for k in range(n_ticks + 50):
        t0 = time.perf_counter()
        cfg.update(q)
        v = pink.solve_ik(cfg, [ft, pt], PERIOD_S, solver=solver)
        if k >= 50:
            us[k - 50] = (time.perf_counter() - t0) * 1e6
        q = q + v * PERIOD_S
    return _row("panda_free", "pink", solver, us, 0)


def _host_reference_us(repeats: int = 7) -> float:
    """Median time [us] of a fixed pure-Python workload (a 10^5-iteration loop of float
    additions): how fast this host runs Python at the moment of the bench, so figures
    from runs on different days or machines can be compared in these units."""
    out = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        acc = 0.0
        for i in range(100_000):
            acc += i
        out.append((time.perf_counter() - t0) * 1e6)
    return round(float(np.median(out)), 1)


def _ratios(rows: list[dict]) -> dict:
    """Per case, the medians of this run as ratios (hqp with the default row solver and
    the shortcut over ``none`` and, where timed, over ``hqp-nocons``): the figures of a
    noisy host that carry over."""
    out: dict = {}
    for case in dict.fromkeys(r["case"] for r in rows):
        med = {}
        for r in rows:
            if r["case"] == case and r.get("shortcut") is not False and \
                    r.get("row_solver") in (None, "daqp"):
                med.setdefault(r["controller"], r["median_us"])
        if "hqp" in med and "none" in med:
            out[case] = {"hqp_over_none": round(med["hqp"] / med["none"], 2)}
            if "hqp-nocons" in med:
                out[case]["hqp_over_nocons"] = round(med["hqp"] / med["hqp-nocons"], 2)
    return out


def run_tick_bench(json_path: str | Path | None = None, *, n_ticks: int = 2000,
                   warmup: int = 100, cases: tuple[str, ...] | None = None,
                   backends: tuple[str, ...] | None = None, verbose: bool = True,
                   loop: bool = True) -> dict:
    """Run the tick benchmark; returns (and with ``json_path`` writes) the result dict."""
    from kssf_qp.controllers.backends import available_backends
    from kssf_qp.controllers.blas_threads import limit_blas_threads
    from kssf_qp.robot import RobotModel

    single = limit_blas_threads(1)  # tiny matrices: BLAS threads only add latency

    cases = cases or ("baxter_full", "panda_free", "panda_box")
    backends = backends or tuple(available_backends())
    robots = {}
    rows = []
    host_before = _host_reference_us()
    for case in cases:
        rname = "baxter" if case.startswith("baxter") else "panda"
        if rname not in robots:
            robots[rname] = RobotModel.from_name(rname)
        robot = robots[rname]
        sources = _box_sources(case)
        q0 = np.asarray(robot.q_neutral, dtype=float)
        combos = [("none", "-", None, True, "daqp"), ("pinv", "-", None, True, "daqp")]
        combos += [("hqp", b, sc, True, "daqp") for b in backends for sc in (True, False)]
        if case == "baxter_full":
            combos += [("hqp", "proxsuite", True, True, "proxsuite")]
        if case in ("baxter_full", "panda_free"):  # what the constraints cost (Panda: no row)
            combos += [("hqp", "proxsuite", True, False, "daqp")]
        for controller, backend, sc, cons, row_solver in combos:
            ctrl = _controller(controller, case, robot, None if backend == "-" else backend,
                               True if sc is None else sc, cons, row_solver)
            n = n_ticks if backend in ("-", "proxsuite") else max(200, n_ticks // 5)
            us, stops, stats = _time_loop(robot, ctrl, sources, q0, n, warmup)
            name = controller if cons else "hqp-nocons"
            if controller == "hqp":
                stats["row_solver"] = row_solver if cons else None
            row = _row(case, name, backend, us, stops, sc, stats)
            rows.append(row)
            if verbose:
                label = backend + ("" if sc is None else (" +shortcut" if sc else " solver"))
                if controller == "hqp" and cons:
                    label += f" rows:{row_solver}"
                print(f"{case:12s} {name:10s} {label:30s} median {row['median_us']:8.1f} us"
                      f"  p99 {row['p99_us']:8.1f} us  max {row['max_us']:8.1f} us"
                      f"  stops {stops}  rows {stats['constraint_rows_median']:.0f}"
                      f"  slack {stats['slack_ticks']}  fallbacks {stats['fallbacks']}")
        if case == "baxter_full" and loop:
            row = _loop_row(robot, case, sources, q0, (warmup + n_ticks) * PERIOD_S)
            rows.append(row)
            if verbose:
                print(f"{case:12s} hqp in the simulation loop (coal ground truth every tick): "
                      f"median {row['median_us']:8.1f} us  p99 {row['p99_us']:8.1f} us")
    host = {"python_loop_1e5_us": [host_before, _host_reference_us()]}
    result: dict = {"period_s": PERIOD_S, "targets_us": TARGETS_US, "blas_single_thread": single,
                    "host_reference": host, "ratios": _ratios(rows), "cases": rows, "pink": None}
    if verbose:
        for case, r in result["ratios"].items():
            print(f"{case:12s} ratios in this run: " + ", ".join(
                f"{k.replace('_over_', ' / ')} {v:.2f}" for k, v in r.items()))
        print("host: a 10^5-iteration Python loop took {} / {} us before / after the cases"
              .format(*host["python_loop_1e5_us"]))
    if "panda_free" in cases:
        pink_row = _pink_row(robots["panda"], n_ticks)
        if pink_row is not None:
            result["pink"] = pink_row
            hqp = next(r for r in rows if r["case"] == "panda_free" and r["controller"] == "hqp"
                       and r["backend"] == "proxsuite" and r["shortcut"])
            ratio = pink_row["median_us"] / hqp["median_us"]
            result["pink_over_hqp"] = round(ratio, 2)
            if verbose:
                print(f"pink solve_ik median {pink_row['median_us']} us = {ratio:.2f} x hqp")
        elif verbose:
            print("pink: pin-pink not installed, not timed")
    if json_path is not None:
        Path(json_path).write_text(json.dumps(result, indent=2) + "\n")
    return result


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--ticks", type=int, default=2000, help="timed ticks per row")
    parser.add_argument("--cases", default=None,
                        help="comma-separated subset of baxter_full,panda_free,panda_box")
    parser.add_argument("--backends", default=None,
                        help="comma-separated QP backends for hqp (default: all available)")


def run(args: argparse.Namespace) -> dict:
    cases = tuple(args.cases.split(",")) if getattr(args, "cases", None) else None
    backends = tuple(args.backends.split(",")) if getattr(args, "backends", None) else None
    return run_tick_bench(None, n_ticks=args.ticks, cases=cases, backends=backends)
