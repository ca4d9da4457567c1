"""RobotModel: a Pinocchio robot reduced to its controlled joints, described by a YAML file.

Built by :meth:`RobotModel.from_yaml` from a robot file (schema in
:mod:`kssf_qp.robot.config`; the shipped ones by :meth:`RobotModel.from_name`) and the URDF
it names (:mod:`kssf_qp.robot.urdf`; example-robot-data's or any other):

* the full URDF model is reduced (``pin.buildReducedModel``) to the controlled joints; every
  other joint is locked at its ``locked_joints`` value (else its neutral value). The q vector
  is the controlled joints in model (URDF tree) order, ``robot.joint_names``; every
  controlled joint must be 1-dof (revolute, prismatic, or continuous read as revolute), so
  ``q`` and ``qdot`` are both (n,).
* limits are the URDF's, with YAML overrides; the neutral posture is 0 clipped to the limits
  unless given.
* control points (sec. 3.2, Remark 4): by default one per moving arm link, the link's centre
  of mass from its own URDF ``<inertial>`` (``com: link``) or of everything rigid with its
  joint (``com: joint``), expressed in the link's body frame (``ControlPoint.offset_l``).
  Internally each point is stored relative to its parent *joint* frame, where Pinocchio's
  Jacobians live.
* link danger sources (sec. 3.1, fig. 7): by default one per moving arm link that has
  geometry, its visual (or collision) meshes baked into the link frame, as a SafetyField
  cached on disk (:mod:`kssf_qp.robot.link_fields`).
* self-collision sets: ``self_collision[arm]`` = the link-source indices whose fields act on
  that arm's control points (dual arm default: all links of the other arm(s), sec. 4.2).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin

from kssf_qp.errors import KssfError, RobotDataError
from kssf_qp.robot.config import RobotConfig, config_error, load_robot_config
from kssf_qp.robot.inertials import body_frame_id, joint_body_com, link_inertial
from kssf_qp.robot.link_fields import LinkFieldCache
from kssf_qp.robot.link_meshes import link_mesh
from kssf_qp.robot.records import Arm, ControlPoint, LinkSource
from kssf_qp.robot.urdf import load_urdf


def _readonly(a: np.ndarray) -> np.ndarray:
    a = np.array(a, dtype=float)
    a.setflags(write=False)
    return a


def _known(names: Sequence[str], limit: int = 40) -> str:
    names = list(names)
    s = ", ".join(names[:limit])
    return s + (f", ... ({len(names)} in all)" if len(names) > limit else "")


class RobotModel:
    """A reduced Pinocchio robot with arms, control points and link danger sources.

    Attributes (all arrays read-only): ``name``; ``n`` controlled joints; ``joint_names``
    (n,); ``q_min``, ``q_max`` (n,) [rad]; ``qdot_max`` (n,) [rad/s]; ``q_neutral`` (n,)
    [rad]; ``arms``; ``control_points``; ``link_sources``; ``self_collision``;
    ``pin_model``, ``collision_model``, ``visual_model`` (reduced); ``capsules`` (lazy,
    :mod:`kssf_qp.robot.capsules`); ``config`` (the validated YAML); ``urdf_path``;
    ``package_dirs`` (where its meshes were found); ``continuous_joints`` (read as revolute);
    ``full_model`` (unreduced, for reference); ``link_meshes`` (a :class:`LinkMesh` per link
    source, in its frame); ``field_cache`` (the
    :class:`LinkFieldCache` used, with its hit/build counters; None without fields).
    """

    def __init__(
        self,
        config: RobotConfig,
        *,
        cache: LinkFieldCache | None = None,
        build_fields: bool = True,
    ):
        self.config = cfg = config
        src = cfg.source
        self.name = cfg.name
        urdf = load_urdf(cfg)
        self.urdf_path, self.package_dirs = urdf.path, urdf.package_dirs
        self.continuous_joints = urdf.continuous
        full, coll, vis = urdf.model, urdf.collision, urdf.visual
        self.full_model = full

        # ---- joints: controlled / locked ------------------------------------------------
        all_joints = [full.names[j] for j in range(1, full.njoints)]
        for i, jn in enumerate(cfg.controlled_joints):
            if jn not in all_joints:
                raise config_error(
                    src,
                    f"controlled_joints[{i}]",
                    f"unknown joint {jn!r}; known: {_known(all_joints)}",
                )
            jm = full.joints[full.getJointId(jn)]
            if jm.nq != 1 or jm.nv != 1:
                raise config_error(
                    src,
                    f"controlled_joints[{i}]",
                    f"joint {jn!r} ({jm.shortname()}) has nq={jm.nq}, nv={jm.nv}; only "
                    "1-dof joints (revolute, continuous, prismatic) can be controlled",
                )
        q_full = pin.neutral(full)
        for jn, val in cfg.locked_joints.items():
            if jn not in all_joints:
                raise config_error(
                    src, f"locked_joints.{jn}", f"unknown joint; known: {_known(all_joints)}"
                )
            jid = full.getJointId(jn)
            jm = full.joints[jid]
            if jm.nq != 1:
                raise config_error(
                    src,
                    f"locked_joints.{jn}",
                    f"joint has nq={jm.nq}; only 1-dof joints can be set",
                )
            lo, hi = full.lowerPositionLimit[jm.idx_q], full.upperPositionLimit[jm.idx_q]
            if not lo - 1e-12 <= val <= hi + 1e-12:
                raise config_error(
                    src, f"locked_joints.{jn}", f"{val:g} outside the URDF limits [{lo:g}, {hi:g}]"
                )
            q_full[jm.idx_q] = val
        lock_ids = [full.getJointId(jn) for jn in all_joints if jn not in cfg.controlled_joints]
        model, (cmodel, vmodel) = pin.buildReducedModel(full, [coll, vis], lock_ids, q_full)
        self.pin_model: pin.Model = model
        self.collision_model: pin.GeometryModel = cmodel
        self.visual_model: pin.GeometryModel = vmodel
        self.q_full_locked = _readonly(q_full)
        if model.nq != model.nv or model.nq != len(cfg.controlled_joints):
            raise RobotDataError(
                f"{src}: reduced model has nq={model.nq}, nv={model.nv}; expected "
                f"{len(cfg.controlled_joints)} 1-dof joints"
            )
        self.n = int(model.nq)
        self.joint_names: tuple[str, ...] = tuple(model.names[j] for j in range(1, model.njoints))
        self._qidx = {jn: model.joints[model.getJointId(jn)].idx_q for jn in self.joint_names}

        # ---- limits and neutral posture ---------------------------------------------------
        q_min = np.array(model.lowerPositionLimit, dtype=float)
        q_max = np.array(model.upperPositionLimit, dtype=float)
        qd_max = np.array(model.velocityLimit, dtype=float)
        for key, table, arr in (
            ("limits.q_min", cfg.q_min, q_min),
            ("limits.q_max", cfg.q_max, q_max),
            ("limits.qdot_max", cfg.qdot_max, qd_max),
        ):
            for jn, val in table.items():
                if jn not in self._qidx:
                    raise config_error(
                        src,
                        f"{key}.{jn}",
                        f"not a controlled joint; controlled: {_known(self.joint_names)}",
                    )
                arr[self._qidx[jn]] = val
        for i, jn in enumerate(self.joint_names):
            if not (np.isfinite(q_min[i]) and np.isfinite(q_max[i]) and q_min[i] < q_max[i]):
                raise config_error(
                    src,
                    f"limits.q_min.{jn}",
                    f"need finite q_min < q_max, got [{q_min[i]:g}, {q_max[i]:g}]",
                )
            if not (np.isfinite(qd_max[i]) and qd_max[i] > 0):
                raise config_error(
                    src,
                    f"limits.qdot_max.{jn}",
                    f"need a finite velocity limit > 0, got {qd_max[i]:g}",
                )
        q0 = np.clip(np.zeros(self.n), q_min, q_max)
        for jn, val in cfg.q_neutral.items():
            if jn not in self._qidx:
                raise config_error(
                    src,
                    f"q_neutral.{jn}",
                    f"not a controlled joint; controlled: {_known(self.joint_names)}",
                )
            i = self._qidx[jn]
            if not q_min[i] <= val <= q_max[i]:
                raise config_error(
                    src,
                    f"q_neutral.{jn}",
                    f"{val:g} outside the limits [{q_min[i]:g}, {q_max[i]:g}]",
                )
            q0[i] = val
        self.q_min, self.q_max = _readonly(q_min), _readonly(q_max)
        self.qdot_max, self.q_neutral = _readonly(qd_max), _readonly(q0)

        # ---- arms, control points, link sources ------------------------------------------
        frame_names = [f.name for f in model.frames]
        joint_arm: dict[int, str] = {}
        for a in cfg.arms:
            for jn in a.joints:
                joint_arm[model.getJointId(jn)] = a.name
        self._joint_arm = joint_arm
        cps = self._build_control_points(cfg, joint_arm)
        sources, meshes = self._select_link_sources(cfg, joint_arm)
        self.link_meshes = meshes  # LinkMesh per link source, in its frame
        if build_fields:
            cache = cache if cache is not None else LinkFieldCache()
            fields = [cache.get(m, cfg.gamma, cfg.weighting) for m in meshes]
        else:
            fields = [None] * len(meshes)
        self.field_cache = cache if build_fields else None
        self.link_sources: list[LinkSource] = [
            LinkSource(nm, arm, fr, f, m.geometry_names)
            for (nm, arm, fr), f, m in zip(sources, fields, meshes, strict=True)
        ]
        self.control_points: list[ControlPoint] = cps

        arms = []
        for ai, a in enumerate(cfg.arms):
            if a.ee_frame not in frame_names:
                raise config_error(
                    src,
                    f"arms.{a.name}.ee_frame",
                    f"unknown frame {a.ee_frame!r}; known: {_known(frame_names)}",
                )
            ee_joint = model.frames[model.getFrameId(a.ee_frame)].parentJoint
            if joint_arm.get(ee_joint) != a.name:
                raise config_error(
                    src,
                    f"arms.{a.name}.ee_frame",
                    f"frame {a.ee_frame!r} hangs on joint {model.names[ee_joint]!r}, which is not "
                    f"a joint of arm {a.name}",
                )
            self._check_chain(a, ai)
            arms.append(
                Arm(
                    name=a.name,
                    ee_frame=a.ee_frame,
                    joint_idx=_readonly_int([self._qidx[jn] for jn in a.joints]),
                    control_point_idx=_readonly_int(
                        [i for i, c in enumerate(cps) if c.arm == a.name]
                    ),
                    link_source_idx=_readonly_int(
                        [i for i, s in enumerate(self.link_sources) if s.arm == a.name]
                    ),
                )
            )
        self.arms: list[Arm] = arms
        self.self_collision: dict[str, list[int]] = self._build_self_collision(cfg)
        self._kin_plan = None  # built lazily by kinematics()
        self._capsules = None  # fitted lazily by the capsules property
        self._hulls: list | None = None  # built lazily by collision_hulls

    # ------------------------------------------------------------------------------------
    @classmethod
    def from_yaml(
        cls,
        path: str | Path,
        overrides: Mapping[str, Any] | None = None,
        *,
        cache: LinkFieldCache | None = None,
        build_fields: bool = True,
    ) -> RobotModel:
        """Build a robot from ``robots/<name>.yaml``; ``overrides`` is deep-merged over the file.

        ``cache``: where link fields are cached (default: ``$KSSF_QP_CACHE`` or
        ``~/.cache/kssf-qp``). ``build_fields=False`` leaves ``LinkSource.field`` as None (for
        tools that only need kinematics or geometry).
        """
        return cls(load_robot_config(path, overrides), cache=cache, build_fields=build_fields)

    @classmethod
    def from_name(
        cls,
        name: str,
        overrides: Mapping[str, Any] | None = None,
        *,
        cache: LinkFieldCache | None = None,
        build_fields: bool = True,
    ) -> RobotModel:
        """Build a robot shipped with the package (``kssf_qp.data.robot_names()``: baxter,
        panda, xarm7, ...) by name; arguments as :meth:`from_yaml`."""
        from kssf_qp.data import robot_file

        return cls.from_yaml(robot_file(name, "name"), overrides, cache=cache,
                             build_fields=build_fields)

    # ------------------------------------------------------------------------------------
    def _check_chain(self, arm_cfg, arm_index: int) -> None:
        """Each arm joint must be on the kinematic chain of the arm's end effector."""
        model = self.pin_model
        ee_joint = model.frames[model.getFrameId(arm_cfg.ee_frame)].parentJoint
        support = set(model.supports[ee_joint])
        for i, jn in enumerate(arm_cfg.joints):
            if model.getJointId(jn) not in support:
                raise config_error(
                    self.config.source,
                    f"arms.{arm_cfg.name}.joints[{i}]",
                    f"joint {jn!r} does not move the end effector {arm_cfg.ee_frame!r}",
                )

    def _child_link_frame(self, joint_id: int) -> int | None:
        """The BODY frame of the URDF link that is the child of joint ``joint_id``."""
        model = self.pin_model
        for fid, f in enumerate(model.frames):
            if (
                f.type == pin.FrameType.BODY
                and f.parentJoint == joint_id
                and model.frames[f.parentFrame].type == pin.FrameType.JOINT
            ):
                return fid
        return None

    def _frame_arm(self, fid: int, key: str, what: str) -> str:
        model = self.pin_model
        j = model.frames[fid].parentJoint
        if j not in self._joint_arm:
            raise config_error(
                self.config.source,
                key,
                f"{what} {model.frames[fid].name!r} does not move with any arm joint (it hangs "
                f"on {model.names[j]!r})",
            )
        return self._joint_arm[j]

    def _build_control_points(self, cfg: RobotConfig, joint_arm) -> list[ControlPoint]:
        model, full, src = self.pin_model, self.full_model, cfg.source
        body_names = [f.name for f in model.frames if f.type == pin.FrameType.BODY]
        frame_names = [f.name for f in model.frames]
        specs = []  # (name, link|None, frame, offset|None, key)
        if cfg.control_points is None:
            for a in cfg.arms:
                for jn in a.joints:
                    fid = self._child_link_frame(model.getJointId(jn))
                    if fid is not None:
                        ln = model.frames[fid].name
                        specs.append((f"{ln}_com", ln, ln, None, f"arms.{a.name}.joints"))
        for p in (*(cfg.control_points or ()), *cfg.extra_points):
            if p.link is not None:
                if p.link not in body_names:
                    raise config_error(
                        src,
                        f"{p.key}.link",
                        f"unknown link {p.link!r}; known: {_known(body_names)}",
                    )
                specs.append((p.name or f"{p.link}_com", p.link, p.link, None, p.key))
            else:
                if p.frame not in frame_names:
                    raise config_error(
                        src,
                        f"{p.key}.frame",
                        f"unknown frame {p.frame!r}; known: {_known(frame_names)}",
                    )
                specs.append((p.name, None, p.frame, np.array(p.offset, dtype=float), p.key))
        names = [s[0] for s in specs]
        dup = sorted({n for n in names if names.count(n) > 1})
        if dup:
            raise config_error(src, "control_points", f"duplicate names: {', '.join(dup)}")
        cps = []
        for name, link, frame, offset, key in specs:
            fid = model.getFrameId(frame)
            arm = self._frame_arm(fid, key, "control point frame")
            if link is not None:
                if cfg.com == "joint":
                    c_j = joint_body_com(model, model.frames[fid].parentJoint)
                    offset = np.array(model.frames[fid].placement.actInv(c_j), dtype=float)
                else:
                    inertial = link_inertial(full, link)
                    if inertial.mass <= 0.0:
                        raise config_error(
                            src,
                            key,
                            f"link {link!r} has no mass in the URDF, so no centre of "
                            "mass; give a control point with 'frame' and 'offset' instead",
                        )
                    offset = inertial.com_l
            cps.append(ControlPoint(name, arm, frame, _readonly(offset)))
        return cps

    def _geometry_model(self, kind: str) -> pin.GeometryModel:
        return self.visual_model if kind == "visual" else self.collision_model

    def _select_link_sources(self, cfg: RobotConfig, joint_arm):
        model, src = self.pin_model, cfg.source
        gm = self._geometry_model(cfg.geometry)
        body_names = [f.name for f in model.frames if f.type == pin.FrameType.BODY]
        by_frame: dict[int, list[int]] = {}
        for gid, go in enumerate(gm.geometryObjects):
            by_frame.setdefault(go.parentFrame, []).append(gid)
        if cfg.link_sources is None:
            links, keys = [], []
            for a in cfg.arms:
                for jn in a.joints:
                    fid = self._child_link_frame(model.getJointId(jn))
                    if fid is not None and (
                        by_frame.get(fid) or model.frames[fid].name in cfg.merge
                    ):
                        links.append(model.frames[fid].name)
                        keys.append(f"arms.{a.name}.joints")
        else:
            links = list(cfg.link_sources)
            keys = [f"link_sources.links[{i}]" for i in range(len(links))]
        for ln in cfg.merge:
            if ln not in links:
                raise config_error(
                    src,
                    f"link_sources.merge.{ln}",
                    f"not a link source; link sources: {_known(links)}",
                )
        sources, meshes = [], []
        for ln, key in zip(links, keys, strict=True):
            fid = body_frame_id(model, ln)
            if fid is None:
                raise config_error(src, key, f"unknown link {ln!r}; known: {_known(body_names)}")
            arm = self._frame_arm(fid, key, "link")
            gids = list(by_frame.get(fid, []))
            for k, extra in enumerate(cfg.merge.get(ln, ())):
                mkey = f"link_sources.merge.{ln}[{k}]"
                efid = body_frame_id(model, extra)
                if efid is None:
                    raise config_error(
                        src, mkey, f"unknown link {extra!r}; known: {_known(body_names)}"
                    )
                if model.frames[efid].parentJoint != model.frames[fid].parentJoint:
                    raise config_error(
                        src, mkey, f"link {extra!r} is not rigid with {ln!r} (different joints)"
                    )
                gids.extend(by_frame.get(efid, []))
            if not gids:
                raise config_error(src, key, f"link {ln!r} has no {cfg.geometry} geometry")
            try:
                mesh = link_mesh(model, gm, fid, gids)
            except KssfError as exc:
                raise config_error(src, key, str(exc)) from exc
            sources.append((ln, arm, ln))
            meshes.append(mesh)
        return sources, meshes

    def _build_self_collision(self, cfg: RobotConfig) -> dict[str, list[int]]:
        src = cfg.source
        arm_names = [a.name for a in cfg.arms]
        ls_names = [s.name for s in self.link_sources]
        out: dict[str, list[int]] = {}
        if cfg.acting is None:
            for a in arm_names:
                out[a] = [i for i, s in enumerate(self.link_sources) if s.arm != a]
            return out
        for a in arm_names:
            idx: list[int] = []
            for k, item in enumerate(cfg.acting.get(a, ())):
                key = f"self_collision.acting.{a}[{k}]"
                if item in arm_names:
                    if item == a:
                        raise config_error(
                            src, key, f"arm {a} cannot act on its own control points"
                        )
                    new = [i for i, s in enumerate(self.link_sources) if s.arm == item]
                elif item in ls_names:
                    i = ls_names.index(item)
                    if self.link_sources[i].arm == a:
                        raise config_error(
                            src, key, f"link source {item!r} belongs to arm {a} itself"
                        )
                    new = [i]
                else:
                    raise config_error(
                        src,
                        key,
                        f"unknown arm or link source {item!r}; arms: {', '.join(arm_names)}; "
                        f"link sources: {_known(ls_names)}",
                    )
                idx.extend(i for i in new if i not in idx)
            out[a] = sorted(idx)
        return out

    # ------------------------------------------------------------------------------------
    def arm(self, name: str) -> Arm:
        """The arm called ``name``; KssfError listing the arms otherwise."""
        for a in self.arms:
            if a.name == name:
                return a
        raise KssfError(f"unknown arm {name!r}; arms: {', '.join(a.name for a in self.arms)}")

    def random_q(self, rng: np.random.Generator) -> np.ndarray:
        """A configuration (n,) drawn uniformly within [q_min, q_max]."""
        return rng.uniform(self.q_min, self.q_max)

    @property
    def capsules(self):
        """The :class:`~kssf_qp.robot.capsules.CapsuleSet` containing the moving collision
        geometry (fitted on first use, a fraction of a second)."""
        if self._capsules is None:
            from kssf_qp.robot.capsules import fit_capsules

            self._capsules = fit_capsules(self)
        return self._capsules

    @property
    def collision_hulls(self) -> list:
        """Per geometry object of ``collision_model``: its convex hull (``coal.Convex``) if
        its mesh is convex, else None (:func:`kssf_qp.robot.collision.convex_hull_if_convex`;
        built on first use, then shared by every checker of this robot)."""
        if self._hulls is None:
            from kssf_qp.robot.collision import convex_hull_if_convex

            self._hulls = [convex_hull_if_convex(go.geometry)
                           for go in self.collision_model.geometryObjects]
        return self._hulls

    def kinematics(self, q, qdot=None):
        """Run Pinocchio once for ``(q, qdot)`` and return a :class:`Kinematics`."""
        plan = self._kin_plan
        if plan is None:  # the import stays off the per-tick path (~0.5 us per call)
            from kssf_qp.robot.kinematics import KinematicsPlan

            plan = self._kin_plan = KinematicsPlan(self)
        return plan.compute(q, qdot)

    def __repr__(self) -> str:
        return (
            f"RobotModel({self.name!r}, n={self.n}, arms={[a.name for a in self.arms]}, "
            f"control_points={len(self.control_points)}, link_sources={len(self.link_sources)})"
        )


def _readonly_int(values) -> np.ndarray:
    a = np.array(values, dtype=np.int64).reshape(-1)
    a.setflags(write=False)
    return a
