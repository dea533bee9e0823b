"""Unit tests of the LTM store: rules, atomicity, de-duplication, change log, migrations."""

from __future__ import annotations

import sqlite3
from pathlib import Path

import pytest

from motive.ltm_client import context_digest
from motive.messages.ltm import (
    ContextCondition,
    DeleteEdge,
    DriveRef,
    Edge,
    Episode,
    Goal,
    Model,
    Policy,
    PutDrive,
    PutEdge,
    PutGoal,
    PutModel,
    PutPolicy,
    RecordContext,
)
from services.ltm import schema
from services.ltm.store import LtmStore, StoreError


def goal(gid: str, pred: str = "holding > 0.5", **kw) -> PutGoal:
    return PutGoal(goal=Goal(id=gid, name=f"goal_{gid}", predicate=pred, **kw))


def edge(src: str, dst: str, kind: str = "goal", **kw) -> PutEdge:
    return PutEdge(edge=Edge(src=src, dst=dst, src_kind=kind, **kw))


@pytest.fixture
def store(tmp_path: Path) -> LtmStore:
    s = LtmStore(tmp_path / "ltm.sqlite", max_blob_bytes=1000)
    s.write([
        PutDrive(drive=DriveRef(name="task", kind="operational")),
        goal("G1"), goal("G2"), goal("G3"),
        PutPolicy(policy=Policy(id="grasp_object", name="grasp", skill="grasp_object")),
    ])
    yield s
    s.close()


def test_pragmas_and_schema_version(store: LtmStore) -> None:
    conn = sqlite3.connect(store.path)
    assert conn.execute("PRAGMA journal_mode").fetchone()[0] == "wal"
    assert conn.execute("SELECT version FROM schema_version").fetchone()[0] == schema.SCHEMA_VERSION
    assert store._conn.execute("PRAGMA synchronous").fetchone()[0] == 2  # FULL
    conn.close()


def test_graph_roundtrip_and_seq(store: LtmStore) -> None:
    seqs, changes, dup = store.write([edge("task", "G1", "drive"), edge("G1", "G2", origin="learned", evidence=3)])
    assert seqs == [6, 7] and [c.seq for c in changes] == [6, 7] and not dup
    seq, drives, goals, policies, edges = store.graph()
    assert seq == 7
    assert [d.name for d in drives] == ["task"]
    assert [g.id for g in goals] == ["G1", "G2", "G3"]
    assert {(e.src, e.dst, e.src_kind, e.evidence) for e in edges} == {
        ("task", "G1", "drive", 0), ("G1", "G2", "goal", 3)
    }
    _, g, ein, eout, _ = store.goal("G1")
    assert g.predicate == "holding > 0.5"
    assert [e.src for e in ein] == ["task"] and [e.dst for e in eout] == ["G2"]


@pytest.mark.parametrize(
    "op, code",
    [
        (edge("G1", "G9"), "unknown_goal"),
        (edge("G9", "G1"), "unknown_goal"),
        (edge("hunger", "G1", "drive"), "unknown_drive"),
        (edge("G1", "G1"), "bad_edge"),
        (goal("G4", "holding >"), "bad_expr"),
        (goal("G4", "x > 1", contexts=[ContextCondition(expr="(", reason="r")]), "bad_expr"),
        (goal("bad/id"), "bad_id"),
        (PutModel(model=Model(id="m", kind="utility", weights=b"x" * 1001)), "blob_too_large"),
        (RecordContext(goal="G9", policy="grasp_object", success=True), "unknown_goal"),
        (RecordContext(goal="G1", policy="fly", success=True), "unknown_policy"),
        (PutPolicy(policy=Policy(id="um", name="um", skill="utility_model", model_id="nope")), "unknown_model"),
        (DeleteEdge(src="G1", dst="G2"), "bad_edge"),
    ],
)
def test_bad_write_changes_nothing(store: LtmStore, op: object, code: str) -> None:
    before_seq = store.last_seq()
    before = store.counts()
    # a valid op first: the whole transaction must be rolled back
    with pytest.raises(StoreError) as ei:
        store.write([goal("G5"), op], request_id="r-bad")
    assert ei.value.code == code, ei.value
    assert store.last_seq() == before_seq
    assert store.counts() == before
    assert store.rejected[code] == 1
    # the request id was not consumed: a corrected retry is applied
    assert store.write([goal("G5")], request_id="r-bad")[2] is False


def test_no_cycles(store: LtmStore) -> None:
    store.write([edge("G1", "G2"), edge("G2", "G3")])
    with pytest.raises(StoreError) as ei:
        store.write([edge("G3", "G1")])
    assert ei.value.code == "cycle" and "G3 -> G1 -> G2 -> G3" in ei.value.message
    store.write([edge("G1", "G3")])  # a diamond is not a cycle


