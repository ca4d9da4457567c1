"""to_local (eqs. 3-4) and frame invariance of the field, including a rotating source."""

from __future__ import annotations

import numpy as np
import pytest

from kssf_qp.errors import FieldInputError
from kssf_qp.field import SafetyField, to_local
from kssf_qp.field.elementary import elementary_field

from .helpers import random_mesh, random_pose, rel_err
from .quadrature import mesh_average


def _rodrigues(w, t):
    """exp(S(w) t), rotation by |w| t about w."""
    th = np.linalg.norm(w) * t
    if th == 0:
        return np.eye(3)
    k = w / np.linalg.norm(w)
    K = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    return np.eye(3) + np.sin(th) * K + (1 - np.cos(th)) * K @ K


@pytest.mark.parametrize("seed", range(5))
def test_local_velocity_is_time_derivative_of_local_position(seed):
    """Eq. 4 against a finite difference of eq. 3 along a real rigid motion (omega != 0)."""
    rng = np.random.default_rng(seed)
    T0 = random_pose(rng)
    v_o, omega = rng.normal(size=3), rng.normal(size=3) * 2
    r_w0, v_w = rng.normal(size=(4, 3)), rng.normal(size=(4, 3))

    def local_r(t):
        T = np.eye(4)
        T[:3, :3] = _rodrigues(omega, t) @ T0[:3, :3]  # omega is the world angular velocity
        T[:3, 3] = T0[:3, 3] + v_o * t
        return to_local(T, v_o, omega, r_w0 + v_w * t, v_w).r

    h = 1e-6
    fd = (local_r(h) - local_r(-h)) / (2 * h)
    lp = to_local(T0, v_o, omega, r_w0, v_w)
    assert np.abs(lp.v - fd).max() < 1e-7, (seed, lp.v, fd)
    np.testing.assert_allclose(lp.r, (r_w0 - T0[:3, 3]) @ T0[:3, :3], atol=1e-14)


@pytest.mark.parametrize("seed", range(4))
def test_field_of_moved_body_equals_body_frame_field(seed):
    """Move body + point rigidly (with a twist): the field through to_local is unchanged,
    and equals a world-frame quadrature over the moved surface."""
    rng = np.random.default_rng(seed)
    verts, faces = random_mesh(rng, 20, 30, scale=0.3)
    field = SafetyField.from_mesh(verts, faces, 5.0)
    T = random_pose(rng)
    R, p = T[:3, :3], T[:3, 3]
    v_o, omega = rng.normal(size=3) * 0.5, rng.normal(size=3)
    r, v = rng.normal(size=3), rng.normal(size=3) * 0.4  # body-frame point and velocity
    r_w = R @ r + p
    v_w = R @ v + v_o + np.cross(omega, r_w - p)  # the moved point's world velocity
    lp = to_local(T, v_o, omega, r_w, v_w)
    np.testing.assert_allclose(lp.r, r, atol=1e-12)
    np.testing.assert_allclose(lp.v, v, atol=1e-12)
    assert rel_err(field.value(lp.r, lp.v), field.value(r, v)) < 1e-12
    # world-frame reference: surface in world, relative velocity in world
    verts_w = verts @ R.T + p
    v_rel_w = v_w - v_o - np.cross(omega, r_w - p)
    ref = mesh_average(verts_w, faces, "triangle", lambda q: elementary_field(q, r_w, v_rel_w, 5.0))
    assert rel_err(field.value(lp.r, lp.v), ref) < 1e-9


def test_static_source_gradient_rotates_as_a_vector():
    """For a source at rest, R_wl grad CSF (body) is the world gradient (checked by FD)."""
    rng = np.random.default_rng(3)
    verts, faces = random_mesh(rng, 20, 30, scale=0.3)
    field = SafetyField.from_mesh(verts, faces, 2.0)
    T = random_pose(rng)
    R = T[:3, :3]
    r_w, v_w = rng.normal(size=3), rng.normal(size=3)
    z = np.zeros(3)
    lp = to_local(T, z, z, r_w, v_w)
    h = 1e-6
    fd_w = np.array(
        [
            (
                field.value(*to_local(T, z, z, r_w + h * e, v_w))
                - field.value(*to_local(T, z, z, r_w - h * e, v_w))
            )
            / (2 * h)
            for e in np.eye(3)
        ]
    )
    np.testing.assert_allclose(R @ field.gradient(lp.r, lp.v), fd_w, rtol=1e-6, atol=1e-8)


def test_batched_and_broadcast_shapes():
    rng = np.random.default_rng(4)
    T = random_pose(rng)
    r_w, v_w = rng.normal(size=(6, 3)), rng.normal(size=3)
    lp = to_local(T, np.zeros(3), np.ones(3), r_w, v_w)
    for k in range(6):
        one = to_local(T, np.zeros(3), np.ones(3), r_w[k], v_w)
        np.testing.assert_allclose(lp.r[k], one.r, atol=1e-15)
        np.testing.assert_allclose(lp.v[k], one.v, atol=1e-15)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"T_wl": np.eye(3)}, "shape"),
        ({"T_wl": np.diag([2.0, 1, 1, 1])}, "rigid"),
        ({"T_wl": np.diag([-1.0, 1, 1, 1])}, "rigid"),
        ({"T_wl": np.full((4, 4), np.nan)}, "finite"),
        ({"v_o_w": [0, 0]}, "shape"),
        ({"omega_w": [np.inf, 0, 0]}, "finite"),
        ({"r_w": np.zeros((2, 4))}, "shape"),
        ({"r_w": [np.nan, 0, 0]}, "finite"),
        ({"v_w": np.zeros((5, 3))}, "shape"),
        ({"v_w": "abc"}, "numbers"),
    ],
)
def test_bad_inputs_raise(kwargs, match):
    args = {
        "T_wl": np.eye(4),
        "v_o_w": np.zeros(3),
        "omega_w": np.zeros(3),
        "r_w": np.zeros((2, 3)),
        "v_w": np.zeros((2, 3)),
    }
    args.update(kwargs)
    with pytest.raises(FieldInputError, match=match):
        to_local(**args)
