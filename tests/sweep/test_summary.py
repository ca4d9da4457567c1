"""The sweep summary's counts from hand-made rows: contacts per controller, per speed band,
per aimed link and per link in contact, and the Markdown tables that show them."""

from types import SimpleNamespace

from kssf_qp.sweep.summary import markdown, summarize

SPEC = SimpleNamespace(name="toy", path="toy.yaml", seed=3, total=4, grid={},
                       controllers=["none", "hqp"], speed_bands=[0.5, 1.0, 1.5])


def _row(i, controller, clearance, speed, aimed, closest):
    return {"index": i, "controller": controller, "error": None,
            "min_distance_human_m": clearance, "min_distance_obstacle_m": None,
            "family.speed_mps": speed, "family.link": aimed, "closest_link": closest,
            "ee_position_error_max_m": 0.1, "joint_position_violations": 0,
            "joint_velocity_violations": 0, "protective_stops": 0, "nonfinite_commands": 0,
            "deadline_misses": 0, "tick_us_median": 50.0, "tick_us_p99": 80.0}


ROWS = [
    _row(0, "none", -0.02, 0.3, "link5", "link5"), _row(0, "hqp", 0.04, 0.3, "link5", "link5"),
    _row(1, "none", -0.05, 0.8, "link7", "link7"), _row(1, "hqp", -0.01, 0.8, "link7", "link1"),
    _row(2, "none", -0.01, 1.7, "link2", "link2"), _row(2, "hqp", -0.03, 1.7, "link2", "link2"),
    _row(3, "none", 0.02, 1.2, "link5", "link6"), _row(3, "hqp", 0.05, 1.2, "link5", "link6"),
]


def test_contacts_by_link_in_contact_and_speed_band():
    s = summarize(SPEC, ROWS)
    assert s["controllers"]["none"]["contacts"] == 3 and s["controllers"]["hqp"]["contacts"] == 2
    by = s["by_closest_link"]
    assert set(by) == {"link1", "link2", "link5", "link7"}  # contacts only: no link6
    assert by["link1"]["hqp"] == {"contacts": 1, "by_speed_band": {
        "<0.5": 0, "0.5-1": 1, "1-1.5": 0, ">=1.5": 0}}
    assert by["link1"]["none"]["contacts"] == 0
    assert by["link7"]["none"]["by_speed_band"]["0.5-1"] == 1
    assert by["link2"]["hqp"]["by_speed_band"][">=1.5"] == 1
    assert s["by_link"]["link7"]["hqp"]["contacts"] == 1  # by the aimed link: link7
    md = markdown(s)
    assert "contacts by link in contact (per approach speed band <0.5 / 0.5-1 / 1-1.5 / >=1.5" in md
    assert "| link1 | 0 / 0 / 0 / 0 | 0 / 1 / 0 / 0 |" in md
    assert "| contacts | 3 / 4 | 2 / 4 |" in md


def test_rows_without_a_closest_link_have_no_table():
    rows = [{**r, "closest_link": None} for r in ROWS]
    s = summarize(SPEC, rows)
    assert "by_closest_link" not in s
    assert "link in contact" not in markdown(s)


def test_contacts_by_escape_class_and_speed_band():
    """Rows with the aimed point's escape speed: contacts split by whether it could outrun
    the box along its path (escape >= peak speed), per speed band."""
    escape = {0: 1.0, 1: 0.5, 2: 3.0, 3: 0.1}  # scenario -> escape speed [m/s]
    rows = [{**r, "family.escape_mps": escape[r["index"]]} for r in ROWS]
    s = summarize(SPEC, rows)
    by = s["by_escape"]
    can, cannot = "aimed point can outrun the box", "aimed point cannot outrun it"
    assert by[f"{can}, <0.5"]["hqp"] == {**by[f"{can}, <0.5"]["hqp"], "runs": 1, "contacts": 0}
    assert by[f"{cannot}, 0.5-1"]["hqp"]["contacts"] == 1   # 0.5 m/s escape, 0.8 m/s box
    assert by[f"{can}, >=1.5"]["hqp"]["contacts"] == 1      # 3.0 m/s escape, 1.7 m/s box
    assert by[f"{cannot}, 1-1.5"]["none"]["runs"] == 1
    assert list(by) == [f"{can}, <0.5", f"{can}, >=1.5", f"{cannot}, 0.5-1",
                        f"{cannot}, 1-1.5"]  # outrun class first, bands slowest first
    md = markdown(s)
    assert "contacts by escape speed of the aimed point along the path" in md
    assert f"| {cannot}, 0.5-1 | 1 / 1 | 1 / 1 |" in md
    assert "by_escape" not in summarize(SPEC, ROWS)  # rows without the column: no table


def test_grid_cells_have_a_table_with_short_keys():
    """A parameter study's summary shows each grid cell's contacts, clearance and EE
    error per controller, its keys by their last part (full key paths in the JSON)."""
    key = "controllers.hqp.constraints.distance.xi"
    spec = SimpleNamespace(**{**vars(SPEC), "grid": {key: [0.5, 1.0]}})
    rows = [{**r, key: 0.5 if r["index"] < 2 else 1.0} for r in ROWS]
    s = summarize(spec, rows)
    assert s["by_grid_cell"][f"{key}=0.5"]["hqp"]["contacts"] == 1
    assert s["by_grid_cell"][f"{key}=1.0"]["none"]["contacts"] == 1
    md = markdown(s)
    assert "| grid cell | controller | contacts | clearance p5 / p50 [cm] |" in md
    assert "| xi=0.5 | `none` | 2 / 2 | -4.9 / -3.5 | 10.0 |" in md
    assert "| xi=1.0 | `hqp` | 1 / 2 |" in md
    assert "grid cell" not in markdown(summarize(SPEC, ROWS))  # no grid: no table


def test_short_cell_labels_keep_values_with_commas():
    """Only key paths before ``=`` are shortened: a list value keeps its commas, and keys
    whose last parts collide stay whole."""
    from kssf_qp.sweep.summary import _short_cell

    assert (_short_cell("sources[0].size=[0.1, 0.2, 0.3], controllers.hqp.evasion.k_v=0.05")
            == "size=[0.1, 0.2, 0.3], k_v=0.05")
    assert _short_cell("a.x=1, b.x=2") == "a.x=1, b.x=2"
