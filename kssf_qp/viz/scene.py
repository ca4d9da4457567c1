"""The viewer's scene: which nodes exist, what they look like, where they are at a frame.

Shared by the live view (``kssf_qp.viz.live``) and the offline recording
(``kssf_qp.viz.recording``) so both show the same content:

* ``kssf/robot/<geometry>``: every visual geometry of the robot, placed at Pinocchio's
  ``oMg`` (world placement of the geometry frame);
* ``kssf/sources/<name>``: every obstacle / human source at its ``T_wl`` (``self`` sources
  are robot links, already drawn, and are skipped);
* ``kssf/cp/<name>``: a sphere at each control point, coloured by its arm's m;
* ``kssf/arrows/<name>``: the evasive displacement dp0 (eq. 11) at each control point (cyan);
* ``kssf/m/<arm>``: a sphere at each arm's end effector coloured by m (red 0, green 1);
* ``kssf/floor``: a floor grid under the robot's lowest point, spanning the framed scene
  (static; meshcat's own 20 m grid is hidden: seen from above at a distance only its far
  part shows, as a band that looks as if it were above the robot).

Node paths are meshcat paths (``/meshcat/...``); each node's object sits at
``<path>/<object>`` and its transform (4,4, world, SI) on the node itself.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import meshcat.geometry as mg
import numpy as np
import pinocchio as pin
from meshcat.commands import SetObject, SetProperty, SetTransform
from meshcat.path import Path as McPath

from kssf_qp.errors import ConfigError
from kssf_qp.sim.run_meta import ArmMeta, ControlPointMeta, SourceMeta
from kssf_qp.viz.arrows import arrow_transforms, unit_arrow_mesh
from kssf_qp.viz.colors import M_RED, SOURCE_OPACITY, SOURCE_RGB, m_to_rgb, rgb_to_hex
from kssf_qp.viz.robot_meshes import VisualMesh, visual_meshes

ROOT = "kssf"
CP_RADIUS_M = 0.02
M_INDICATOR_RADIUS_M = 0.04
#: dp0 arrows are cyan: distinct from the m colours and from robot/source colours.
ARROW_RGB = np.array([0.1, 0.85, 0.95])
#: the legend's line for the viewer's grid and axis triad at the origin
WORLD_FRAME_TEXT = "grid and axes at the origin: the world frame (x red, y green, z blue)"
#: Camera placement (:meth:`SceneLayout.camera_commands`): direction from the framed
#: centre (world; in front of the robot's +x, to its right, from above), meshcat's vertical
#: field of view [deg], the narrowest window aspect ratio the framing allows for, and the
#: distance margin.
CAMERA_DIRECTION = np.array([0.62, -0.5, 0.3])
CAMERA_FOV_DEG = 75.0
CAMERA_MIN_ASPECT = 4.0 / 3.0
CAMERA_MARGIN = 1.08
#: The floor grid: node path, line spacing [m] (every 4th line darker: 1 m), margin
#: around the framed scene [m], colours of the minor and major lines.
FLOOR_PATH = f"{ROOT}/floor"
FLOOR_STEP_M = 0.25
FLOOR_MARGIN_M = 0.5
FLOOR_RGB = ((0.55, 0.55, 0.6), (0.25, 0.25, 0.3))
#: Robot configurations a recording's framing and grid height consider at most.
VIEW_MAX_CONFIGS = 12
_ROT_X_90 = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]])


def _safe(name: str) -> str:
    return str(name).replace("/", "_").replace(" ", "_") or "_"


def mc_path(path: str) -> McPath:
    """meshcat Path object for ``'kssf/robot/x'`` -> ``/meshcat/kssf/robot/x``."""
    return McPath(("meshcat", *path.split("/")))


@dataclass(frozen=True)
class NodeColor:
    """A node whose material colour follows m: ``arm`` index, ``base`` RGB and ``mix``.

    ``mode == "m"`` (markers): colour = (1 - mix) base + mix m_to_rgb(m[arm]).
    ``mode == "danger"`` (robot links): colour = base + mix (1 - m) (M_RED - base), i.e.
    the link's own colour while m = 1, shifting toward red as the task is relaxed.
    """

    path: str
    arm: int
    base: tuple[float, float, float]
    mix: float
    mode: str = "m"


class SceneLayout:
    """Nodes of one robot + sources + control points scene, and their state per frame.

    ``pin_model``/``visual_model``: the (reduced) Pinocchio model whose q the run holds and
    its visual GeometryModel. ``arrow_ref``: |dp0| drawn at full length
    ``arrow_max_len_m`` [m] (None: the caller sets it later, e.g. from the run).
    ``tint_robot``: blend the links of each arm with its m colour (recordings).
    """

    def __init__(
        self,
        pin_model,
        visual_model,
        sources: Sequence[SourceMeta] = (),
        control_points: Sequence[ControlPointMeta] = (),
        arms: Sequence[ArmMeta] = (),
        *,
        arrow_max_len_m: float = 0.3,
        arrow_ref: float | None = None,
        max_triangles: int | None = None,
        tint_robot: bool = True,
    ):
        if not (np.isfinite(arrow_max_len_m) and arrow_max_len_m > 0):
            raise ConfigError("arrow_max_len_m", f"must be > 0 [m], got {arrow_max_len_m}")
        self.model = pin_model
        self.data = pin_model.createData()
        self.meshes: list[VisualMesh] = visual_meshes(visual_model, max_triangles)
        self.sources = list(sources)
        self.control_points = list(control_points)
        self.arms = list(arms)
        self.arrow_max_len_m = float(arrow_max_len_m)
        self.arrow_ref = arrow_ref
        self.tint_robot = tint_robot
        self._ee_frames = []
        for a in self.arms:
            fid = pin_model.getFrameId(a.ee_frame) if a.ee_frame else pin_model.nframes
            self._ee_frames.append(fid if fid < pin_model.nframes else None)

        self.robot_paths = [f"{ROOT}/robot/{_safe(m.name)}" for m in self.meshes]
        self.source_index = [i for i, s in enumerate(self.sources) if s.kind != "self"]
        self.source_paths = [
            f"{ROOT}/sources/{_safe(self.sources[i].name)}" for i in self.source_index
        ]
        self.cp_paths = [f"{ROOT}/cp/{_safe(c.name)}" for c in self.control_points]
        self.arrow_paths = [f"{ROOT}/arrows/{_safe(c.name)}" for c in self.control_points]
        self._arrow_set = set(self.arrow_paths)
        self.m_paths = [
            f"{ROOT}/m/{_safe(a.name)}"
            for a, f in zip(self.arms, self._ee_frames, strict=True)
            if f is not None
        ]
        self._m_arms = [i for i, f in enumerate(self._ee_frames) if f is not None]
        #: every node whose transform changes per frame, in the order of ``transforms``
        self.node_paths = (
            self.robot_paths + self.source_paths + self.cp_paths + self.arrow_paths + self.m_paths
        )
        if len(set(self.node_paths)) != len(self.node_paths):
            dup = sorted({p for p in self.node_paths if self.node_paths.count(p) > 1})
            raise ConfigError("scene", f"node names must be unique, duplicated: {dup}")
        self.colors = self._node_colors()

    # ---- static content -------------------------------------------------------------
    def _arm_of_joint(self) -> dict[int, int]:
        """Pinocchio joint id -> arm index, from the arms' q indices (joint_idx)."""
        out: dict[int, int] = {}
        for ai, arm in enumerate(self.arms):
            roots = set()
            for qi in arm.joint_idx:
                for jid in range(1, self.model.njoints):
                    j = self.model.joints[jid]
                    if j.idx_q <= qi < j.idx_q + j.nq:
                        roots.add(jid)
            for jid in range(1, self.model.njoints):
                k = jid
                while k > 0:
                    if k in roots:
                        out[jid] = ai
                        break
                    k = self.model.parents[k]
        return out

    def _node_colors(self) -> list[NodeColor]:
        cols = []
        arm_of = self._arm_of_joint() if self.tint_robot else {}
        for mesh, path in zip(self.meshes, self.robot_paths, strict=True):
            if mesh.parent_joint in arm_of:
                cols.append(
                    NodeColor(path, arm_of[mesh.parent_joint], tuple(mesh.rgba[:3]), 0.7, "danger")
                )
        for c, p in zip(self.control_points, self.cp_paths, strict=True):
            if c.arm_index >= 0:
                cols.append(NodeColor(p, c.arm_index, (1.0, 1.0, 1.0), 1.0))
        for ai, p in zip(self._m_arms, self.m_paths, strict=True):
            cols.append(NodeColor(p, ai, (1.0, 1.0, 1.0), 1.0))
        return cols

    def color_of(self, nc: NodeColor, m: np.ndarray) -> np.ndarray:
        """(3,) displayed RGB of a tinted node for the arms' m (A,)."""
        mm = m[nc.arm] if nc.arm < len(m) else np.nan
        base = np.asarray(nc.base, dtype=float)
        if nc.mode == "danger":
            w = nc.mix * (1.0 - float(np.clip(mm, 0.0, 1.0))) if np.isfinite(mm) else 0.0
            return base + w * (M_RED - base)
        return (1.0 - nc.mix) * base + nc.mix * m_to_rgb(mm)

    def robot_object(self, i: int) -> mg.Mesh:
        mesh = self.meshes[i]
        mat = mg.MeshPhongMaterial(
            color=rgb_to_hex(mesh.rgba[:3]), opacity=float(mesh.rgba[3]), shininess=30
        )
        return mg.Mesh(mg.TriangularMeshGeometry(mesh.vertices, mesh.faces), mat)

    def marker_object(self, path: str, rgb: np.ndarray) -> mg.Mesh:
        """Object of a cp sphere, arrow or m indicator node in colour rgb (3,)."""
        if path.startswith(f"{ROOT}/arrows/"):
            v, f = unit_arrow_mesh()
            geom = mg.TriangularMeshGeometry(v, f)
        elif path.startswith(f"{ROOT}/m/"):
            geom = mg.Sphere(M_INDICATOR_RADIUS_M)
        else:
            geom = mg.Sphere(CP_RADIUS_M)
        opacity = 0.7 if path.startswith(f"{ROOT}/m/") else 1.0
        return mg.Mesh(geom, mg.MeshPhongMaterial(color=rgb_to_hex(rgb), opacity=opacity))

    def static_commands(self, m0: np.ndarray | None = None) -> list:
        """meshcat commands creating every object (robot, sources, markers)."""
        cmds: list = [
            SetObject(self.robot_object(i), path=mc_path(p)) for i, p in enumerate(self.robot_paths)
        ]
        for si, path in zip(self.source_index, self.source_paths, strict=True):
            src = self.sources[si]
            rgb = SOURCE_RGB.get(src.kind, SOURCE_RGB["obstacle"])
            mat = mg.MeshPhongMaterial(color=rgb_to_hex(rgb), opacity=SOURCE_OPACITY)
            g = src.geometry
            if g is None:
                geom = mg.Sphere(0.03)
            elif g.kind == "box":
                geom = mg.Box(list(map(float, g.size)))
            else:
                geom = mg.TriangularMeshGeometry(g.vertices, g.faces)
            cmds.append(SetObject(mg.Mesh(geom, mat), path=mc_path(path)))
        m0 = np.ones(len(self.arms)) if m0 is None else np.asarray(m0, dtype=float)
        tinted = {nc.path: nc for nc in self.colors}
        for path in self.cp_paths + self.arrow_paths + self.m_paths:
            nc = tinted.get(path)
            if path in self._arrow_set:
                rgb = ARROW_RGB
            else:
                rgb = self.color_of(nc, m0) if nc else np.array([0.9, 0.9, 0.9])
            cmds.append(SetObject(self.marker_object(path, rgb), path=mc_path(path)))
        return cmds

    def legend(self) -> list[tuple[str, str]]:
        """What the scene's colours mean: ``(css colour, text)`` per kind of node present."""
        hexc = lambda rgb: f"#{rgb_to_hex(rgb):06x}"  # noqa: E731
        items = []
        if self.tint_robot and any(nc.mode == "danger" for nc in self.colors):
            items.append((hexc(M_RED), "arm links blend from their own colour to red as the "
                                       "task is relaxed (m from 1 to 0: the arm only evades; "
                                       "on a red robot, read m on the spheres)"))
        if self.m_paths or self.cp_paths:
            gradient = (f"linear-gradient(90deg, {hexc(m_to_rgb(0.0))}, "
                        f"{hexc(m_to_rgb(0.5))}, {hexc(m_to_rgb(1.0))})")
            what = ("large sphere: end effector" if self.m_paths else "")
            what += ("; small spheres: control points" if self.cp_paths else "")
            items.append((gradient, f"{what.lstrip('; ')}, coloured by m (red 0, green 1)"))
        if self.arrow_paths:
            ref = (f"; {self.arrow_max_len_m:g} m long at |dp0| = {self.arrow_ref:.3g} m, "
                   "the run's largest") if self.arrow_ref else ""
            items.append((hexc(ARROW_RGB), "evasive displacement dp0 at the control points "
                                           f"(eq. 11), length in proportion to |dp0|{ref}"))
        kinds = {self.sources[i].kind for i in self.source_index}
        for kind, text in (("human", "human (boxes)"), ("obstacle", "obstacle")):
            if kind in kinds:
                items.append((hexc(SOURCE_RGB[kind]), text))
        items.append(("#888888", WORLD_FRAME_TEXT))  # the viewer's own grid and axes
        return items

    def arrow_tips(self, frames: np.ndarray) -> np.ndarray:
        """(K,3) the tips [m, world] of the dp0 arrows in per-frame node transforms
        ``frames`` (F, N, 4, 4) in ``node_paths`` order (hidden arrows give their base)."""
        k0 = len(self.robot_paths) + len(self.source_paths) + len(self.cp_paths)
        T = np.asarray(frames, dtype=float)[:, k0:k0 + len(self.arrow_paths)].reshape(-1, 4, 4)
        tips = T[:, :3, 3] + T[:, :3, 2]
        return tips[np.all(np.isfinite(tips), axis=1)]

    def robot_points(self, q: np.ndarray) -> np.ndarray:
        """(K,3) every robot mesh vertex [m, world] at ``q`` ((nq,) one configuration or
        (F,nq) several; at most :data:`VIEW_MAX_CONFIGS` of them, evenly spread, are used)."""
        qs = spread_evenly(np.asarray(q, dtype=float).reshape(-1, self.model.nq), VIEW_MAX_CONFIGS)
        pts = []
        for qk in qs:
            T = self.transforms(qk)[: len(self.robot_paths)]
            pts += [
                (T[i, :3, :3] @ m.vertices.T.astype(float)).T + T[i, :3, 3]
                for i, m in enumerate(self.meshes)
            ]
        return np.vstack(pts) if pts else np.zeros((1, 3))

    def source_points(self, source_T: np.ndarray | None) -> np.ndarray:
        """(K,3) every source's box corners / mesh vertices [m, world] at each pose of
        ``source_T`` ((S,4,4) one instant or (F,S,4,4) several; at most 60 instants)."""
        pts = []
        if source_T is not None and self.source_index:
            poses = np.asarray(source_T, dtype=float).reshape(-1, len(self.sources), 4, 4)
            poses = spread_evenly(poses, 60)
            for si in self.source_index:
                local = _source_points(self.sources[si])
                for T_wl in poses[:, si]:
                    if np.all(np.isfinite(T_wl)):
                        pts.append(local @ T_wl[:3, :3].T + T_wl[:3, 3])
        return np.vstack(pts) if pts else np.zeros((0, 3))

    def camera_commands(self, q: np.ndarray, source_T: np.ndarray | None = None,
                        extra_points: np.ndarray | None = None) -> list:
        """Camera and floor commands: the view frames the robot at ``q`` ((nq,) or (F,nq),
        see :meth:`robot_points`), the sources at ``source_T`` (see
        :meth:`source_points`) and ``extra_points`` (K,3) [m, world] (e.g. the arrows'
        tips, :meth:`arrow_tips`); the floor grid lies under the robot's lowest point.

        meshcat's orbit controls look at the world origin of its three.js scene, so the
        scene root is shifted to put the framed centre there (the ``/meshcat`` subtree and
        the grid move with it; node poses relative to ``/meshcat`` are unchanged) and the
        camera rig is moved back by the same amount. The camera sits in the direction
        :data:`CAMERA_DIRECTION` from the centre, at the distance at which every view point
        is inside a ``CAMERA_FOV_DEG`` vertical field of view at aspect ratio
        :data:`CAMERA_MIN_ASPECT` or wider, plus :data:`CAMERA_MARGIN`.
        """
        robot_pts = self.robot_points(q)
        extra = np.zeros((0, 3)) if extra_points is None else np.asarray(
            extra_points, dtype=float).reshape(-1, 3)
        allp = np.vstack([robot_pts, self.source_points(source_T), extra])
        lo, hi = allp.min(axis=0), allp.max(axis=0)
        centre = 0.5 * (lo + hi)
        rel = CAMERA_DIRECTION / np.linalg.norm(CAMERA_DIRECTION) * _fit_distance(allp - centre)
        floor = np.eye(4)
        floor[2, 3] = robot_pts[:, 2].min()
        root = np.eye(4)
        root[:3, :3] = _ROT_X_90.T  # meshcat's z-up world in three.js' y-up scene
        root[:3, 3] = _ROT_X_90.T @ -centre
        rig = np.eye(4)
        rig[:3, 3] = centre
        # the camera object lives in a frame rotated by +90 deg about x: (x, y, z)_world
        # -> (x, z, -y)
        return [
            SetTransform(root, McPath(())),
            SetProperty("visible", False, McPath(("Grid",))),
            SetObject(_floor_object(lo[:2], hi[:2]), path=mc_path(FLOOR_PATH)),
            SetTransform(floor, mc_path(FLOOR_PATH)),
            SetTransform(rig, McPath(("Cameras", "default"))),
            SetProperty(
                "position",
                [float(rel[0]), float(rel[2]), float(-rel[1])],
                McPath(("Cameras", "default", "rotated", "<object>")),
            ),
        ]

    # ---- pickling (the live view's sender process gets a copy) ------------------------
    def __getstate__(self) -> dict:
        state = dict(self.__dict__)
        state.pop("data")
        return state

    def __setstate__(self, state: dict) -> None:
        self.__dict__.update(state)
        self.data = self.model.createData()

    # ---- per-frame state ------------------------------------------------------------
    def transforms(
        self,
        q: np.ndarray,
        source_T: np.ndarray | None = None,
        cp_pos: np.ndarray | None = None,
        dp0: np.ndarray | None = None,
    ) -> np.ndarray:
        """(N,4,4) world transforms of ``node_paths`` for one frame.

        q (nq,); source_T (S,4,4); cp_pos, dp0 (P,3). Missing optional inputs leave the
        corresponding nodes at the identity (arrows hidden).
        """
        q = np.asarray(q, dtype=float).reshape(-1)
        if q.shape != (self.model.nq,) or not np.all(np.isfinite(q)):
            raise ConfigError("q", f"must be {self.model.nq} finite numbers, got {q.shape}")
        pin.forwardKinematics(self.model, self.data, q)
        oMi = self.data.oMi
        out = [oMi[m.parent_joint].homogeneous @ m.placement for m in self.meshes]
        S = len(self.sources)
        if source_T is not None:
            source_T = np.asarray(source_T, dtype=float)
            if source_T.shape != (S, 4, 4):
                raise ConfigError("source_T", f"must have shape ({S},4,4), got {source_T.shape}")
            for si in self.source_index:
                T = source_T[si]
                out.append(T if np.all(np.isfinite(T)) else _hidden())
        else:
            out += [np.eye(4)] * len(self.source_index)
        P = len(self.control_points)
        cp = _points(cp_pos, P, "cp_pos")
        for p in cp:
            T = np.eye(4)
            if np.all(np.isfinite(p)):
                T[:3, 3] = p
            else:
                T = _hidden()
            out.append(T)
        d = _points(dp0, P, "dp0") if dp0 is not None else np.full((P, 3), np.nan)
        ref = self.arrow_ref if self.arrow_ref is not None else np.nan
        out += list(arrow_transforms(cp, d, ref, self.arrow_max_len_m))
        for ai in self._m_arms:
            fid = self._ee_frames[ai]
            pin.updateFramePlacement(self.model, self.data, fid)
            T = np.eye(4)
            T[:3, 3] = self.data.oMf[fid].translation
            out.append(T)
        return np.asarray(out, dtype=float).reshape(-1, 4, 4)


