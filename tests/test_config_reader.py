"""The shared configuration readers: every error names the key path and what is allowed."""

from __future__ import annotations

import numpy as np
import pytest

from kssf_qp import config_reader as cr
from kssf_qp.errors import ConfigError


def _error(fn, *args, **kw) -> ConfigError:
    with pytest.raises(ConfigError) as info:
        fn(*args, **kw)
    return info.value


# ------------------------------------------------------------------ paths and re-anchoring


def test_join_builds_dotted_and_indexed_paths():
    assert cr.join("a", "b") == "a.b"
    assert cr.join("", "b") == "b"
    assert cr.join("a", 2) == "a[2]"
    assert cr.join(cr.join("sources", 0), "size") == "sources[0].size"


def test_rewrap_puts_a_nested_error_under_a_key_path_and_renames_its_head():
    exc = ConfigError("T_wl.rotation", "bad")
    out = cr.rewrap(exc, "sources[1].motion", {"T_wl": "pose"})
    assert (out.path, out.message) == ("sources[1].motion.pose.rotation", "bad")
    assert cr.rewrap(ConfigError("gain", "m"), "").path == "gain"


def test_in_file_puts_the_file_name_in_front():
    assert str(cr.in_file(ConfigError("a.b", "msg"), "t.yaml")) == "t.yaml: a.b: msg"
    assert str(cr.in_file(ConfigError("", "msg"), "t.yaml")) == "t.yaml: msg"
    assert str(cr.in_file(ConfigError("a.b", "msg"), "")) == "a.b: msg"


# ------------------------------------------------------------------ mappings and keys


def test_check_keys_names_the_unknown_key_and_lists_the_allowed_ones():
    e = _error(cr.check_keys, {"gamma": 1, "gama": 2}, "field", ("weighting", "gamma"))
    assert e.path == "field.gama"
    assert e.message == "unknown key; did you mean 'gamma'? allowed: weighting, gamma"


def test_check_keys_reports_the_first_unknown_key_in_the_mapping_order():
    e = _error(cr.check_keys, {"zz": 1, "aa": 2}, "c", ("k",))
    assert e.path == "c.zz"


def test_check_keys_missing_required_key_and_non_mapping():
    e = _error(cr.check_keys, {}, "targets.left", ("waypoints",), required=("waypoints",))
    assert (e.path, e.message) == ("targets.left.waypoints", "is required")
    e = _error(cr.check_keys, [1], "metrics", ("self_distance",))
    assert (e.path, e.message) == ("metrics", "must be a mapping, got list")
    cfg = {"k": 1}
    assert cr.check_keys(cfg, "x", ("k",)) is cfg


def test_a_reader_carries_its_schemas_wording():
    r = cr.Reader(
        not_mapping="must be a mapping with keys {allowed}; got {raw!r}",
        missing_key="required key is missing",
    )
    e = _error(r.check_keys, {"x": 1}, "pose", ("position", "rpy"))
    assert e.message == "unknown key; allowed: position, rpy"
    e = _error(r.check_keys, 3, "pose", ("rpy", "position"))
    assert e.message == "must be a mapping with keys rpy, position; got 3"
    e = _error(r.check_keys, {}, "h", ("t",), ("t",))
    assert (e.path, e.message) == ("h.t", "required key is missing")


def test_string_keys_and_the_name_of_the_document():
    r = cr.Reader(top="<top>", string_keys=True)
    e = _error(r.mapping, {1: 2.0}, "locked_joints")
    assert (e.path, e.message) == ("locked_joints", "keys must be strings, got 1")
    e = _error(r.check_keys, [], "", ("name",))
    assert (e.path, e.message) == ("<top>", "must be a mapping, got list")
    assert cr.mapping({1: 2}, "m") == {1: 2}  # the default reader takes any key


# ------------------------------------------------------------------ numbers


@pytest.mark.parametrize(
    ("value", "bounds", "message"),
    [
        ("1", {}, "must be a number, got '1'"),
        (True, {}, "must be a number, got True"),
        (None, {}, "must be a number, got None"),
        (float("inf"), {}, "must be finite, got inf"),
        (float("nan"), {"gt": 0}, "must be finite, got nan"),
        (-1, {"gt": 0}, "must be > 0, got -1"),
        (0.0, {"gt": 0}, "must be > 0, got 0"),
        (-0.5, {"ge": 0}, "must be >= 0, got -0.5"),
        (2, {"lt": 1}, "must be < 1, got 2"),
        (1.5, {"gt": 0, "le": 1.0}, "must be <= 1, got 1.5"),
    ],
)
def test_number_errors_name_the_path_and_the_allowed_range(value, bounds, message):
    e = _error(cr.number, value, "field.gamma", **bounds)
    assert (e.path, e.message) == ("field.gamma", message), (value, bounds)


def test_number_accepts_python_and_numpy_reals_and_returns_a_float():
    for x in (2, 2.0, np.float32(2.0), np.int64(2), np.float64(2.0)):
        v = cr.number(x, "k", gt=0, le=2)
        assert type(v) is float and v == 2.0, x


