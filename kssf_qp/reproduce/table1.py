"""Table 1 of the paper (Remark 4): is a link's centre of mass a good control point?

For one robot link (Baxter's upper forearm, ``W0.DAE``, standing in for the FRIDA link of
the paper) and a box danger source, 100 random relative positions and velocities in a
workspace-sized region are drawn. For each, the evasive displacement (eq. 11) evaluated at
the link's centre of mass is compared with the *resultant* of the displacements evaluated
on points of the link, for two representations of the link:

* **line**: ``n_line`` points evenly spaced along the link's principal axis (the segment
  spanned by the mesh's vertices along its first principal direction, through the
  centroid), the paper's "simple line representation";
* **mesh**: one point per triangle of the link mesh, at the triangle's centroid.

Here the *resultant* is the mean of the displacement vectors over the points: for the
line, the plain mean; for the mesh, the area-weighted mean (each triangle's centroid
stands for its patch of surface). It is the single displacement that, applied at one
point, has the same total effect as the distributed ones; the mean rather than the sum
keeps it on the scale of one point's displacement, so that the two are comparable.

Per draw: vector norm error ``| |dp_com| - |dp_res| | / |dp_res|`` and angle deviation
``angle(dp_com, dp_res)``. The link's centre of mass is the URDF inertial origin; each
point moves with the link (the relative velocity is the box's velocity seen from the
link, the same for every point of a non-rotating link).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from kssf_qp.field import SafetyField

#: The paper's Table 1 (line, triangle mesh): percentages and degrees.
PAPER = {
    "line": {"norm_err_max_pct": 4.41, "norm_err_mean_pct": 1.68, "norm_err_sd_pct": 1.13,
             "angle_max_deg": 1.54, "angle_mean_deg": 1.29, "angle_sd_deg": 0.22},
    "mesh": {"norm_err_max_pct": 9.04, "norm_err_mean_pct": 3.63, "norm_err_sd_pct": 2.78,
             "angle_max_deg": 2.92, "angle_mean_deg": 2.45, "angle_sd_deg": 0.41},
}

RESULTANT = ("mean of the evasive displacement vectors (eq. 11) over the sample points "
             "(line: equal weights; mesh: one point per triangle at its centroid, "
             "weighted by triangle area)")


class LinkMesh(NamedTuple):
    """A robot link's mesh and centre of mass, both in the link frame [m]."""

    name: str
    vertices: np.ndarray
    faces: np.ndarray
    com: np.ndarray


def baxter_forearm(link: str = "right_upper_forearm") -> LinkMesh:
    """Baxter's upper forearm (visual mesh ``W0.DAE``) and its URDF centre of mass."""
    from kssf_qp.robot import RobotModel

    robot = RobotModel.from_name("baxter")
    src = next(s for s in robot.link_sources if s.name == link)
    cp = next(c for c in robot.control_points if c.frame_name == src.frame_name)
    return LinkMesh(link, np.asarray(src.field.vertices), np.asarray(src.field.faces),
                    np.asarray(cp.offset_l))


@dataclass(frozen=True)
class Table1Config:
    n_draws: int = 100
    n_line: int = 20
    box_size: tuple[float, float, float] = (0.08, 0.08, 0.30)   # a forearm-sized box [m]
    distance_range_m: tuple[float, float] = (0.3, 1.0)          # box centre to link COM
    speed_max_mps: float = 1.5      # keeps gamma = 2.75 above eq. 2 bound over the region
    gamma: float = 2.75                                          # sec. 4.1
    seed: int = 0


def line_points(vertices: np.ndarray, n: int) -> np.ndarray:
    """``n`` points on the principal axis segment of a vertex cloud (n, 3)."""
    c = vertices.mean(axis=0)
    _, _, vt = np.linalg.svd(vertices - c, full_matrices=False)
    axis = vt[0]
    s = (vertices - c) @ axis
    return c + np.linspace(s.min(), s.max(), n)[:, None] * axis


