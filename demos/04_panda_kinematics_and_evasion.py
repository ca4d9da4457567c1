"""04 -- Panda kinematics, control points and the evasive joint velocity (sec. 3, eq. 11).

Builds the Panda from ``robots/panda.yaml`` (Pinocchio model of example-robot-data),
runs the kinematics at the neutral posture, and places a 20 cm box (turned by ``--yaw``
about z) near the elbow. For every control point S (the links' centres of mass, sec.
3.1) it computes eq. 11 by hand,

    dp0_S = R_wl grad CSF(r, v) / (CSF(r, v) |grad CSF(r, v)|),   (r, v) = to_local(...)

then the evasive joint velocity ``qdot0 = sum_S k_v J_{S,v}^T dp0_S`` (eqs. 12-13), and
checks both against the controllers' shared hot path (``Evasion.compute``). It prints the
first-order rate of the total field along qdot0 (positive: qdot0 moves the arm away),
how much qdot0 moves the hand, and the same after the null-space projection of eq. 13.

Run: ``python demos/04_panda_kinematics_and_evasion.py [--box X Y Z] [--yaw RAD]``.
"""

from __future__ import annotations

import argparse
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from kssf_qp.controllers.config import EvasionConfig
from kssf_qp.controllers.safety.evasion import Evasion
from kssf_qp.field import to_local
from kssf_qp.robot import RobotModel
from kssf_qp.world import BoxSource, Static

ROOT = Path(__file__).resolve().parents[1]
GAMMA, K_V = 2.75, 0.05  # [m^2/s], eq. 12 gain


@dataclass(frozen=True)
class EvasionDemo:
    """``cp_pos, dp0 (P, 3)`` world; ``qdot0 (n,)`` [rad/s]; ``box_center (3,)`` [m];
    rates of sum_S CSF [m^4/s^2]; hand speeds [m/s]; diffs vs ``Evasion.compute``."""

    cp_names: list[str]
    cp_pos: np.ndarray
    dp0: np.ndarray
    qdot0: np.ndarray
    box_center: np.ndarray
    field_rate: float
    field_rate_null: float
    ee_speed: float
    ee_speed_null: float
    max_diff_dp0: float
    max_diff_qdot0: float


def main(argv=None) -> EvasionDemo:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--box", type=float, nargs=3, default=[0.0, 0.3, 0.6], help="centre [m]")
    ap.add_argument("--yaw", type=float, default=0.5, help="box rotation about world z [rad]")
    args = ap.parse_args(argv)
    robot = RobotModel.from_yaml(ROOT / "robots" / "panda.yaml")
    q = np.array(robot.q_neutral)
    kin = robot.kinematics(q, np.zeros(robot.n))
    c, s = np.cos(args.yaw), np.sin(args.yaw)
    T = np.eye(4)
    T[:3, :3] = [[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]]
    T[:3, 3] = args.box
    state = BoxSource("box", "obstacle", [0.2, 0.2, 0.2], Static(T), GAMMA).state(0.0)
    print(f"{robot!r}; hand at {kin.ee_pose('arm')[:3, 3].round(3).tolist()} m")

    f, R = state.field, state.T_wl[:3, :3]  # R_wl
    lp = to_local(state.T_wl, state.v_o, state.omega, kin.cp_positions, kin.cp_velocities)
    csf, grad = f.value(lp.r, lp.v), f.gradient(lp.r, lp.v)
    dp0 = f.evasive_displacement(lp.r, lp.v) @ R.T  # rows: R_wl (grad / (CSF |grad|))
    qdot0 = K_V * np.einsum("pij,pi->j", kin.cp_jacobians, dp0)
    print("control point          position [m]            CSF [m^4/s]  |dp0| [s/m^4]")
    for cp, p, c, d in zip(robot.control_points, kin.cp_positions, csf, dp0, strict=True):
        print(f"  {cp.name:18s}  {np.array2string(p, precision=3):22s}  {c:10.4f}  "
              f"{np.linalg.norm(d):10.3f}")
    print(f"qdot0 = {np.array2string(qdot0, precision=4)} rad/s")

    ref = Evasion(robot, EvasionConfig(k_v=K_V)).compute(kin, [state])
    d_dp0 = float(np.max(np.abs(ref.dp0 - dp0)))
    d_q = float(np.max(np.abs(ref.qdot0 - qdot0)))
    print(f"vs Evasion.compute: max |dp0 diff| = {d_dp0:.1e}, max |qdot0 diff| = {d_q:.1e}")

    grad_w = grad @ R.T  # world-frame gradients (P, 3)
    J = kin.ee_jacobian("arm")
    qdot_null = (np.eye(robot.n) - np.linalg.pinv(J) @ J) @ qdot0  # eq. 13's projection
    rate = float(np.einsum("pi,pij,j->", grad_w, kin.cp_jacobians, qdot0))
    rate_n = float(np.einsum("pi,pij,j->", grad_w, kin.cp_jacobians, qdot_null))
    ee, ee_n = (float(np.linalg.norm(J[:3] @ x)) for x in (qdot0, qdot_null))
    print(f"d/dt sum_S CSF along qdot0 = {rate:+.4f}, hand speed {ee:.4f} m/s")
    print(f"after (I - J+ J):            {rate_n:+.4f}, hand speed {ee_n:.1e} m/s")
    return EvasionDemo([c.name for c in robot.control_points], np.array(kin.cp_positions), dp0,
                       qdot0, np.array(args.box, dtype=float), rate, rate_n, ee, ee_n, d_dp0,
                       d_q)


if __name__ == "__main__":
    main()
