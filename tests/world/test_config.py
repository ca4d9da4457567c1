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
