"""Every bad input listed in the issue raises the right KssfError subclass."""

from __future__ import annotations

import math

import numpy as np
import pytest

from kssf_qp.errors import FieldInputError, KssfError, MeshError, MeshFileError
from kssf_qp.field import SafetyField

V = np.array([[0.0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]])
F = np.array([[0, 1, 2], [0, 1, 3], [0, 2, 3], [1, 2, 3]])


@pytest.mark.parametrize(
    ("vertices", "faces", "match"),
    [
        (np.zeros((0, 3)), np.zeros((0, 3), int), "empty mesh"),
        (V, np.zeros((0, 3), int), "empty mesh"),
        (V, [[0, 1, 4]], "index past the vertices"),
        (V, [[0, -1, 2]], "index past the vertices"),
        (np.where(np.arange(12).reshape(4, 3) == 4, np.nan, V), F, "finite"),
        (np.where(np.arange(12).reshape(4, 3) == 7, np.inf, V), F, "finite"),
        (V[:, :2], F, r"shape \(V, 3\)"),
        (V.ravel(), F, r"shape \(V, 3\)"),
        (V, F[:, :2], r"shape \(F, 3\)"),
        (V, F.astype(float), "integer"),
        ([["a", "b", "c"]], F, "numbers"),
        (V, [[0, 0, 1], [2, 2, 2]], "degenerate"),
    ],
)
def test_bad_meshes(vertices, faces, match):
    with pytest.raises(MeshError, match=match):
        SafetyField.from_mesh(vertices, faces, 1.0)


@pytest.mark.parametrize("gamma", [0.0, -1.0, math.nan, math.inf, -math.inf, "x", None, True])
def test_bad_gamma(gamma):
    with pytest.raises(FieldInputError, match="gamma"):
        SafetyField.from_mesh(V, F, gamma)
    with pytest.raises(FieldInputError, match="gamma"):
        SafetyField.box([1, 1, 1], gamma)
    with pytest.raises(FieldInputError, match="gamma"):
        SafetyField.box([1, 1, 1], 1.0).with_gamma(gamma)


def test_bad_weighting_and_box_size():
    with pytest.raises(FieldInputError, match="weighting"):
        SafetyField.from_mesh(V, F, 1.0, weighting="volume")
    for size in ([1, 1], [1, 0, 1], [1, np.nan, 1], [1, -2, 1]):
        with pytest.raises(FieldInputError, match="box size"):
            SafetyField.box(size, 1.0)


@pytest.mark.parametrize("method", ["value", "gradient", "evasive_displacement"])
@pytest.mark.parametrize(
    ("r", "v", "match"),
    [
        ([np.nan, 0, 0], None, "finite"),
        ([np.inf, 0, 0], [0, 0, 0], "finite"),
        ([2.0, 0, 0], [0, np.nan, 0], "finite"),
        (np.array([[2.0, 0, 0], [np.nan, 0, 0]]), None, "row 1"),
        ([2.0, 0], None, "shape"),
        (np.zeros((2, 4)), None, "shape"),
        (np.zeros((2, 2, 3)), None, "shape"),
        ([2.0, 0, 0], [1.0, 0], "shape"),
        (np.ones((3, 3)), np.ones((2, 3)), "shape"),
        ([2.0, 0, 0], np.ones((2, 3)), "shape"),
        ("abc", None, "numbers"),
        ([1e200, 1e200, 0], [1e200, 0, 0], "not finite"),
    ],
)
def test_bad_points(method, r, v, match):
    f = SafetyField.box([1, 1, 1], 1.0)
    with pytest.raises(FieldInputError, match=match):
        getattr(f, method)(r, v)


def test_non_finite_from_numpy_scalars_in_list():
    f = SafetyField.box([1, 1, 1], 1.0)
    with pytest.raises(FieldInputError, match="finite"):
        f.value([np.float64(np.nan), 0.0, 0.0])
    with pytest.raises(FieldInputError, match="finite"):
        f.gradient((1.0, 2.0, float("inf")))


def test_missing_and_non_mesh_files(tmp_path):
    with pytest.raises(MeshFileError, match="does not exist"):
        SafetyField.from_file(tmp_path / "missing.stl", 1.0)
    bad = tmp_path / "garbage.stl"
    bad.write_bytes(b"\x00\x01 this is not an stl")
    with pytest.raises(MeshFileError):
        SafetyField.from_file(bad, 1.0)
    notes = tmp_path / "notes.txt"
    notes.write_text("just text")
    with pytest.raises(MeshFileError):
        SafetyField.from_file(notes, 1.0)
    with pytest.raises(FieldInputError, match="scale"):
        SafetyField.from_file(notes, 1.0, scale=0.0)


def test_all_errors_are_kssf_errors():
    for cls in (MeshError, MeshFileError, FieldInputError):
        assert issubclass(cls, KssfError)
