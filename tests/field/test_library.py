"""Coefficient libraries: exact round trip and every kind of bad file."""

from __future__ import annotations

import numpy as np
import pytest

from kssf_qp.errors import LibraryFormatError
from kssf_qp.field import SafetyField
from kssf_qp.field.library import KEYS

from .helpers import random_mesh


def _field(weighting="area"):
    rng = np.random.default_rng(0)
    v, f = random_mesh(rng, 30, 50, offset=(0.5, 0.2, -3.0), scale=0.3)
    f[0, 1] = f[0, 0]  # one degenerate triangle -> n_dropped = 1
    return SafetyField.from_mesh(v, f, 1.7, weighting=weighting)


@pytest.mark.parametrize("weighting", ["triangle", "area"])
def test_round_trip_is_exact(tmp_path, weighting):
    f = _field(weighting)
    path = f.save(tmp_path / "link.kssf")
    assert path == tmp_path / "link.kssf" and path.is_file()  # no suffix appended
    g = SafetyField.load(path)
    for name in ("m1", "cov", "k3", "M2", "m3", "vertices", "faces", "params"):
        np.testing.assert_array_equal(getattr(g, name), getattr(f, name), err_msg=name)
    for name in ("gamma", "weighting", "n_triangles", "n_dropped", "area", "bounding_radius"):
        assert getattr(g, name) == getattr(f, name), name
    assert g.n_dropped == 1
    assert g.mesh_hash == f.mesh_hash and len(f.mesh_hash) == 64
    rng = np.random.default_rng(1)
    R, V = rng.normal(size=(20, 3)), rng.normal(size=(20, 3))
    np.testing.assert_array_equal(g.value(R, V), f.value(R, V))
    np.testing.assert_array_equal(g.gradient(R, V), f.gradient(R, V))
    assert g.value(R[0], V[0]) == f.value(R[0], V[0])


def test_mesh_hash_identifies_the_mesh():
    a = SafetyField.box([1, 2, 3], 1.0)
    assert a.mesh_hash == SafetyField.box([1, 2, 3], 5.0).mesh_hash
    assert a.mesh_hash != SafetyField.box([1, 2, 3.0000001], 1.0).mesh_hash


def _rewrite(src, dst, drop=(), **changes):
    with np.load(src) as z:
        data = {k: z[k] for k in z.files if k not in drop}
    data.update(changes)
    with open(dst, "wb") as fh:
        np.savez(fh, **data)
    return dst


@pytest.mark.parametrize(
    ("changes", "drop", "match"),
    [
        ({"version": np.array(2)}, (), "unknown library version"),
        ({"version": np.array("1")}, (), "unknown library version"),
        ({"format": np.array("something-else")}, (), "not a kssf-qp field library"),
        ({}, ("gamma",), "missing keys"),
        ({}, ("m3", "faces"), "missing keys"),
        ({}, ("version",), "missing key 'version'"),
        ({"unit": np.array("mm")}, (), "unit"),
        ({"weighting": np.array("volume")}, (), "weighting"),
        ({"gamma": np.array(-1.0)}, (), "gamma"),
        ({"m1": np.array([0.0, np.nan, 0.0])}, (), "non-finite"),
        ({"cov": np.zeros(6)}, (), "shape"),
        ({"n_triangles": np.array(3)}, (), "inconsistent"),
        ({"mesh_hash": np.array("0" * 64)}, (), "mesh_hash"),
        ({"m3": np.array([1.0, 2.0, 3.0])}, (), "disagree"),
    ],
)
def test_bad_library_files_raise(tmp_path, changes, drop, match):
    good = _field().save(tmp_path / "good.npz")
    bad = _rewrite(good, tmp_path / "bad.npz", drop=drop, **changes)
    with pytest.raises(LibraryFormatError, match=match):
        SafetyField.load(bad)


def test_tampered_vertices_detected(tmp_path):
    good = _field().save(tmp_path / "good.npz")
    with np.load(good) as z:
        verts = z["vertices"].copy()
    verts[0, 0] += 1e-9
    with pytest.raises(LibraryFormatError, match="mesh_hash"):
        SafetyField.load(_rewrite(good, tmp_path / "bad.npz", vertices=verts))


def test_missing_and_non_library_files(tmp_path):
    with pytest.raises(LibraryFormatError, match="does not exist"):
        SafetyField.load(tmp_path / "nope.npz")
    text = tmp_path / "notes.txt"
    text.write_text("hello")
    with pytest.raises(LibraryFormatError, match="not a kssf-qp field library"):
        SafetyField.load(text)
    other = tmp_path / "other.npz"
    np.savez(other, a=np.zeros(3))
    with pytest.raises(LibraryFormatError, match="not a kssf-qp field library"):
        SafetyField.load(other)
    with pytest.raises(LibraryFormatError, match="cannot write"):
        _field().save(tmp_path / "no" / "such" / "dir" / "x.npz")


def test_keys_documented_in_module_docstring():
    import kssf_qp.field.library as lib

    for k in KEYS:
        assert f"``{k}``" in lib.__doc__, k