def test_request_id_is_applied_once(store: LtmStore) -> None:
    op = RecordContext(goal="G1", policy="grasp_object", success=True, conditions={"holding": 1})
    s1, ch1, d1 = store.write([op], request_id="w-1")
    s2, ch2, d2 = store.write([op], request_id="w-1")
    assert (d1, d2) == (False, True) and s1 == s2 and ch2 == []
    _, ctx = store.contexts("G1")
    assert [(c.context, c.successes, c.failures) for c in ctx] == [("holding=1", 1, 0)]


def test_contexts_count_and_digest(store: LtmStore) -> None:
    for ok in (True, True, False):
        store.write([RecordContext(goal="G2", policy="grasp_object", success=ok, conditions={"b": 1.0, "a": 0}, tick=7)])
    store.write([RecordContext(goal="G2", policy="grasp_object", success=True)])
    _, ctx = store.contexts(goal="G2")
    got = {c.context: (c.successes, c.failures, c.last_tick) for c in ctx}
    assert got == {"a=0,b=1": (2, 1, 7), "*": (1, 0, -1)}
    assert context_digest({"b": 1, "a": 0.0}) == "a=0,b=1"


def test_edge_evidence_grows(store: LtmStore) -> None:
    store.write([edge("G1", "G2", origin="learned", evidence=0)])
    store.write([PutEdge(edge=Edge(src="G1", dst="G2", src_kind="goal", origin="learned"), add_evidence=2)])
    store.write([PutEdge(edge=Edge(src="G1", dst="G2", src_kind="goal", origin="learned"), add_evidence=1)])
    assert [e.evidence for e in store.graph()[4]] == [3]
    store.write([DeleteEdge(src="G1", dst="G2")])
    assert store.graph()[4] == []
    ch = store.changes_since(store.last_seq() - 1)[0][0]
    assert (ch.kind, ch.op, ch.id) == ("edge", "delete", "G1->G2")


def test_models_versions_and_weights(store: LtmStore) -> None:
    m = Model(id="um_push", kind="utility", goal="G1", inputs=["focus_distance", "gripper_speed"],
              architecture={"type": "mlp", "hidden": [5, 5]}, weights=b"\x00\x01" * 100,
              stats={"samples": 40.0}, curve=[1.0, 0.5])
    store.write([PutModel(model=m)])
    store.write([PutModel(model=m)])
    _, listed = store.models(kind="utility")
    assert listed[0].weights == b"" and listed[0].version == 2 and listed[0].blob_size == 200
    _, full = store.model("um_push")
    assert full.weights == m.weights and full.curve == [1.0, 0.5]
    ch = store.changes_since(store.last_seq() - 1)[0][0]
    assert ch.item.weights == b""  # the feed never carries blobs
    with pytest.raises(StoreError):
        store.model("nope")


def test_changes_since_pages(store: LtmStore) -> None:
    for i in range(30):
        store.write([goal(f"X{i}")])
    got, last, more = store.changes_since(0, limit=10)
    assert [c.seq for c in got] == list(range(1, 11)) and more and last == 35
    got, _, more = store.changes_since(30, limit=10)
    assert [c.seq for c in got] == [31, 32, 33, 34, 35] and not more
    assert got[-1].item.id == "X29"


def test_episodes(store: LtmStore) -> None:
    eps = [Episode(tick=t, goal="G1", rewards={"task": 0.1 * t}) for t in range(10)]
    assert store.append_episodes(eps, request_id="e1") == (10, 10, False)
    assert store.append_episodes(eps, request_id="e1") == (0, 10, True)
    got, total = store.episodes(since_tick=6)
    assert [e.tick for e in got] == [7, 8, 9] and total == 10
    got, _ = store.episodes(limit=2, last=True)
    assert [e.tick for e in got] == [8, 9]
    store.max_episode_batch = 5
    with pytest.raises(StoreError):
        store.append_episodes(eps)


def test_reopen_keeps_everything_and_seq(tmp_path: Path) -> None:
    p = tmp_path / "m.sqlite"
    s = LtmStore(p)
    s.write([goal("G1")])
    s.write([goal("G2")])
    s.close()
    s = LtmStore(p)
    assert s.found_version == schema.SCHEMA_VERSION
    assert s.last_seq() == 2
    assert s.write([goal("G3")])[0] == [3]  # sequence numbers continue, never reused
    s.close()


def test_newer_schema_is_refused(tmp_path: Path) -> None:
    p = tmp_path / "m.sqlite"
    LtmStore(p).close()
    conn = sqlite3.connect(p)
    conn.execute("UPDATE schema_version SET version = 99")
    conn.commit()
    conn.close()
    with pytest.raises(RuntimeError, match="newer"):
        LtmStore(p)


def test_migration_from_empty_file(tmp_path: Path) -> None:
    p = tmp_path / "m.sqlite"
    sqlite3.connect(p).close()  # an empty database: version 0
    s = LtmStore(p)
    assert s.found_version == 0 and schema.version(s._conn) == schema.SCHEMA_VERSION
    s.close()
