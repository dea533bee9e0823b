"""Memory-file loading and bad items coming from the LTM."""

import pytest
import yaml

from motive.config import ConfigError
from motive.messages.ltm import Edge, Goal
from services.motivation.store import GraphData, load_memory_file
from tests.motivation.helpers import OP_LTM, motivation, percept


def test_the_fig8_file_loads():
    data = load_memory_file(OP_LTM)
    assert {g.id for g in data.goals} == {f"G{i}" for i in range(1, 12)}
    assert ("task", "G7") in {(e.src, e.dst) for e in data.edges}
    assert all(e.src_kind == "drive" for e in data.edges if e.src in {"task", "energy"})


def test_errors_name_the_file_and_the_item(tmp_path):
    f = tmp_path / "ltm.yaml"
    f.write_text(yaml.safe_dump({"format": "motive-ltm", "goals": [{"id": "G1", "name": "x"}]}))
    with pytest.raises(ConfigError) as ei:
        load_memory_file(f)
    assert ei.value.source == str(f) and ei.value.field.startswith("$.goals[0]")
    f.write_text(yaml.safe_dump({"format": "other"}))
    with pytest.raises(ConfigError, match="format"):
        load_memory_file(f)


def test_bad_goals_and_edges_from_the_ltm_are_rejected_not_fatal():
    data = GraphData(
        goals=[Goal(id="A", name="a", predicate="x >"), Goal(id="B", name="b", predicate="x > 1"),
               Goal(id="C", name="c", predicate="x > 2")],
        edges=[Edge(src="task", dst="B", src_kind="drive"),
               Edge(src="B", dst="C", src_kind="goal"), Edge(src="C", dst="B", src_kind="goal")],
    )
    m = motivation(data)
    assert "A" not in m.graph.goals
    assert any("cycle" in r for r in m.rejected_items) and any("goal A" in r for r in m.rejected_items)
    s = m.step(percept(0, x=0.0)).state
    assert s.selected_goal == "B"
