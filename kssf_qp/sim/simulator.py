"""Fixed-step kinematic simulation (250 Hz by default).

Each tick, in this order::

    kin     = robot.kinematics(q, qdot)             # Pinocchio once
    sources = [s.state(t) for s in sources]          # what the controller sees (tracked)
    targets = {arm: trajectory(t)}                   # desired EE pose and twist
    out     = controller.step(ControlInput(...))      # qdot [rad/s]
    q      += out.qdot * period_s                     # explicit Euler, the robot is kinematic

The wall time of the first three lines is one *tick* (``tick_us``): everything a real
controller does between reading the sensors and sending the command. Ground-truth
distances (coal, from the sources' true poses) and the EE errors against the *task* (not
the recovery reference) are computed outside the timed part.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import NamedTuple

import numpy as np

from kssf_qp.controllers._finite import all_finite
from kssf_qp.controllers.base import ControlInput, Controller
from kssf_qp.sim.ground_truth import GroundTruth
from kssf_qp.sim.metrics import compute_metrics
from kssf_qp.sim.run_file import ARRAY_NAMES, RunData, save_run
from kssf_qp.sim.targets import TargetTrajectory
from kssf_qp.sim.warm_up import run_times, warm_up


class TickFrame(NamedTuple):
    """What a viewer needs of one tick: time [s], q (n,), source poses (S,4,4), control
    points (P,3) and their evasive displacements (P,3) in world, m per arm (A,)."""

    t: float
    q: np.ndarray
    source_T: np.ndarray
    cp_pos: np.ndarray
    dp0: np.ndarray
    m: np.ndarray


@dataclass
class RunResult:
    """Arrays of one run (those of :data:`kssf_qp.sim.run_file.RUN_ARRAYS`), its metrics
    and meta data."""

    arrays: dict[str, np.ndarray]
    metrics: dict
    meta: dict
    stop_log: list[tuple[float, str]] = field(default_factory=list)

    def run_data(self) -> RunData:
        """The run as a validated :class:`~kssf_qp.sim.run_file.RunData`."""
        return RunData.from_arrays(self.arrays, self.meta)

    def save(self, path) -> Path:
        """Write the run as ``run.npz`` (:mod:`kssf_qp.sim.run_file`); returns the path."""
        return save_run(path, self.arrays, self.meta)


def _record_distances(rec: dict, k: int, d) -> None:
    rec["d_human"][k] = d.human
    rec["d_obstacle"][k] = d.obstacle
    rec["d_self"][k] = d.self_
    rec["d_source"][k] = d.per_source


def _record_ee_errors(rec: dict, ee_T: np.ndarray, des_T: np.ndarray, has_target) -> None:
    """EE positions and errors of the whole run from the actual and desired poses (T,A,4,4):
    position error ``|p_d - p|`` [m], orientation error the angle of ``R^T R_d`` [rad]
    (``|log3|``, from ``atan2(|axis sin|, cos)``, accurate at small and large angles)."""
    rec["ee_pos"][:] = ee_T[:, :, :3, 3]
    for i, on in enumerate(has_target):
        if not on:
            continue
        p, p_d = ee_T[:, i, :3, 3], des_T[:, i, :3, 3]
        rec["ee_pos_des"][:, i] = p_d
        rec["ee_pos_err"][:, i] = np.linalg.norm(p_d - p, axis=1)
        R_err = np.einsum("tji,tjk->tik", ee_T[:, i, :3, :3], des_T[:, i, :3, :3])
        w = np.stack([R_err[:, 2, 1] - R_err[:, 1, 2], R_err[:, 0, 2] - R_err[:, 2, 0],
                      R_err[:, 1, 0] - R_err[:, 0, 1]], axis=1)
        cos = 0.5 * (np.trace(R_err, axis1=1, axis2=2) - 1.0)
        rec["ee_rot_err"][:, i] = np.arctan2(0.5 * np.linalg.norm(w, axis=1), cos)


class Simulation:
    """A kinematic closed loop of one robot, one controller and a list of sources."""

    def __init__(
        self,
        robot,
        controller: Controller,
        targets: dict[str, TargetTrajectory],
        sources: Sequence,
        *,
        q0: np.ndarray,
        period_s: float = 0.004,
        duration_s: float = 10.0,
        ground_truth: GroundTruth | None = None,
        distance_every: int = 1,
        meta: dict | None = None,
    ):
        self.robot = robot
        self.controller = controller
        self.targets = targets
        self.sources = list(sources)
        self.q0 = np.array(q0, dtype=float)
        self.period_s = float(period_s)
        self.duration_s = float(duration_s)
        self.ground_truth = ground_truth
        self.distance_every = max(1, int(distance_every))
        self.meta = dict(meta or {})
        #: Called after every tick as ``on_tick(TickFrame)`` (e.g. a live viewer); it must
        #: not block: the viewer queues frames and draws them from its own thread.
        self.on_tick: Callable[[TickFrame], None] | None = None
        #: what the last run's warm-up ticks reached (:class:`kssf_qp.sim.warm_up.WarmUp`)
        self.last_warm_up = None

    @property
    def n_ticks(self) -> int:
        return round(self.duration_s / self.period_s)

    def _warm_up(self) -> None:
        """Untimed ticks before the loop (:func:`kssf_qp.sim.warm_up.warm_up`): the scene
        at ``t = 0``, then probe boxes dropping onto the end effectors and the recovery
        after them, so that every kernel the run can reach is compiled (or loaded from
        numba's cache) before the first timed tick, instead of landing on that tick's
        ``tick_us`` as a deadline miss or a protective stop. The controller is reset
        afterwards (caches stay, state and solver warm starts go), so the run starts
        afresh; the sources' states are read at a few instants of the run
        (:func:`~kssf_qp.sim.warm_up.run_times`), which leaves no trace."""
        self.last_warm_up = warm_up(self.controller, self.robot, self.q0, self.targets,
                                    self.sources, self.period_s,
                                    run_times(self.duration_s, self.period_s))

    def run(self, progress: Callable[[int, int], None] | None = None) -> RunResult:
        robot, dt = self.robot, self.period_s
        n, T = robot.n, self.n_ticks
        arms = [a.name for a in robot.arms]
        A, P, S = len(arms), len(robot.control_points), len(self.sources)
        rec = {
            "t": np.zeros(T),
            "q": np.zeros((T, n)),
            "qdot": np.zeros((T, n)),
            "m": np.ones((T, A)),
            "sf": np.zeros((T, A)),
            "ee_pos_err": np.zeros((T, A)),
            "ee_rot_err": np.zeros((T, A)),
            "ee_pos": np.zeros((T, A, 3)),
            "ee_pos_des": np.zeros((T, A, 3)),
            "d_human": np.full(T, np.nan),
            "d_obstacle": np.full(T, np.nan),
            "d_self": np.full(T, np.nan),
            "d_source": np.full((T, S), np.nan),
            "tick_us": np.zeros(T),
            "stopped": np.zeros(T, dtype=bool),
            "nonfinite": np.zeros(T, dtype=bool),
            "slack": np.zeros(T),
            "fallback": np.zeros(T, dtype=bool),
            "escape": np.zeros(T, dtype=bool),
            "constraint_rows": np.zeros(T, dtype=np.int32),
            "source_T": np.zeros((T, S, 4, 4)),
            "dp0": np.zeros((T, P, 3)),
            "cp_pos": np.zeros((T, P, 3)),
        }
        rec = {k: rec[k] for k in ARRAY_NAMES}  # the run file's order (and no other key)
        stop_log: list[tuple[float, str]] = []
        ee_T = np.zeros((T, A, 4, 4))  # actual and desired EE poses, errors after the loop
        des_T = np.zeros((T, A, 4, 4))
        self._warm_up()  # ends with the controller reset to q0
        gt = self.ground_truth
        if gt is not None:
            gt.reset()
        q = self.q0.copy()
        qdot = np.zeros(n)
        clock = time.perf_counter
        # sources whose true pose differs from their state (a tracked human), else None
        truth = [s if getattr(s, "true_pose", None) is not None else None
                 for s in self.sources]
        # the record's arrays bound once (the loop body runs every tick)
        r_t, r_q, r_qdot, r_us = rec["t"], rec["q"], rec["qdot"], rec["tick_us"]
        r_stop, r_nf, r_slack = rec["stopped"], rec["nonfinite"], rec["slack"]
        r_fb, r_rows, r_m, r_sf = rec["fallback"], rec["constraint_rows"], rec["m"], rec["sf"]
        r_esc = rec["escape"]
        r_dp0, r_cp, r_T = rec["dp0"], rec["cp_pos"], rec["source_T"]
        arm_rows = list(enumerate(arms))
        targets = list(self.targets.items())
        measure_every = self.distance_every if gt is not None else 0
        step, on_tick = self.controller.step, self.on_tick
        for k in range(T):
            t = k * dt
            t0 = clock()
            kin = robot.kinematics(q, qdot)
            states = [s.state(t) for s in self.sources]
            desired = {arm: traj(t) for arm, traj in targets}
            out = step(ControlInput(t=t, kin=kin, targets=desired, sources=states,
                                    tick_elapsed_s=clock() - t0, q=q))
            tick_us = (clock() - t0) * 1e6
            cmd = np.asarray(out.qdot, dtype=float)
            nonfinite = not all_finite(cmd)
            if nonfinite:  # a controller must never do this; the harness still stops safely
                cmd = np.zeros(n)
            stopped = bool(out.stopped) or nonfinite
            if stopped:
                stop_log.append((t, out.reason or "non-finite command"))
            # record the state the command was computed from, then integrate
            r_t[k] = t
            r_q[k] = q
            r_qdot[k] = cmd
            r_us[k] = tick_us
            r_stop[k] = stopped
            r_nf[k] = nonfinite
            r_slack[k] = out.constraint_slack
            r_fb[k] = out.fallback
            r_esc[k] = out.escape
            r_rows[k] = out.constraint_rows
            ee_T[k] = kin.ee_poses
            m_out, sf_out = out.m, out.sf
            for i, arm in arm_rows:
                r_m[k, i] = m_out.get(arm, 1.0)
                r_sf[k, i] = sf_out.get(arm, 0.0)
                if arm in desired:
                    des_T[k, i] = desired[arm].pose
            if out.dp0 is not None and P:
                r_dp0[k] = out.dp0
            r_cp[k] = kin.cp_positions
            T_k = r_T[k]
            for j, src in enumerate(truth):  # the truth, or the state the controller saw
                T_k[j] = states[j].T_wl if src is None else src.true_pose(t)
            if measure_every and k % measure_every == 0:
                _record_distances(rec, k, gt.distances(q, t, T_k, kin.capsule_endpoints))
            if on_tick is not None:
                on_tick(TickFrame(t, q.copy(), T_k, r_cp[k], r_dp0[k], r_m[k]))
            q = q + cmd * dt
            qdot = cmd
            if progress is not None:
                progress(k + 1, T)
        _record_ee_errors(rec, ee_T, des_T, [arm in self.targets for arm in arms])
        if gt is not None:  # exact minima of a ground truth that measures after the run
            for i, d in gt.refine().items():
                _record_distances(rec, i * self.distance_every, d)
        metrics = compute_metrics(
            rec, q_min=robot.q_min, q_max=robot.q_max, qdot_max=robot.qdot_max,
            period_s=dt, has_relaxation=getattr(self.controller, "has_relaxation", False),
            has_constraints=bool(getattr(self.controller, "has_constraints", False)),
            has_escape=getattr(self.controller, "escape", None) is not None,
        )
        meta = {**self.describe(),
                "controller": getattr(self.controller, "name", type(self.controller).__name__),
                "stops": [[t, r] for t, r in stop_log[:1000]]}
        return RunResult(arrays=rec, metrics=metrics, meta=meta, stop_log=stop_log)

    def describe(self) -> dict:
        """The run's static meta data (robot, arms, control points, sources, period)."""
        robot = self.robot
        return {
            **self.meta,
            "joint_names": list(robot.joint_names),
            "arms": [{"name": a.name, "ee_frame": a.ee_frame,
                      "joint_idx": [int(j) for j in a.joint_idx]} for a in robot.arms],
            "control_points": [{"name": c.name, "arm": c.arm} for c in robot.control_points],
            "qdot_max": [float(x) for x in robot.qdot_max],
            "q_min": [float(x) for x in robot.q_min],
            "q_max": [float(x) for x in robot.q_max],
            "sources": [self._source_meta(s) for s in self.sources],
            "period_s": self.period_s,
        }

    @staticmethod
    def _source_meta(source) -> dict:
        geo = source.geometry()
        if geo[0] == "box":
            g = {"type": "box", "size": [float(x) for x in geo[1]]}
        else:
            g = {"type": "mesh", "vertices": np.asarray(geo[1]).round(6).tolist(),
                 "faces": np.asarray(geo[2]).tolist()}
        return {"name": source.name, "kind": source.kind, "geometry": g}
