"""sources_from_config: the task file's ``sources:`` list -> Source objects."""

import pytest

from kssf_qp.errors import ConfigError
from kssf_qp.world import BoxSource, HumanSource, sources_from_config

BOX = {"type": "box", "name": "table", "size": [1.0, 0.6, 0.05]}


def test_builds_boxes_and_humans_flat():
    sources, humans = sources_from_config(
        [BOX, {"type": "human", "name": "op"}], "sources", gamma=2.75, kinetic=True
    )
    assert len(sources) == 9 and len(humans) == 1
    assert isinstance(sources[0], BoxSource) and isinstance(humans[0], HumanSource)
    assert [s.kind for s in sources] == ["obstacle"] + ["human"] * 8
    assert sources[0].kinetic and not humans[0].kinetic  # paper: static field for humans
    _, humans = sources_from_config([{"type": "human"}], "s", 2.75, human_kinetic=True)
    assert humans[0].kinetic
    sources, _ = sources_from_config([BOX], "s", 2.75, kinetic=False)
    assert not sources[0].kinetic


@pytest.mark.parametrize(
    "cfg, path, text",
    [
        ([BOX, BOX], "sources", "duplicate source name 'table'"),
        ([{"type": "cylinder"}], "sources[0].type", "box, mesh, human"),
        ([{"name": "x"}], "sources[0].type", "non-empty string"),
        ([BOX, "box"], "sources[1]", "mapping"),
        ({"type": "box"}, "sources", "list"),
        ([BOX | {"size": [1, 1, 0]}], "sources[0].size", "> 0"),
        ([{"type": "human", "name": "table.x"}, BOX, {"type": "human", "name": "table.x"}],
         "sources", "duplicate"),
    ],
)  # fmt: skip
def test_errors(cfg, path, text):
    with pytest.raises(ConfigError) as info:
        sources_from_config(cfg, "sources", gamma=2.75)
    assert info.value.path == path, str(info.value)
    assert text in str(info.value)


def test_example_yaml_builds():
    import numpy as np
    import yaml

    from kssf_qp.world.config import EXAMPLE_YAML

    raw = yaml.safe_load(EXAMPLE_YAML)
    sources, humans = sources_from_config(raw["sources"], "sources", gamma=2.75)
    names = [s.name for s in sources]
    assert names[:4] == ["virtual_forearm", "spinning_box", "shuttle", "table"]
    assert "human.forearm_right" in names and len(sources) == 12
    for t in np.arange(0.0, 5.0, 0.25):
        for s in sources:
            st = s.state(t)
            assert np.all(np.isfinite(st.T_wl)) and np.all(np.isfinite(st.v_o)), (s.name, t)
    # the forearm arrives 0.4 m along -x
    np.testing.assert_allclose(sources[0].state(10.0).T_wl[:3, 3], [0.5, -0.4, 0.3], atol=1e-12)
    # the scripted hand is in front of the person (towards -x in the world) at t = 3
    hand = humans[0].true_keypoints(3.0)[10]
    assert hand[0] < 1.3 - 0.5