def _floor_object(lo_xy: np.ndarray, hi_xy: np.ndarray) -> mg.LineSegments:
    """Grid lines in the plane z = 0 covering [lo_xy, hi_xy] plus FLOOR_MARGIN_M, on
    multiples of FLOOR_STEP_M (multiples of 1 m in the darker colour)."""
    step = FLOOR_STEP_M
    a = np.floor((np.asarray(lo_xy) - FLOOR_MARGIN_M) / step).astype(int)
    b = np.ceil((np.asarray(hi_xy) + FLOOR_MARGIN_M) / step).astype(int)
    (x0, y0), (x1, y1) = a * step, b * step
    pts, cols = [], []
    for axis in (0, 1):
        for k in range(a[axis], b[axis] + 1):
            c = k * step
            ends = ((c, y0), (c, y1)) if axis == 0 else ((x0, c), (x1, c))
            pts += [(e[0], e[1], 0.0) for e in ends]
            cols += [FLOOR_RGB[k % 4 == 0]] * 2
    geom = mg.PointsGeometry(np.array(pts).T, color=np.array(cols).T)
    return mg.LineSegments(geom, mg.LineBasicMaterial(vertexColors=True))


def spread_evenly(x: np.ndarray, n: int) -> np.ndarray:
    """At most ``n`` entries of ``x`` (along axis 0), evenly spread, first and last kept."""
    if len(x) <= n:
        return x
    return x[np.unique(np.linspace(0, len(x) - 1, n).astype(int))]


