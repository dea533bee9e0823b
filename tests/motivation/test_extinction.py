"""Extinction of learned sub-goal edges: a learned B -> A that fails its test (A reached,
B still blocked ``extinction_window`` steps later) loses its evidence and is forgotten;
one that passes it stays."""

from motive.messages.ltm import DeleteEdge
from tests.motivation.helpers import Runner, motivation

EMPTY = {"bricks_on_table": 0.0, "brick_to_assemble": 0.0}


def learn_g8_g3(r: Runner) -> None:
    r.steps(3)
    r.steps(4, **EMPTY)  # bricks run out
    r.step(human_present=1.0, helper_present=1.0, **EMPTY)  # a human arrives (G3)
    r.step(bricks_on_table=4.0, brick_to_assemble=1.0)  # ...and brings bricks: G8 reachable
    assert ("G8", "G3") in r.m.graph.edges
    r.steps(3, human_present=0.0, helper_present=0.0)


def test_asking_that_brings_no_bricks_makes_the_robot_forget_the_sub_goal():
    r = Runner(motivation())
    learn_g8_g3(r)
    w = r.m.cfg.learning.extinction_window
    s = r.steps(2, **EMPTY)[-1].state
    assert s.selected_goal == "G3" and s.selected_drive == "task"  # the learned edge applies
    out = [r.step(human_present=1.0, helper_present=1.0, **EMPTY)]  # a human comes, but brings nothing
    out += r.steps(w + 1, human_present=0.0, helper_present=0.0, **EMPTY)
    ev = [e for res in out for e in res.events if e.kind == "edge_learned"]
    assert [e.detail["rule"] for e in ev] == ["extinction"], ev
    assert ev[0].detail["src"] == "G8" and ev[0].detail["dst"] == "G3"
    assert ("G8", "G3") not in r.m.graph.edges
    assert any(isinstance(op, DeleteEdge) and (op.src, op.dst) == ("G8", "G3")
               for res in out for op in res.writes)
    # the task has no reachable goal again: novelty explores
    s = r.step(**EMPTY).state
    assert s.selected_drive == "novelty"
    # new evidence: the edge is learned again
    r.step(human_present=1.0, helper_present=1.0, **EMPTY)
    r.step(bricks_on_table=4.0, brick_to_assemble=1.0)
    assert ("G8", "G3") in r.m.graph.edges


def test_a_sub_goal_that_keeps_its_promise_stays():
    r = Runner(motivation())
    learn_g8_g3(r)
    w = r.m.cfg.learning.extinction_window
    r.steps(2, **EMPTY)
    r.step(human_present=1.0, helper_present=1.0, **EMPTY)
    r.steps(2, **EMPTY)
    out = r.steps(w + 2, bricks_on_table=2.0, brick_to_assemble=1.0)  # bricks came, a bit later
    assert not [e for res in out for e in res.events if e.kind == "edge_learned"]
    assert ("G8", "G3") in r.m.graph.edges


def test_extinction_window_0_keeps_every_learned_edge():
    r = Runner(motivation(learning={"extinction_window": 0}))
    learn_g8_g3(r)
    r.step(human_present=1.0, helper_present=1.0, **EMPTY)
    r.steps(30, human_present=0.0, helper_present=0.0, **EMPTY)
    assert ("G8", "G3") in r.m.graph.edges
