"""Seeding from the designer files, export/import identity."""

from __future__ import annotations

import random
from pathlib import Path

import pytest

from motive.config import ConfigError
from motive.messages.ltm import (
    Edge,
    Episode,
    Goal,
    Model,
    Policy,
    PutEdge,
    PutGoal,
    PutModel,
    PutPolicy,
    RecordContext,
)
from motive.testing import REPO
from services.ltm import memory_io
from services.ltm.store import LtmStore, StoreError
from services.ltm.tool import main as tool_main

OPERATIONAL = REPO / "experiments" / "operational" / "ltm.yaml"
BOOTSTRAP = REPO / "experiments" / "bootstrap" / "ltm.yaml"

# The Fig. 8 graph as PAPER-NOTES reads it (parent -> sub-goal, the direction of propagation)
FIG8_EDGES = {
    ("novelty", "G1"), ("effectance", "G2"),
    ("energy", "G4"), ("energy", "G3"),
    ("human", "G5"), ("human", "G6"),
    ("task", "G7"),
    ("G5", "G11"), ("G6", "G11"),  # both operators' goals need an assembled piece in the gripper
    ("G7", "G11"), ("G11", "G9"), ("G9", "G8"), ("G8", "G10"),  # the task chain down to a free gripper
}
TABLE3 = {
    "G1": "novel_state_achieved", "G2": "unmodelled_state_achieved", "G3": "human_present",
    "G4": "light_switch_pushed", "G5": "assembled_piece_in_basket",
    "G6": "gripper_holding_piece_towards", "G7": "assembled_piece_in_storage",
    "G8": "piece_in_gripper", "G9": "piece_in_assembly_area", "G10": "gripper_is_free",
    "G11": "assembled_piece_in_gripper",
}
TABLE2 = {"grasp_object", "ask_nicely", "put_object_in", "push_object", "show_object", "press_object"}


def test_seed_gives_fig8(tmp_path: Path) -> None:
    s = LtmStore(tmp_path / "m.sqlite")
    memory_io.seed(s, OPERATIONAL)
    _, drives, goals, policies, edges = s.graph()
    assert {d.name for d in drives} == {"task", "human", "energy", "novelty", "effectance"}
    assert {g.id: g.name for g in goals} == TABLE3
    assert all(g.origin == "innate" for g in goals)
    assert {(e.src, e.dst) for e in edges} == FIG8_EDGES
    assert all(e.origin == "innate" for e in edges)
    assert {e.src for e in edges if e.src_kind == "drive"} == {d.name for d in drives}
    assert {p.skill for p in policies} >= TABLE2
    # the learned G3 -> G8 relation (G3 becomes a sub-goal of G8) is allowed by the rules
    s.write([PutEdge(edge=Edge(src="G8", dst="G3", src_kind="goal", origin="learned"), add_evidence=1)])
    # context inhibitions of PAPER-NOTES
    g = {x.id: x for x in goals}
    assert any("button_present" in c.expr for c in g["G4"].contexts)
    for gid in ("G5", "G6"):
        exprs = " ".join(c.expr for c in g[gid].contexts)
        assert "human_present" in exprs and "verifier_present" in exprs and "collector_present" in exprs
    for gid in ("G7", "G8", "G9", "G10", "G11"):
        assert any("brick_to_assemble" in c.expr and "holding" in c.expr for c in g[gid].contexts)
    # initial contexts: which policy reaches which goal
    _, ctx = s.contexts()
    pairs = {(c.goal, c.policy) for c in ctx}
    for pair in [("G4", "push_object"), ("G4", "press_object"), ("G3", "ask_nicely"), ("G8", "grasp_object"),
                 ("G9", "put_object_in"), ("G6", "show_object"), ("G5", "put_object_in"),
                 ("G11", "grasp_object"), ("G1", "explore"), ("G2", "explore")]:
        assert pair in pairs, pair
    s.close()


def test_seed_bootstrap(tmp_path: Path) -> None:
    s = LtmStore(tmp_path / "m.sqlite")
    memory_io.seed(s, BOOTSTRAP)
    _, drives, goals, policies, edges = s.graph()
    assert {(e.src, e.dst) for e in edges} == {("novelty", "G1"), ("effectance", "G2")}
    assert [g.id for g in goals] == ["G1", "G2"] and [p.id for p in policies] == ["explore"]
    s.close()


