"""The LTM process over Zenoh: reads, acknowledged writes, error replies, change feed, robots."""

from __future__ import annotations

import threading
from pathlib import Path

import msgspec
import pytest

from motive import keys as K
from motive.bus import Bus, QueryError
from motive.ltm_client import LtmClient
from motive.messages import encode
from motive.messages.ltm import ContextCondition, Edge, Goal, LtmChange, Model, PutEdge, PutGoal
from motive.testing import REPO, Stack

pytestmark = pytest.mark.multiprocess
SEED = str(REPO / "experiments" / "operational" / "ltm.yaml")


def _start(stack: Stack, tmp_path: Path, *extra: str) -> None:
    stack.start_service(
        "ltm", "--set", f"db_path={tmp_path / '{robot}.sqlite'}", "--set", f"seed={SEED}",
        "--set", "max_blob_bytes=4096", *extra,
    )
    stack.wait_alive(["ltm"])


def test_read_write_errors_and_feed(stack: Stack, tmp_path: Path) -> None:
    _start(stack, tmp_path)
    with stack.bus("motivation") as bus:
        ltm = LtmClient(bus, retries=1)
        g = ltm.get_graph()
        assert len(g.goals) == 11 and len(g.edges) == 13 and g.seq == 51

        seen: list[LtmChange] = []
        got = threading.Event()

        def on_change(ch: LtmChange) -> None:
            seen.append(ch)
            if ch.kind == "edge":
                got.set()

        follower = ltm.follow_changes(on_change, since=g.seq, poll_s=60)
        r = ltm.put_goal(id="G12", name="brick_pushed_off", predicate="delta(bricks_on_table) < -0.5",
                         origin="discovered", contexts=[("bricks_on_table > 0", "no brick")])
        assert r.seqs == [52] and r.last_seq == 52
        r = ltm.put_edge("task", "G12", origin="learned", evidence=1)
        assert got.wait(10), seen
        assert [c.seq for c in seen] == [52, 53] and seen[0].item.id == "G12"
        assert follower.filled == 0  # both arrived on the live feed

        detail = ltm.get_goal("G12")
        assert detail.goal.contexts == [ContextCondition(expr="bricks_on_table > 0", reason="no brick")]
        assert [e.src for e in detail.edges_in] == ["task"]
        ltm.record_context("G12", "push_object", {"bricks_on_table": 2}, success=True, tick=5)
        assert [(c.context, c.successes) for c in ltm.get_contexts("G12")] == [("bricks_on_table=2", 1)]
        assert {p.id for p in ltm.list_policies()} >= {"grasp_object", "ask_nicely", "explore"}

        ltm.put_model(Model(id="um_grasp", kind="utility", goal="G8", weights=b"w" * 100))
        assert ltm.list_models()[0].weights == b"" and ltm.get_model("um_grasp").weights == b"w" * 100

        # bad writes: an error reply saying why; nothing changes
        before = ltm.last_seq()
        cases = [
            (lambda: ltm.put_edge("G1", "G99"), "unknown_goal"),
            (lambda: ltm.put_edge("G10", "G7"), "cycle"),
            (lambda: ltm.put_edge("thirst", "G1", src_kind="drive"), "unknown_drive"),
            (lambda: ltm.put_goal(id="G13", name="x", predicate="1 +"), "bad_expr"),
            (lambda: ltm.put_model(Model(id="big", kind="world", weights=b"x" * 5000)), "blob_too_large"),
            (lambda: ltm.record_context("G404", "explore", None, True), "unknown_goal"),
        ]
        for call, code in cases:
            with pytest.raises(QueryError) as ei:
                call()
            assert ei.value.code == code, ei.value
        with pytest.raises(QueryError) as ei:
            ltm.write([PutGoal(goal=Goal(id="G14", name="ok", predicate="holding > 0.5")),
                       PutEdge(edge=Edge(src="G14", dst="G14", src_kind="goal"))])
        assert ei.value.code == "bad_edge" and "self-loop" in ei.value.message
        # a wrong schema: raw bytes of another message on ltm/write
        replies = list(bus.session.get(bus.key(K.LTM_WRITE), payload=encode(ContextCondition(expr="a", reason="b")),
                                       timeout=5))
        assert replies and replies[0].err is not None and b"bad_schema" in replies[0].err.payload.to_bytes()
        assert ltm.last_seq() == before
        assert "G14" not in {x.id for x in ltm.list_goals()}
        st = ltm.stats()
        assert st.rejected.get("unknown_goal") == 2 and st.rejected.get("cycle") == 1
        assert st.rejected.get("bad_schema") == 1 and st.rejected.get("blob_too_large") == 1
        assert st.schema_version == 1 and st.counts["goals"] == 12

        # episodes: buffered by the client, one transaction per batch
        ltm.episode_batch = 5
        acks = [ltm.append_episode(t, goal="G7", policy="put_object_in", rewards={"task": 0.1},
                                   scalars={"light": 0.5}) for t in range(12)]
        assert sum(a is not None for a in acks) == 2
        assert ltm.flush_episodes().total == 12
        assert [e.tick for e in ltm.episodes(since_tick=9)] == [10, 11]
        follower.close()
        ltm.close()
    assert stack.stop("ltm") == 0