def _fit_distance(p: np.ndarray) -> float:
    """Camera distance from the centre along CAMERA_DIRECTION at which all points ``p``
    (K,3, relative to the centre) are inside the view frustum, times CAMERA_MARGIN."""
    back = CAMERA_DIRECTION / np.linalg.norm(CAMERA_DIRECTION)  # centre -> camera
    right = np.cross(np.array([0.0, 0.0, 1.0]), back)
    right /= np.linalg.norm(right)
    up = np.cross(back, right)
    tan_v = np.tan(np.radians(CAMERA_FOV_DEG) / 2)
    tan_h = tan_v * CAMERA_MIN_ASPECT
    z = p @ back
    need = np.maximum(np.abs(p @ up) / tan_v, np.abs(p @ right) / tan_h) + z
    return float(max(need.max(), 0.3) * CAMERA_MARGIN)


def _source_points(src: SourceMeta) -> np.ndarray:
    """(K,3) points of a source's geometry in its body frame (box corners, mesh vertices,
    or the origin when the run holds no geometry)."""
    g = src.geometry
    if g is None:
        return np.zeros((1, 3))
    if g.kind == "box":
        corners = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)])
        return 0.5 * corners * np.asarray(g.size, dtype=float)
    return np.asarray(g.vertices, dtype=float)


def _hidden() -> np.ndarray:
    T = np.eye(4)
    T[:3, :3] *= 1e-5
    return T


def _points(x: np.ndarray | None, P: int, name: str) -> np.ndarray:
    if x is None:
        return np.full((P, 3), np.nan)
    x = np.asarray(x, dtype=float)
    if x.shape != (P, 3):
        raise ConfigError(name, f"must have shape ({P},3), got {x.shape}")
    return x
