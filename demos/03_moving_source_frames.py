"""03 -- A moving source: body-frame position and velocity of a world point (eqs. 3-4).

A 30 x 20 x 10 cm box translates at 0.25 m/s toward a fixed world point while spinning
at 1 rad/s about the world z axis (``BoxSource`` with a ``ConstantTwist`` motion). At a
few instants the demo maps the point into the box frame with ``to_local``:

    r = R_wl^T (r_w - p_wl)                          (eq. 3)
    v = R_wl^T (v_w - v_o - omega x (r_w - p_wl))    (eq. 4)

checks eq. 4 against a central finite difference of eq. 3 in time (v is the rate of the
body-frame coordinates), and prints the field the point sees: the kinetostatic field
(eq. 6) is below the static one (eq. 7) because the source approaches (condition (ii)),
and the evasive displacement of eq. 11, rotated back to world (``R_wl grad/(CSF |grad|)``).

Run: ``python demos/03_moving_source_frames.py [--steps N]``.
"""

from __future__ import annotations

import argparse
from dataclasses import dataclass

import numpy as np

from kssf_qp.field import to_local
from kssf_qp.world import BoxSource, ConstantTwist

GAMMA = 2.75  # [m^2/s]


@dataclass(frozen=True)
class FramesDemo:
    """Per instant: ``t (T,)`` [s], ``r, v (T, 3)`` body frame, fields [m^4/s],
    world displacements ``dp0_w (T, 3)``; ``fd_max_error`` [m/s] of eq. 4 vs d/dt eq. 3."""

    t: np.ndarray
    r: np.ndarray
    v: np.ndarray
    kinetic: np.ndarray
    static: np.ndarray
    dp0_w: np.ndarray
    point_w: np.ndarray
    box_center_w: np.ndarray  # (T, 3)
    fd_max_error: float


def _fmt(a) -> str:
    return "[" + " ".join(f"{x:+.3f}" for x in a) + "]"


def main(argv=None) -> FramesDemo:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=6, help="number of instants in [0, 2] s")
    args = ap.parse_args(argv)
    T0 = np.eye(4)
    T0[:3, 3] = [0.0, 0.0, 0.3]
    motion = ConstantTwist(T0, v=[0.25, 0.0, 0.0], omega=[0.0, 0.0, 1.0])
    box = BoxSource("box", "obstacle", [0.3, 0.2, 0.1], motion, GAMMA)
    p_w, v_w = np.array([1.0, 0.1, 0.3]), np.zeros(3)  # a fixed world point

    def local(t):
        s = box.state(t)
        return s, to_local(s.T_wl, s.v_o, s.omega, p_w, v_w)

    rows, h = [], 1e-5
    print("   t [s]  r (box frame) [m]       v (eq. 4) [m/s]         CSF eq.6  CSF eq.7  "
          "dp0 world [s/m^4]")
    for t in np.linspace(0.0, 2.0, args.steps):
        s, lp = local(t)
        fd = (local(t + h)[1].r - local(t - h)[1].r) / (2 * h)
        kin, sta = s.field.value(lp.r, lp.v), s.field.value(lp.r)
        dp0 = s.T_wl[:3, :3] @ s.field.evasive_displacement(lp.r, lp.v)
        rows.append((t, lp.r, lp.v, kin, sta, dp0, s.T_wl[:3, 3].copy(),
                     float(np.max(np.abs(fd - lp.v)))))
        print(f"  {t:5.2f}  {_fmt(lp.r)}  {_fmt(lp.v)}  {kin:8.4f}  {sta:8.4f}  {_fmt(dp0)}")
    t, r, v, kin, sta, dp0, c, err = (np.array(x) for x in zip(*rows, strict=True))
    print(f"max |eq. 4 - d/dt eq. 3| = {err.max():.2e} m/s (central difference, h = {h:g} s)")
    return FramesDemo(t, r, v, kin, sta, dp0, p_w, c, float(err.max()))


if __name__ == "__main__":
    main()
