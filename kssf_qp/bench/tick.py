"""``kssf-qp bench tick``: microseconds per full control tick (kinematics + sources +
fields + controller), per case, controller and QP backend.

Cases (issue 4):

* ``baxter_full`` -- Baxter, both arms holding their pose, self-collision sources (the
  7 link sources of each arm acting on the other arm's control points), 6 human boxes
  (kind ``human``, slowly moving) and 1 moving obstacle box;
* ``panda_free`` -- Panda, frame task + posture + limits, no source;
* ``panda_box`` -- Panda holding its pose with one moving box.

Each row runs a closed loop (``q += qdot dt``) of ``n_ticks`` ticks after ``warmup``
ticks and reports the median, 99th percentile and max of the per-tick wall time [us].
OpenBLAS is switched to one thread first (``controllers/blas_threads.py``).
The JSON is ``{"cases": [{"case", "controller", "backend", "median_us", "p99_us",
"max_us", "shortcut", ...}], "pink": {...} | null}``; every hqp backend is timed twice,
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
        parts = [("torso", (0.35, 0.5, 0.6), (1.4, 0.0, 0.3)),
                 ("head", (0.22, 0.2, 0.25), (1.4, 0.0, 0.8)),
                 ("upper_arm_l", (0.12, 0.12, 0.3), (1.3, 0.32, 0.35)),
                 ("forearm_l", (0.1, 0.1, 0.3), (1.15, 0.3, 0.2)),
                 ("upper_arm_r", (0.12, 0.12, 0.3), (1.3, -0.32, 0.35)),
                 ("forearm_r", (0.1, 0.1, 0.3), (1.15, -0.3, 0.2))]
        src = [BoxSource(f"human_{n}", "human", size,
                         ConstantTwist(T(p), (-0.02, 0.0, 0.0), (0.0, 0.0, 0.0)), gamma=2.75)
               for n, size, p in parts]
        src.append(BoxSource("obstacle", "obstacle", (0.3, 0.3, 0.05),
                             ConstantTwist(T((0.7, 0.0, -0.25)), (0.0, 0.02, 0.0),
                                           (0.0, 0.0, 0.1)), gamma=2.75))
        return src
    return []


def _controller(name: str, case: str, robot, backend: str | None, shortcut: bool = True):
    from kssf_qp.controllers.factory import build_controller

    params: dict = {}
    if name == "hqp":
        params["backend"] = backend
        params["shortcut"] = shortcut
        if case == "panda_free":
            params["levels"] = [[{"type": "ee_pose"}], [{"type": "posture", "weight": 1.0}]]
    if name in ("pinv", "hqp"):
        params["evasion"] = {"k_v": 0.02}
        params["relaxation"] = {"enabled": True, "delta": 50.0, "eps": 0.2}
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
    for k in range(warmup + n_ticks):
        t = k * PERIOD_S
        t0 = clock()
        kin = robot.kinematics(q, qdot)
        states = [s.state(t) for s in sources]
        out = ctrl.step(ControlInput(t=t, kin=kin, targets=targets, sources=states))
        t1 = clock()
        if k >= warmup:
            out_us[k - warmup] = (t1 - t0) * 1e6
            stops += int(out.stopped)
        qdot = out.qdot
        q = q + qdot * PERIOD_S
    return out_us, stops


def _row(case, controller, backend, us, stops, shortcut=None):
    return {"case": case, "controller": controller, "backend": backend, "shortcut": shortcut,
            "median_us": round(float(np.median(us)), 1),
            "p99_us": round(float(np.percentile(us, 99)), 1),
            "max_us": round(float(np.max(us)), 1),
            "n_ticks": len(us), "protective_stops": int(stops)}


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


def run_tick_bench(json_path: str | Path | None = None, *, n_ticks: int = 2000,
                   warmup: int = 100, cases: tuple[str, ...] | None = None,
                   backends: tuple[str, ...] | None = None, verbose: bool = True) -> dict:
    """Run the tick benchmark; returns (and with ``json_path`` writes) the result dict."""
    from kssf_qp.controllers.backends import available_backends
    from kssf_qp.controllers.blas_threads import limit_blas_threads
    from kssf_qp.robot import RobotModel

    single = limit_blas_threads(1)  # tiny matrices: BLAS threads only add latency

    cases = cases or ("baxter_full", "panda_free", "panda_box")
    backends = backends or tuple(available_backends())
    robots = {}
    rows = []
    for case in cases:
        rname = "baxter" if case.startswith("baxter") else "panda"
        if rname not in robots:
            robots[rname] = RobotModel.from_name(rname)
        robot = robots[rname]
        sources = _box_sources(case)
        q0 = np.asarray(robot.q_neutral, dtype=float)
        combos = [("none", "-", None), ("pinv", "-", None)]
        combos += [("hqp", b, sc) for b in backends for sc in (True, False)]
        for controller, backend, sc in combos:
            ctrl = _controller(controller, case, robot, None if backend == "-" else backend,
                               True if sc is None else sc)
            n = n_ticks if backend in ("-", "proxsuite") else max(200, n_ticks // 5)
            us, stops = _time_loop(robot, ctrl, sources, q0, n, warmup)
            row = _row(case, controller, backend, us, stops, sc)
            rows.append(row)
            if verbose:
                label = backend + ("" if sc is None else (" +shortcut" if sc else " solver"))
                print(f"{case:12s} {controller:5s} {label:28s} median {row['median_us']:8.1f} us"
                      f"  p99 {row['p99_us']:8.1f} us  max {row['max_us']:8.1f} us"
                      f"  stops {stops}")
    result: dict = {"period_s": PERIOD_S, "targets_us": TARGETS_US, "blas_single_thread": single,
                    "cases": rows, "pink": None}
    if "panda_free" in cases:
        pink_row = _pink_row(robots["panda"], n_ticks)
        if pink_row is not None:
            result["pink"] = pink_row
            hqp = next(r for r in rows if r["case"] == "panda_free" and r["controller"] == "hqp"
                       and r["backend"] == "proxsuite")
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