def _learned_memory(s: LtmStore) -> None:
    """A memory as a run leaves it: seed + models, learned edges, contexts, virtual goals, episodes."""
    rng = random.Random(3)
    memory_io.seed(s, OPERATIONAL)
    weights = bytes(rng.randrange(256) for _ in range(3000))
    s.write([PutModel(model=Model(id="um_push", kind="utility", goal="G4", inputs=["focus_distance", "gripper_speed"],
                                  outputs=["utility"], architecture={"type": "mlp", "hidden": [5, 5]},
                                  weights_format="npz", weights=weights, stats={"samples": 311.0, "loss": 0.0123},
                                  curve=[rng.random() for _ in range(50)]))])
    s.write([PutModel(model=Model(id="um_push", kind="utility", goal="G4", weights=weights[::-1]))])  # version 2
    s.write([PutModel(model=Model(id="wm_table", kind="world", weights=b""))])
    s.write([PutPolicy(policy=Policy(id="um_push_policy", name="push by UM", skill="utility_model", model_id="um_push"))])
    s.write([PutEdge(edge=Edge(src="G8", dst="G3", src_kind="goal", origin="learned"), add_evidence=2)])
    s.write([PutGoal(goal=Goal(id="V1", name="virtual_1", predicate="abs(focus_angle - 0.3) < 0.05", origin="virtual",
                               retired=True, created_tick=120))])
    for i in range(40):
        s.write([RecordContext(goal=f"G{1 + i % 11}", policy="explore", success=i % 3 == 0,
                               conditions={"human_present": i % 2, "light": round(rng.random(), 3)}, tick=i)])
    eps = [Episode(tick=t, percept_digest=f"{t:016x}", scalars={"light": rng.random()}, goal="G7",
                   policy="put_object_in", rewards={"task": rng.random()}) for t in range(1200)]
    s.append_episodes(eps[:700])
    s.append_episodes(eps[700:])


def test_export_import_identity(tmp_path: Path) -> None:
    a = LtmStore(tmp_path / "a.sqlite")
    _learned_memory(a)
    out = memory_io.export_memory(a, tmp_path / "export", robot="baxter")
    assert (tmp_path / "export" / "models" / "um_push.bin").exists()
    b = LtmStore(tmp_path / "b.sqlite")
    memory_io.import_memory(b, tmp_path / "export")
    snap_a, snap_b = memory_io.snapshot(a), memory_io.snapshot(b)
    assert snap_a == snap_b
    assert len(snap_b["episodes"]) == 1200 and len(snap_b["contexts"]) > 14
    assert {m["id"]: m["version"] for m in snap_b["models"]} == {"um_push": 2, "wm_table": 1}
    # and a second export is the same file but for its header
    out2 = memory_io.export_memory(b, tmp_path / "export2", robot="baxter")

    def body(p: Path) -> list[str]:
        return [ln for ln in p.read_text().splitlines()
                if not ln.startswith(("exported_at:", "last_seq:", "#"))]

    assert body(out) == body(out2)
    assert (tmp_path / "export" / "episodes.jsonl").read_text() == (tmp_path / "export2" / "episodes.jsonl").read_text()
    a.close()
    b.close()


def test_tool_cli_roundtrip(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    db1, db2 = str(tmp_path / "1.sqlite"), str(tmp_path / "2.sqlite")
    assert tool_main(["seed", "--db", db1, str(OPERATIONAL)]) == 0
    assert tool_main(["seed", "--db", db1, str(OPERATIONAL)]) == 1  # not empty: refused
    assert tool_main(["export", "--db", db1, str(tmp_path / "x")]) == 0
    assert tool_main(["import", "--db", db2, str(tmp_path / "x")]) == 0
    assert tool_main(["show", "--db", db2]) == 0
    assert "G8 -> G10" in capsys.readouterr().out


def test_bad_memory_files(tmp_path: Path) -> None:
    s = LtmStore(tmp_path / "m.sqlite")
    bad = tmp_path / "bad.yaml"
    bad.write_text("goals:\n  - {id: G1, name: x}\n")  # no predicate
    with pytest.raises(ConfigError, match=r"goals\[0\]"):
        memory_io.seed(s, bad)
    bad.write_text("goals:\n  - {id: G1, name: x, predicate: 'a > 1'}\nedges:\n  - {src: G1, dst: G2}\n")
    with pytest.raises(StoreError, match="unknown_goal|no goal"):
        memory_io.seed(s, bad)
    assert s.is_empty()  # all or nothing
    bad.write_text("gaols: []\n")
    with pytest.raises(ConfigError, match="unknown sections"):
        memory_io.seed(s, bad)
    s.close()