def test_number_shown_value_and_intervals_follow_the_reader():
    r = cr.Reader(shown="{raw!r}", intervals=True)
    assert _error(r.number, 1.5, "eps", gt=0, lt=1).message == "must be in (0, 1), got 1.5"
    assert _error(r.number, 0, "g", gt=0, le=1).message == "must be in (0, 1], got 0"
    assert _error(r.number, -1, "d", ge=0, le=1).message == "must be in [0, 1], got -1"
    assert _error(r.number, -1, "k", gt=0).message == "must be > 0, got -1"
    world = cr.Reader(shown="{value}", not_number="must be a number, got {raw!r} ({type})")
    assert _error(world.number, -1, "gamma", gt=0).message == "must be > 0, got -1.0"
    assert _error(world.number, "a", "t").message == "must be a number, got 'a' (str)"


def test_integer():
    assert cr.integer(3, "n", ge=1) == 3
    assert type(cr.integer(np.int64(3), "n")) is int
    assert _error(cr.integer, 1.0, "n").message == "must be an integer, got 1.0"
    assert _error(cr.integer, True, "n").message == "must be an integer, got True"
    e = _error(cr.integer, 0, "metrics.distance_every", ge=1)
    assert (e.path, e.message) == ("metrics.distance_every", "must be >= 1, got 0")
    r = cr.Reader(not_integer="must be an integer >= {ge}, got {raw!r}",
                  integer_low="must be an integer >= {ge}, got {raw!r}")
    assert _error(r.integer, 0, "max_iter", ge=1).message == "must be an integer >= 1, got 0"


# ------------------------------------------------------------------ booleans, strings, choices


def test_boolean():
    assert cr.boolean(np.bool_(True), "b") is True
    for bad in (0, 1, "true", None):
        e = _error(cr.boolean, bad, "field.kinetic")
        assert (e.path, e.message) == ("field.kinetic", f"must be true or false, got {bad!r}")


def test_string_and_its_choices():
    assert cr.string("", "d", empty=True) == ""
    assert _error(cr.string, "", "name").message == "must be a non-empty string, got ''"
    assert _error(cr.string, 3, "d", empty=True).message == "must be a string, got 3"
    e = _error(cr.string, "tri", "field.weighting", choices=("triangle", "area"))
    assert (e.path, e.message) == ("field.weighting", "must be one of triangle, area; got 'tri'")
    r = cr.Reader(choice_error="must be one of {allowed}, got {raw!r}")
    assert _error(r.choice, 5, "com", ("link", "joint")).message == (
        "must be one of link, joint, got 5")  # choice() does not check the type first


# ------------------------------------------------------------------ vectors and arrays


def test_vector():
    np.testing.assert_array_equal(cr.vector([1, 2.5, 3], "p", 3), [1.0, 2.5, 3.0])
    e = _error(cr.vector, [1, 2], "wp.position", 3)
    assert (e.path, e.message) == ("wp.position", "must be a list of 3 numbers, got [1, 2]")
    e = _error(cr.vector, [1, float("nan"), 3], "wp.position", 3)
    assert (e.path, e.message) == ("wp.position[1]", "must be a finite number, got nan")
    r = cr.Reader(bad_entry=None)  # entries read by number(): its messages
    assert _error(r.vector, (1, 2), "cp.offset", 3, unit="m").message == (
        "must be a list of 3 numbers [m], got (1, 2)")
    e = _error(r.vector, [1, "a", 3], "cp.offset", 3)
    assert (e.path, e.message) == ("cp.offset[1]", "must be a number, got 'a'")


def test_array():
    assert cr.array([[1, 2, 3]], (None, 3), "p").shape == (1, 3)
    e = _error(cr.array, [1, 2], (3,), "size")
    assert (e.path, e.message) == ("size", "must have shape (3,), got shape (2,)")
    e = _error(cr.array, ["a"], (1,), "s")
    assert e.message == "must be numeric with shape (1,), got ['a']"
    assert _error(cr.array, [[np.inf]], (1, 1), "T").message == "must be finite, got [[inf]]"


# ------------------------------------------------------------------ cfg[key] readers


def test_get_readers_use_the_default_only_when_the_key_is_absent():
    cfg = {"gamma": -1, "flag": True, "n": 2, "name": "x", "v": [0, 0, 1], "l": []}
    assert cr.get_float({}, "gamma", "field", 2.75, gt=0) == 2.75
    e = _error(cr.get_float, cfg, "gamma", "field", 2.75, gt=0)
    assert (e.path, e.message) == ("field.gamma", "must be > 0, got -1")
    assert cr.get_bool(cfg, "flag", "") is True
    assert cr.get_int(cfg, "n", "m", 1, ge=1) == 2
    assert cr.get_str(cfg, "name", "") == "x"
    assert cr.get_choice(cfg, "name", "", ("x", "y")) == "x"
    np.testing.assert_array_equal(cr.get_vector(cfg, "v", "", 3), [0.0, 0.0, 1.0])
    assert cr.get_vector({}, "v", "", 3, None) is None
    assert cr.get_list(cfg, "l", "") == []
    e = _error(cr.get_list, {"l": {}}, "l", "top")
    assert (e.path, e.message) == ("top.l", "must be a list, got dict")


def test_a_missing_key_without_default_is_required():
    e = _error(cr.get_float, {}, "duration_s", "")
    assert (e.path, e.message) == ("duration_s", "is required")
    e = _error(cr.Reader(missing_key="required key missing").get_str, {}, "urdf", "robot")
    assert (e.path, e.message) == ("robot.urdf", "required key missing")