def _stats(err: np.ndarray, ang: np.ndarray) -> dict:
    return {
        "norm_err_max_pct": float(100 * np.max(np.abs(err))),
        "norm_err_mean_pct": float(100 * np.mean(np.abs(err))),
        "norm_err_sd_pct": float(100 * np.std(np.abs(err))),
        "angle_max_deg": float(np.degrees(np.max(ang))),
        "angle_mean_deg": float(np.degrees(np.mean(ang))),
        "angle_sd_deg": float(np.degrees(np.std(ang))),
    }


def _angle(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    cos = np.sum(a * b, axis=-1) / (np.linalg.norm(a, axis=-1) * np.linalg.norm(b, axis=-1))
    return np.arccos(np.clip(cos, -1.0, 1.0))


def run_table1(link_vertices: np.ndarray, link_faces: np.ndarray, com_l: np.ndarray,
               cfg: Table1Config = Table1Config()) -> dict:
    """Compare COM displacement with the line and mesh resultants over random draws.

    ``link_vertices`` (V, 3) and ``link_faces`` (F, 3): the link mesh in the link frame [m];
    ``com_l`` (3,): its centre of mass in the same frame [m].
    """
    rng = np.random.default_rng(cfg.seed)
    box = SafetyField.box(np.asarray(cfg.box_size), cfg.gamma)
    tri = link_vertices[link_faces]
    centroids = tri.mean(axis=1)
    areas = 0.5 * np.linalg.norm(np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]), axis=1)
    keep = areas > 0
    centroids, w_mesh = centroids[keep], areas[keep] / areas[keep].sum()
    line = line_points(link_vertices, cfg.n_line)
    err = {"line": [], "mesh": []}
    ang = {"line": [], "mesh": []}
    min_margin = np.inf
    for _ in range(cfg.n_draws):
        # random box pose: centre at a random direction and distance from the COM,
        # random orientation; random relative velocity (box seen from the link)
        d = rng.normal(size=3)
        d /= np.linalg.norm(d)
        dist = rng.uniform(*cfg.distance_range_m)
        p_box = com_l + dist * d
        A = np.linalg.qr(rng.normal(size=(3, 3)))[0]
        R = A * np.sign(np.linalg.det(A))
        vel = rng.normal(size=3)
        vel *= rng.uniform(0, cfg.speed_max_mps) / np.linalg.norm(vel)
        # a point P of the link, velocity -vel relative to the box, in box coordinates
        def dp(points_l, _R=R, _p=p_box, _v=vel):
            r = (points_l - _p) @ _R          # R^T (p - p_box), row-wise
            v = np.broadcast_to(-_v @ _R, r.shape)
            return box.evasive_displacement(r, v) @ _R.T   # back to the link frame
        pts_all = np.vstack([com_l[None], line, centroids])
        r_all = (pts_all - p_box) @ R
        v_all = np.broadcast_to(-vel @ R, r_all.shape)
        min_margin = min(min_margin, float(np.min(
            box.gamma - box.gamma_lower_bound(r_all, v_all))))
        d_com = dp(com_l[None])[0]
        d_line = dp(line).mean(axis=0)
        d_mesh = (dp(centroids) * w_mesh[:, None]).sum(axis=0)
        for key, res in (("line", d_line), ("mesh", d_mesh)):
            n_res = np.linalg.norm(res)
            err[key].append((np.linalg.norm(d_com) - n_res) / n_res)
            ang[key].append(float(_angle(d_com, res)))
    out = {k: _stats(np.array(err[k]), np.array(ang[k])) for k in ("line", "mesh")}
    return {
        "link_triangles": len(link_faces),
        "draws": cfg.n_draws,
        "resultant": RESULTANT,
        "gamma": cfg.gamma,
        "gamma_margin_min": min_margin,
        "measured": out,
        "paper": PAPER,
    }