def test_changes_survive_restart_and_catch_up(stack: Stack, tmp_path: Path) -> None:
    _start(stack, tmp_path)
    with stack.bus("policies") as bus:
        ltm = LtmClient(bus, retries=1)
        first = ltm.last_seq()
        ltm.put_goal(id="G20", name="a", predicate="holding > 0.5")
    assert stack.stop("ltm") == 0
    # a writer while this client is away
    _start(stack, tmp_path)  # same database: not re-seeded
    with stack.bus("motivation") as bus:
        ltm = LtmClient(bus, retries=1)
        ltm.put_goal(id="G21", name="b", predicate="holding < 0.5")
        changes = ltm.changes_since(first)
        assert [c.id for c in changes] == ["G20", "G21"] and changes[1].seq == first + 2
        assert len(ltm.get_graph().goals) == 13
        # a write retried with the same request id (its reply was lost) is applied once
        op = [PutEdge(edge=Edge(src="G20", dst="G21", src_kind="goal", origin="learned"), add_evidence=1)]
        r1 = ltm.write(op, request_id="retry-1")
        r2 = ltm.write(op, request_id="retry-1")
        assert (r1.duplicate, r2.duplicate, r1.seqs) == (False, True, r2.seqs)
        assert [e.evidence for e in ltm.get_goal("G20").edges_out] == [1]


def test_serves_several_robots(stack: Stack, tmp_path: Path) -> None:
    _start(stack, tmp_path, "--set", f"robots=[{stack.robot}, r2]")
    cfg2 = msgspec.structs.replace(stack.bus_config(), robot="r2")
    with stack.bus("a") as b1, Bus(cfg2, "b") as b2:
        l1, l2 = LtmClient(b1, retries=1), LtmClient(b2, retries=1)
        l2.put_goal(id="G30", name="only_r2", predicate="holding > 0.5")
        assert "G30" in {g.id for g in l2.list_goals()}
        assert "G30" not in {g.id for g in l1.list_goals()}
        assert l1.stats().robot == stack.robot and l2.stats().robot == "r2"
    assert (tmp_path / "r2.sqlite").exists() and (tmp_path / f"{stack.robot}.sqlite").exists()


def test_large_model_blob_roundtrip(stack: Stack, tmp_path: Path) -> None:
    _start(stack, tmp_path, "--set", "max_blob_bytes=8388608")
    blob = bytes(range(256)) * (6 * 1024 * 1024 // 256)  # 6 MiB
    with stack.bus("policies") as bus:
        ltm = LtmClient(bus, retries=1, timeout=30)
        ltm.put_model(Model(id="wm_big", kind="world", weights=blob, weights_format="raw"))
        m = ltm.get_model("wm_big")
        assert m.weights == blob and m.blob_size == len(blob) and m.version == 1
