"""Build valid ``run.npz`` data from a Panda or Baxter trajectory, straight from Pinocchio.

Independent of the simulator: joints follow smooth sinusoids inside their limits, a box
obstacle moves on a line, a 'human' forearm box approaches; control points are link
origins, dp0 points away from the nearest box with length 1/d^2, m drops with distance.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pinocchio as pin

from kssf_qp.sim.run_file import RunData

SHARE = Path(pin.__file__).resolve()
for _ in range(12):
    SHARE = SHARE.parent
    if (SHARE / "share" / "example-robot-data").is_dir():
        SHARE = SHARE / "share"
        break
ROBOTS = SHARE / "example-robot-data" / "robots"

SPECS = {
    "panda": {
        "urdf": ROBOTS / "panda_description" / "urdf" / "panda.urdf",
        "arms": [
            {
                "name": "arm",
                "ee_frame": "panda_hand",
                "joints": [f"panda_joint{i}" for i in range(1, 8)],
                "cps": ["panda_link4", "panda_link6", "panda_hand"],
            }
        ],
    },
    "baxter": {
        "urdf": ROBOTS / "baxter_description" / "urdf" / "baxter.urdf",
        "arms": [
            {
                "name": side,
                "ee_frame": f"{side}_gripper",
                "joints": [f"{side}_{j}" for j in ("s0", "s1", "e0", "e1", "w0", "w1", "w2")],
                "cps": [f"{side}_lower_elbow", f"{side}_lower_forearm", f"{side}_gripper"],
            }
            for side in ("left", "right")
        ],
    },
}


@dataclass
class Robot:
    name: str
    model: pin.Model
    visual: pin.GeometryModel


def load_robot(name: str) -> Robot:
    urdf = str(SPECS[name]["urdf"])
    model = pin.buildModelFromUrdf(urdf)
    visual = pin.buildGeomFromUrdf(model, urdf, pin.GeometryType.VISUAL, package_dirs=[str(SHARE)])
    return Robot(name, model, visual)


def make_run(
    robot: Robot, duration_s: float = 2.0, period_s: float = 0.004, seed: int = 0
) -> RunData:
    """A run of ``duration_s`` sampled every ``period_s`` for ``robot`` (see module doc)."""
    rng = np.random.default_rng(seed)
    model, spec = robot.model, SPECS[robot.name]
    data = model.createData()
    t = np.arange(0.0, duration_s + 1e-9, period_s)
    T = len(t)
    lo, hi = model.lowerPositionLimit, model.upperPositionLimit
    mid = 0.5 * (lo + hi)
    amp = 0.25 * (hi - lo) * rng.uniform(0.3, 1.0, model.nq)
    w = rng.uniform(0.5, 2.0, model.nq)
    ph = rng.uniform(0, 2 * np.pi, model.nq)
    q = mid + amp * np.sin(w * t[:, None] + ph)
    qdot = amp * w * np.cos(w * t[:, None] + ph)

    arms = spec["arms"]
    A = len(arms)
    cp_frames = [(ai, f) for ai, a in enumerate(arms) for f in a["cps"]]
    P = len(cp_frames)
    # sources: an obstacle box moving on a line and a human forearm box approaching
    box_size = [0.2, 0.3, 0.25]
    arm_size = [0.35, 0.09, 0.09]
    source_T = np.tile(np.eye(4), (T, 2, 1, 1))
    source_T[:, 0, :3, 3] = np.array([0.7, -0.4, 0.3]) + np.outer(t / duration_s, [0.0, 0.8, 0.0])
    c, s = np.cos(0.4 * t), np.sin(0.4 * t)
    source_T[:, 1, 0, 0], source_T[:, 1, 0, 1] = c, -s
    source_T[:, 1, 1, 0], source_T[:, 1, 1, 1] = s, c
    source_T[:, 1, :3, 3] = np.array([1.2, 0.3, 0.5]) - np.outer(t / duration_s, [0.5, 0.0, 0.0])

    cp_pos = np.zeros((T, P, 3))
    ee_pos = np.zeros((T, A, 3))
    fids = [model.getFrameId(f) for _, f in cp_frames]
    ee_ids = [model.getFrameId(a["ee_frame"]) for a in arms]
    for k in range(T):
        pin.framesForwardKinematics(model, data, q[k])
        cp_pos[k] = [data.oMf[f].translation for f in fids]
        ee_pos[k] = [data.oMf[f].translation for f in ee_ids]
    centres = source_T[:, :, :3, 3]  # (T,S,3)
    diff = cp_pos[:, :, None, :] - centres[:, None, :, :]  # (T,P,S,3)
    d = np.linalg.norm(diff, axis=-1)
    dp0 = np.sum(diff / d[..., None] ** 3, axis=2)  # away from sources, 1/d^2
    d_obs = d[:, :, 0].min(axis=1) - 0.15
    d_hum = d[:, :, 1].min(axis=1) - 0.1
    m = np.zeros((T, A))
    sf = np.zeros((T, A))
    for ai in range(A):
        cols = [i for i, (a, _) in enumerate(cp_frames) if a == ai]
        sf[:, ai] = np.linalg.norm(dp0[:, cols], axis=-1).sum(axis=1)
        m[:, ai] = np.clip((1.0 / sf[:, ai] - 0.05) / 0.2, 0.0, 1.0)
    d_self = np.full(T, np.nan) if A == 1 else np.linalg.norm(ee_pos[:, 0] - ee_pos[:, 1], axis=1)

    joint_idx = []
    for a in arms:
        joint_idx.append([int(model.joints[model.getJointId(j)].idx_q) for j in a["joints"]])
    meta = {
        "robot_yaml": f"robots/{robot.name}.yaml",
        "joint_names": [model.names[j] for j in range(1, model.njoints)],
        "arms": [
            {"name": a["name"], "ee_frame": a["ee_frame"], "joint_idx": ji}
            for a, ji in zip(arms, joint_idx, strict=True)
        ],
        "sources": [
            {"name": "box", "kind": "obstacle", "geometry": {"type": "box", "size": box_size}},
            {"name": "forearm", "kind": "human", "geometry": {"type": "box", "size": arm_size}},
        ],
        "control_points": [
            {"name": f"cp_{f}", "arm": arms[ai]["name"], "frame_name": f} for ai, f in cp_frames
        ],
        "period_s": period_s,
        "controller": "fixture",
        "task": f"fixture_{robot.name}",
        "qdot_max": [2.0] * model.nq,
    }
    arrays = {
        "t": t,
        "q": q,
        "qdot": qdot,
        "m": m,
        "sf": sf,
        "ee_pos_err": 0.01 * (1 - m),
        "ee_rot_err": 0.02 * (1 - m),
        "ee_pos": ee_pos,
        "d_human": d_hum,
        "d_obstacle": d_obs,
        "d_self": d_self,
        "d_source": np.stack([d_obs, d_hum], axis=1),
        "tick_us": rng.uniform(200, 400, T),
        "stopped": np.zeros(T, dtype=bool),
        "nonfinite": np.zeros(T, dtype=bool),
        "slack": np.zeros(T),
        "fallback": np.zeros(T, dtype=bool),
        "escape": np.zeros(T, dtype=bool),
        "constraint_rows": np.zeros(T, dtype=np.int32),
        "ee_pos_des": ee_pos[:1].repeat(T, axis=0),
        "source_T": source_T,
        "dp0": dp0,
        "cp_pos": cp_pos,
    }
    return RunData.from_arrays(arrays, meta)
