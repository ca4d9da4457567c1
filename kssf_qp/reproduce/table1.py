"""Table 1 of the paper (Remark 4): is a link's centre of mass a good control point?

For one robot link (Baxter's upper forearm, ``W0.DAE``, standing in for the FRIDA link of
the paper) and a box danger source, 100 random relative positions and velocities are
drawn. For each, the evasive displacement (eq. 11) evaluated at the link's centre of mass
is compared with the *resultant* of the displacements evaluated on points of the link,
for two representations of the link:

* **line**: ``n_line`` points evenly spaced on a segment, the paper's "simple line
  representation";
* **mesh**: one point per triangle of the link mesh, at the triangle's centroid.

Two setups (:data:`SETUPS`):

* ``paper`` (default): the line is the joint-to-joint segment (from the link's own joint
  to the next joint of the chain), the line model of a link in the danger-field
  literature the paper builds on; as many line points as mesh elements (sec. 5: "a number
  of sample points equal to the number of mesh elements"); the box centre 0.5 to 1.0 m
  from the link's COM, "an area comparable with the robot workspace";
* ``axis``: the line is the principal axis of the visual mesh's vertices (through their
  centroid, spanning them), 20 line points, the box 0.3 to 1.0 m away. On Baxter's
  forearm that axis' midpoint is 3.35 cm from the URDF COM (the joint segment's: 0.9 cm),
  and at 0.3 m the field varies across the 0.34 m link: the errors are larger.

Here the *resultant* is the mean of the displacement vectors over the points: for the
line, the plain mean; for the mesh, the area-weighted mean (each triangle's centroid
stands for its patch of surface). It is the single displacement that, applied at one
point, has the same total effect as the distributed ones; the mean rather than the sum
keeps it on the scale of one point's displacement, so that the two are comparable.

Per draw: vector norm error ``| |dp_com| - |dp_res| | / |dp_res|`` and angle deviation
``angle(dp_com, dp_res)``. The link's centre of mass is the URDF inertial origin; each
point moves with the link (the relative velocity is the box's velocity seen from the
link, the same for every point of a non-rotating link). A mean over 100 draws depends on
the draw: ``seeds`` > 1 repeats the table with seeds 0..seeds-1 and reports the range of
each statistic.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, replace
from typing import NamedTuple

import numpy as np

from kssf_qp.errors import ConfigError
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

#: Line representations: the joint-to-joint segment, or the mesh vertices' principal axis.
LINES = ("joint", "axis")


class LinkMesh(NamedTuple):
    """A robot link's mesh, centre of mass and joint-to-joint segment, in the link frame.

    ``segment`` (2, 3): the origin of the link's own joint and that of the next joint of
    the chain [m]."""

    name: str
    vertices: np.ndarray
    faces: np.ndarray
    com: np.ndarray
    segment: np.ndarray


def baxter_forearm(link: str = "right_upper_forearm") -> LinkMesh:
    """Baxter's upper forearm (visual mesh ``W0.DAE``), its URDF centre of mass and the
    segment from joint w0 to joint w1."""
    from kssf_qp.robot import RobotModel

    robot = RobotModel.from_name("baxter")
    src = next(s for s in robot.link_sources if s.name == link)
    cp = next(c for c in robot.control_points if c.frame_name == src.frame_name)
    return LinkMesh(link, np.asarray(src.field.vertices), np.asarray(src.field.faces),
                    np.asarray(cp.offset_l), joint_segment(robot.pin_model, src.frame_name))


def joint_segment(model, frame_name: str) -> np.ndarray:
    """(2, 3): the origins of the joint that moves ``frame_name`` and of its child joint
    in the chain, expressed in that frame [m] (Pinocchio ``model``)."""
    fid = model.getFrameId(frame_name)
    if fid >= len(model.frames):
        raise ConfigError("table1.link", f"unknown frame {frame_name!r}")
    frame = model.frames[fid]
    j = frame.parentJoint
    children = [c for c in range(1, model.njoints) if model.parents[c] == j]
    if len(children) != 1:
        raise ConfigError("table1.link", f"frame {frame_name!r} hangs on joint "
                          f"{model.names[j]!r}, which has {len(children)} child joints; "
                          "the joint-to-joint line needs exactly one")
    start = frame.placement.actInv(np.zeros(3))
    end = frame.placement.actInv(np.asarray(model.jointPlacements[children[0]].translation))
    return np.array([start, end], dtype=float)


@dataclass(frozen=True)
class Table1Config:
    """One setup of the comparison. ``line``: ``"joint"`` or ``"axis"`` (:data:`LINES`);
    ``n_line``: line points, ``None`` = as many as the link mesh's triangles;
    ``distance_range_m``: box centre to link COM [m]; ``speed_max_mps``: the largest
    relative speed drawn (keeps gamma = 2.75 above eq. 2's bound over the region)."""

    n_draws: int = 100
    line: str = "joint"
    n_line: int | None = None
    box_size: tuple[float, float, float] = (0.08, 0.08, 0.30)   # a forearm-sized box [m]
    distance_range_m: tuple[float, float] = (0.5, 1.0)
    speed_max_mps: float = 1.5
    gamma: float = 2.75                                          # sec. 4.1
    seed: int = 0

    def check(self) -> Table1Config:
        """Return self if valid, else raise :class:`~kssf_qp.errors.ConfigError`."""
        if self.line not in LINES:
            raise ConfigError("table1.line", f"must be one of {', '.join(LINES)}, got "
                                             f"{self.line!r}")
        if not (isinstance(self.n_draws, int) and self.n_draws >= 1):
            raise ConfigError("table1.draws", f"must be an integer >= 1, got {self.n_draws!r}")
        if self.n_line is not None and not (isinstance(self.n_line, int) and self.n_line >= 2):
            raise ConfigError("table1.n_line", f"must be an integer >= 2, got {self.n_line!r}")
        lo, hi = self.distance_range_m
        if not 0.0 < lo <= hi:
            raise ConfigError("table1.distance_range_m",
                              f"must satisfy 0 < min <= max, got {self.distance_range_m}")
        return self


#: The two setups: the paper's (default) and the principal-axis one (module docstring).
SETUPS = {
    "paper": Table1Config(),
    "axis": Table1Config(line="axis", n_line=20, distance_range_m=(0.3, 1.0)),
}
SETUP_TEXT = {
    "paper": "joint-to-joint line, as many line points as mesh triangles, URDF COM, "
             "box 0.5-1.0 m from the COM",
    "axis": "principal axis of the mesh vertices as the line, 20 line points, URDF COM, "
            "box 0.3-1.0 m from the COM",
}


def line_points(vertices: np.ndarray, n: int) -> np.ndarray:
    """``n`` points on the principal axis segment of a vertex cloud (n, 3)."""
    c = vertices.mean(axis=0)
    _, _, vt = np.linalg.svd(vertices - c, full_matrices=False)
    axis = vt[0]
    s = (vertices - c) @ axis
    return c + np.linspace(s.min(), s.max(), n)[:, None] * axis


def segment_points(segment: np.ndarray, n: int) -> np.ndarray:
    """``n`` points evenly spaced from ``segment[0]`` to ``segment[1]`` (n, 3)."""
    a, b = np.asarray(segment, dtype=float)
    return a + np.linspace(0.0, 1.0, n)[:, None] * (b - a)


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
               cfg: Table1Config = Table1Config(), segment: np.ndarray | None = None) -> dict:
    """Compare COM displacement with the line and mesh resultants over random draws.

    ``link_vertices`` (V, 3) and ``link_faces`` (F, 3): the link mesh in the link frame [m];
    ``com_l`` (3,): its centre of mass in the same frame [m]; ``segment`` (2, 3): the
    joint-to-joint segment, required when ``cfg.line == "joint"``.
    """
    cfg.check()
    rng = np.random.default_rng(cfg.seed)
    box = SafetyField.box(np.asarray(cfg.box_size), cfg.gamma)
    tri = link_vertices[link_faces]
    centroids = tri.mean(axis=1)
    areas = 0.5 * np.linalg.norm(np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]), axis=1)
    keep = areas > 0
    centroids, w_mesh = centroids[keep], areas[keep] / areas[keep].sum()
    n_line = int(keep.sum()) if cfg.n_line is None else cfg.n_line
    if cfg.line == "joint":
        if segment is None:
            raise ConfigError("table1.segment", "the joint-to-joint line needs the segment")
        line = segment_points(segment, n_line)
    else:
        line = line_points(link_vertices, n_line)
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
        "line_points": n_line,
        "line_length_m": float(np.linalg.norm(line[-1] - line[0])),
        "line_mid_to_com_m": float(np.linalg.norm(0.5 * (line[0] + line[-1]) - com_l)),
        "draws": cfg.n_draws,
        "resultant": RESULTANT,
        "gamma": cfg.gamma,
        "gamma_margin_min": min_margin,
        "config": {k: (list(v) if isinstance(v, tuple) else v)
                   for k, v in asdict(cfg).items()},
        "measured": out,
        "paper": PAPER,
    }


