"""Centres of mass of URDF links, recovered from a Pinocchio model.

Pinocchio merges the ``<inertial>`` of every link rigidly attached to a joint (through fixed
joints) into ``model.inertias[j]``, expressed in the joint frame; the inertial of each link
attached by a fixed joint is kept on that fixed-joint frame (``frame.inertia``, in the frame
of the child link). So, in a model built straight from the URDF (not reduced),

    own inertial of the child link of joint j = inertias[j] - sum_f placement_f . inertia_f

over the fixed-joint frames f whose parent joint is j. With masses m and centres c (joint
frame, [m]) the own centre of mass is ``(M c_M - sum m_f c_f) / (M - sum m_f)``.

(The reduced model is not used for this: locking a joint turns it into a fixed-joint frame
carrying the inertia of its whole subtree, which would be counted twice.)
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
import pinocchio as pin


class LinkInertial(NamedTuple):
    """Mass [kg] and centre of mass ``com_l`` (3,) [m] of one URDF link, in its own frame."""

    mass: float
    com_l: np.ndarray


def body_frame_id(model: pin.Model, link: str) -> int | None:
    """Id of the BODY frame called ``link`` (a URDF link), or None."""
    for fid, f in enumerate(model.frames):
        if f.name == link and f.type == pin.FrameType.BODY:
            return fid
    return None


def link_inertial(model: pin.Model, link: str) -> LinkInertial:
    """The own URDF inertial of ``link`` (mass, COM in the link frame) from a full model.

    ``model`` must be built from the URDF without reduction. Raises KeyError for unknown links.
    """
    fid = body_frame_id(model, link)
    if fid is None:
        raise KeyError(link)
    body = model.frames[fid]
    prev = model.frames[body.parentFrame]
    if prev.type == pin.FrameType.FIXED_JOINT:
        # A link on a fixed joint: its own inertial is stored on the fixed-joint frame, in the
        # frame of the fixed joint, which is the child link's frame.
        inertia = prev.inertia
        m = float(inertia.mass)
        com_prev = np.array(inertia.lever, dtype=float)
        # Express in the body frame (identical placements for URDF links; kept general).
        p_j = prev.placement.act(com_prev)
        return LinkInertial(m, np.array(body.placement.actInv(p_j), dtype=float))
    j = body.parentJoint
    total = model.inertias[j]
    m_tot = float(total.mass)
    moment = m_tot * np.array(total.lever, dtype=float)
    for f in model.frames:
        if f.type == pin.FrameType.FIXED_JOINT and f.parentJoint == j:
            mf = float(f.inertia.mass)
            if mf > 0.0:
                moment -= mf * np.array(f.placement.act(f.inertia.lever), dtype=float)
                m_tot -= mf
    if m_tot <= 1e-12:
        return LinkInertial(0.0, np.zeros(3))
    c_j = moment / m_tot
    return LinkInertial(m_tot, np.array(body.placement.actInv(c_j), dtype=float))


def joint_body_com(model: pin.Model, joint_id: int) -> np.ndarray:
    """COM (3,) [m] of everything rigid with joint ``joint_id``, in the joint frame."""
    return np.array(model.inertias[joint_id].lever, dtype=float)
