"""01 -- The safety field of a box: value, gradient, evasive displacement (paper sec. 2).

Builds ``SafetyField.box`` (a 20 cm cube, 12 triangles, gamma = 2.75 m^2/s) and shows:

* the closed-form field (eqs. 6/8) equals a Monte Carlo average of the elementary field
  (eq. 1) over each triangle, 1/N per triangle (eq. 8);
* the static field (eq. 7, v = 0) is an isotropic bowl ``gamma (|r - m1|^2 + tr Cov)``,
  and eq. 11's evasive displacement ``grad / (CSF |grad|)`` points away from the box;
* condition (ii) of sec. 2.1: for a point moving *toward* the box the kinetostatic field
  (eq. 6) decreases as the speed grows (``dCSF/d|v| < 0``), moving away it increases.

Run: ``python demos/01_box_field.py [--samples N]``.
"""

from __future__ import annotations

import argparse
from dataclasses import dataclass

import numpy as np

from kssf_qp.field import SafetyField, elementary_field

GAMMA = 2.75  # [m^2/s], eq. 2 with 1 m x 2.75 m/s (sec. 4.1)


@dataclass(frozen=True)
class BoxFieldDemo:
    """What the demo measured. Speeds [m/s], field values [m^4/s]."""

    points: np.ndarray  # (K, 3) body-frame points [m]
    static_value: np.ndarray  # (K,) eq. 7
    displacement: np.ndarray  # (K, 3) eq. 11 (body frame) [s/m^4]
    mc_rel_error: float  # |closed form - Monte Carlo| / closed form, moving point
    gradient_fd_error: float  # max |gradient - central difference| [m^3/s], moving point
    speeds: np.ndarray  # (S,) [m/s]
    toward: np.ndarray  # (S,) CSF for v = -speed * x (toward the box), point on +x
    away: np.ndarray  # (S,) CSF for v = +speed * x
    dcsf_dspeed_toward: np.ndarray  # (S,) central differences of toward(speed)


def monte_carlo_field(field: SafetyField, r, v, samples: int, rng) -> float:
    """Eq. 8 by sampling: mean over triangles of the mean of eq. 1 over each triangle."""
    tri = field.vertices[field.faces]  # (N, 3 vertices, 3)
    a, b = rng.random((2, samples, 1))
    flip = (a + b) > 1.0  # fold the unit square onto the triangle: uniform samples
    a, b = np.where(flip, 1.0 - a, a), np.where(flip, 1.0 - b, b)
    p0 = tri[:, None, 0]
    e1, e2 = tri[:, None, 1] - p0, tri[:, None, 2] - p0
    pts = p0 + a * e1 + b * e2  # (N, samples, 3)
    return float(elementary_field(pts, r, v, field.gamma).mean(axis=1).mean())


def main(argv=None) -> BoxFieldDemo:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--samples", type=int, default=100_000, help="Monte Carlo samples per triangle")
    args = ap.parse_args(argv)
    rng = np.random.default_rng(1)
    box = SafetyField.box([0.2, 0.2, 0.2], GAMMA)
    print(f"{box!r}; m1 = {box.m1.round(6).tolist()} m, tr Cov = {np.trace(box.cov):.5f} m^2")

    points = np.array([[0.5, 0.0, 0.0], [0.0, 0.4, 0.3], [-0.3, -0.3, 0.3], [0.15, 0.0, 0.0]])
    static = box.value(points)
    disp = box.evasive_displacement(points)
    print("static field (eq. 7) and evasive displacement (eq. 11):")
    for p, s, d in zip(points, static, disp, strict=True):
        bowl = GAMMA * (np.sum((p - box.m1) ** 2) + np.trace(box.cov))
        u = p - box.m1
        cos = d @ u / (np.linalg.norm(d) * np.linalg.norm(u))
        print(f"  r = {p} m: CSF = {s:.5f} (bowl {bowl:.5f}), dp0 = {d.round(3)}, "
              f"cos(dp0, r - m1) = {cos:+.4f}")

    r, v = np.array([0.5, 0.1, -0.05]), np.array([-1.0, 0.2, 0.1])
    exact, mc = box.value(r, v), monte_carlo_field(box, r, v, args.samples, rng)
    rel = abs(exact - mc) / abs(exact)
    print(f"moving point r = {r}, v = {v}: closed form {exact:.6f}, Monte Carlo {mc:.6f} "
          f"(rel. diff {rel:.1e}, {args.samples} samples/triangle)")
    e = 1e-6 * np.eye(3)
    fd = np.array([(box.value(r + e[i], v) - box.value(r - e[i], v)) / 2e-6 for i in range(3)])
    grad = box.gradient(r, v)
    grad_err = float(np.max(np.abs(grad - fd)))
    print(f"  gradient (Remark 2) {grad.round(5)}, max |grad - central diff.| = {grad_err:.1e}")

    speeds = np.array([0.0, 0.5, 1.0, 2.0, 3.0])
    x = np.array([0.5, 0.0, 0.0])
    toward = np.array([box.value(x, [-s, 0.0, 0.0]) for s in speeds])
    away = np.array([box.value(x, [s, 0.0, 0.0]) for s in speeds])
    h = 1e-4
    deriv = np.array([(box.value(x, [-(s + h), 0, 0]) - box.value(x, [-(s - h), 0, 0])) / (2 * h)
                      for s in speeds])
    print("condition (ii), point at x = 0.5 m (eq. 6 vs eq. 7 at speed 0):")
    print("  speed [m/s]  CSF toward  CSF away  dCSF/dspeed toward  eq. 2 bound [m^2/s]")
    for s, t, a, d in zip(speeds, toward, away, deriv, strict=True):
        bound = box.gamma_lower_bound(x, [s, 0.0, 0.0])
        print(f"  {s:10.2f}  {t:10.5f}  {a:8.5f}  {d:18.5f}  {bound:8.4f}")
    return BoxFieldDemo(points, static, disp, rel, grad_err, speeds, toward, away, deriv)


if __name__ == "__main__":
    main()