def run_setup(link: LinkMesh, setup: str = "paper", n_draws: int = 100, seed: int = 0,
              seeds: int = 1) -> dict:
    """:func:`run_table1` for one of :data:`SETUPS` on ``link``; with ``seeds`` > 1 also
    ``seed_range``: per representation and statistic ``[min, max]`` over seeds
    ``seed .. seed + seeds - 1`` (``measured`` is the first)."""
    if setup not in SETUPS:
        raise ConfigError("table1.setup", f"must be one of {', '.join(SETUPS)}, got {setup!r}")
    if not (isinstance(seeds, int) and seeds >= 1):
        raise ConfigError("table1.seeds", f"must be an integer >= 1, got {seeds!r}")
    base = replace(SETUPS[setup], n_draws=n_draws)
    runs = [run_table1(link.vertices, link.faces, link.com, replace(base, seed=seed + k),
                       link.segment) for k in range(seeds)]
    res = dict(runs[0])
    res.update(setup=setup, setup_text=SETUP_TEXT[setup], link=link.name, seeds=seeds)
    if seeds > 1:
        res["seed_range"] = {
            rep: {k: [min(r["measured"][rep][k] for r in runs),
                      max(r["measured"][rep][k] for r in runs)] for k in res["measured"][rep]}
            for rep in ("line", "mesh")}
    return res
