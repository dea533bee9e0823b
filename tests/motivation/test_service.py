"""The real motivation process on a real router: replay determinism, the novelty queryable,
bad input, and learning that survives a restart through the real LTM."""

from __future__ import annotations

import threading
import time

import pytest

from motive import keys as K
from motive.bus import QueryError
from motive.messages import NoveltyRequest, PerceivedObject, Percept, to_builtins
from tests.motivation.helpers import BASE, OP_LTM

pytestmark = [pytest.mark.multiprocess, pytest.mark.timeout(180)]


def scripted_percepts(n: int = 60) -> list[Percept]:
    """A run with changing light, operators, bricks and a moving focus object."""
    out = []
    sc = dict(BASE)
    for t in range(n):
        sc = dict(sc)
        sc["operating_time"] = float(t)
        sc["light"] = max(0.0, 1.0 - 0.03 * (t % 35))  # decays, the lamp comes back at 35
        sc["human_present"] = sc["verifier_present"] = 1.0 if 15 <= t < 25 else 0.0
        sc["thumbs_up"] = 1.0 if t == 24 else 0.0
        sc["bricks_on_table"] = 0.0 if 40 <= t < 50 else 4.0
        sc["brick_to_assemble"] = 0.0 if 40 <= t < 50 else 1.0
        sc["pieces_in_storage"] = float(t // 12)
        held = 18 <= t < 22 or 52 <= t < 56  # an assembled piece in the gripper
        sc["holding"] = sc["assembled_in_gripper"] = 1.0 if held else 0.0
        sc["gripper_free"] = 0.0 if held else 1.0
        sc["focus_distance"] = 0.3 + 0.2 * ((t * 7) % 5) / 5
        sc["gripper_speed"] = 0.02 * (t % 3)
        obj = PerceivedObject(track_id=3, cls="green_brick", position=[0.6 + 0.001 * t, 0.0, 0.8],
                              size=[0.05, 0.05, 0.05], distance={"right": sc["focus_distance"]},
                              angle={"right": 0.0}, pixels=300)
        out.append(Percept(tick=t, stamp=float(t), scalars=sc, objects=[obj], humans=[], focus=3))
    return out


class Collector:
    def __init__(self, bus, n: int) -> None:
        self.n = n
        self.states: list = []
        self.events: list = []
        self.done = threading.Event()
        self.active = True  # subscriptions live as long as the bus: switch off when done
        bus.subscribe(K.MOTIVATION_STATE, self._on_state)
        bus.subscribe(K.MOTIVATION_EVENTS, self._on_event)

    def _on_event(self, r) -> None:
        if self.active:
            self.events.append(r.msg)

    def _on_state(self, r) -> None:
        if not self.active:
            return
        self.states.append(r.msg)
        if len(self.states) >= self.n:
            self.done.set()


def start_motivation(stack, *sets: str, name: str = "motivation"):
    args = []
    for s in sets:
        args += ["--set", s]
    stack.start_service("motivation", *args, name=name)
    stack.wait_alive([name])


def wait_subscribed(pub, timeout: float = 20.0) -> None:
    deadline = time.monotonic() + timeout
    while not pub.matching():
        assert time.monotonic() < deadline, "the motivation never subscribed to percept"
        time.sleep(0.05)


FILE_GRAPH = ("graph=file", f"graph_file={OP_LTM}", "seed=7")


def test_replay_of_a_recorded_percept_sequence_gives_identical_states(stack, tmp_path):
    from motive.recorder import Recorder
    from motive.recorder.player import Player

    percepts = scripted_percepts()
    mcap = tmp_path / "percepts.mcap"
    runs = []
    with stack.bus("test") as bus:
        # run 1: live, recorded
        start_motivation(stack, *FILE_GRAPH)
        col = Collector(bus, len(percepts))
        pub = bus.publisher(K.PERCEPT)
        wait_subscribed(pub)
        with Recorder(bus, mcap, [bus.key(K.PERCEPT)], json_views=False):
            time.sleep(0.3)
            for p in percepts:
                pub.put(p)
                time.sleep(0.01)
            assert col.done.wait(30), f"{len(col.states)} states of {len(percepts)}"
        runs.append(col)
        assert stack.stop("motivation") == 0
        col.active = False
        # run 2: a fresh process, the percepts come from the MCAP player
        start_motivation(stack, *FILE_GRAPH)
        col2 = Collector(bus, len(percepts))
        probe = bus.publisher(K.PERCEPT)
        wait_subscribed(probe)
        time.sleep(0.3)
        stats = Player(bus, mcap, speed=4.0).run()
        assert stats.published == len(percepts)
        assert col2.done.wait(30), f"{len(col2.states)} states of {len(percepts)}"
        runs.append(col2)
        assert stack.stop("motivation") == 0
    a = [to_builtins(s) for s in runs[0].states]
    b = [to_builtins(s) for s in runs[1].states]
    assert [s["tick"] for s in a] == list(range(len(percepts)))
    assert a == b
    assert [to_builtins(e) for e in runs[0].events] == [to_builtins(e) for e in runs[1].events]
    selected = {s["selected_goal"] for s in a}
    assert {"G7", "G6"} <= selected, selected  # the run is not trivial
    assert any(e.kind == "goal_achieved" for e in runs[0].events)


def test_novelty_queryable_and_bad_percepts(stack):
    start_motivation(stack, *FILE_GRAPH)
    with stack.bus("test") as bus:
        col = Collector(bus, 3)
        pub = bus.publisher(K.PERCEPT)
        wait_subscribed(pub)
        percepts = scripted_percepts(3)
        pub.put(percepts[0])
        bus.publish_raw(bus.key(K.PERCEPT), b"\x93garbage")  # not a Percept: counted, dropped
        bad = Percept(tick=1, stamp=1.0, scalars={"light": 1.0}, objects=[], humans=[])
        pub.put(bad)  # missing scalars: a state with the errors named, no crash
        pub.put(percepts[2])
        assert col.done.wait(20), len(col.states)
        assert "errors" in col.states[1].reason and "'" in col.states[1].reason
        req = NoveltyRequest(variables=["focus_distance", "gripper_speed"],
                             candidates=[[0.3, 0.0], [0.9, 0.4]])
        rep = bus.query(K.MOTIVATION_NOVELTY, req, timeout=5)
        assert len(rep.novelty) == 2 and all(0 <= v <= 1 for v in rep.novelty)
        assert rep.novelty[1] > rep.novelty[0]  # far from everything seen
        with pytest.raises(QueryError) as ei:
            bus.query(K.MOTIVATION_NOVELTY, NoveltyRequest(variables=["nope"], candidates=[[1]]),
                      timeout=5)
        assert ei.value.code == "bad_request" and "nope" in ei.value.message
    assert stack.procs["motivation"].alive()
    assert stack.stop("motivation") == 0


def test_learned_sub_goal_is_written_to_ltm_and_survives_a_restart(stack, tmp_path):
    from motive.ltm_client import LtmClient

    stack.start_service("ltm", "--set", f"db_path={tmp_path / 'ltm.sqlite'}",
                        "--set", f"seed={OP_LTM}")
    stack.wait_alive(["ltm"])
    start_motivation(stack, "graph=ltm")

    def run(bus, frames):
        col = Collector(bus, len(frames))
        pub = bus.publisher(K.PERCEPT)
        wait_subscribed(pub)
        time.sleep(0.2)
        sc = dict(BASE)
        for t, changes in enumerate(frames):
            sc = {**sc, **changes, "operating_time": float(t)}
            pub.put(Percept(tick=t, stamp=float(t), scalars=sc, objects=[], humans=[]))
        assert col.done.wait(30), len(col.states)
        time.sleep(0.3)  # the last events
        col.active = False
        return col

    with stack.bus("test") as bus:
        frames = [{}] * 3 + [{"bricks_on_table": 0.0, "brick_to_assemble": 0.0}] * 4 + [{"human_present": 1.0, "helper_present": 1.0},
                                                                {"bricks_on_table": 4.0, "brick_to_assemble": 1.0}]
        col = run(bus, frames)
        learned = [e for e in col.events if e.kind == "edge_learned"]
        assert any(e.detail.get("src") == "G8" and e.detail.get("dst") == "G3" for e in learned)
        ltm = LtmClient(bus)
        deadline = time.monotonic() + 20
        while True:
            edges = {(e.src, e.dst): e for e in ltm.get_graph().edges}
            if ("G8", "G3") in edges:
                break
            assert time.monotonic() < deadline, "the learned edge never reached the LTM"
            time.sleep(0.2)
        assert edges[("G8", "G3")].origin == "learned"
        assert {d.name for d in ltm.get_graph().drives} >= {"maintenance", "integrity"}
        assert stack.stop("motivation") == 0
        # a new process reads the graph from the LTM: the edge is there from the first step
        start_motivation(stack, "graph=ltm")
        col = run(bus, [{}] * 2 + [{"bricks_on_table": 0.0, "brick_to_assemble": 0.0}] * 4)
        last = col.states[-1]
        assert last.selected_goal == "G3" and last.selected_drive == "task", last.reason
        # a change made in LTM by another writer reaches the running motivation
        ltm.put_goal(id="G12", name="light_on_request", predicate="light > 0.9",
                     origin="discovered")
        ltm.put_edge("energy", "G12", src_kind="drive", origin="learned", weight=1.0)
        deadline = time.monotonic() + 20
        while True:
            col = run(bus, [{"light": 0.0}])
            if any(g.goal_id == "G12" for g in col.states[-1].goals):
                break
            assert time.monotonic() < deadline, "the LTM change never reached the motivation"
            time.sleep(0.5)
        g12 = next(g for g in col.states[-1].goals if g.goal_id == "G12")
        assert g12.drive == "energy" and g12.activation > 0.5
    assert stack.stop("motivation") == 0
