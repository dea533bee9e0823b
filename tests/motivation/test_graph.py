"""Propagation, inhibition and selection on hand-made graphs, and the dependency cache."""

import random

import pytest

from motive.messages.ltm import ContextCondition, Edge, Goal
from services.motivation.graph import DriveGoalGraph, GraphError


def goal(gid, predicate="false", *contexts):
    return Goal(id=gid, name=f"name_{gid}", predicate=predicate,
                contexts=[ContextCondition(expr=e, reason=r) for e, r in contexts])


def dedge(d, g, w=1.0):
    return Edge(src=d, dst=g, src_kind="drive", weight=w)


def gedge(a, b, w=1.0, origin="innate", evidence=0):
    return Edge(src=a, dst=b, src_kind="goal", weight=w, origin=origin, evidence=evidence)


def build(drives, goals, edges, decay=0.5):
    g = DriveGoalGraph(drives, decay=decay)
    for x in goals:
        g.add_goal(x)
    for e in edges:
        g.add_edge(e)
    return g


def acts(g, weighted, env=None):
    view, sel = g.step(weighted, env or {}, None)
    return {s.id: s for s in view.statuses()}, sel


def test_propagation_rule_max_over_parents_times_decay():
    #   d1 -> A -> C -> D      d2 -> B -> C      d1 -(0.5)-> E
    g = build(
        ["d1", "d2"],
        [goal(x) for x in "ABCDE"],
        [dedge("d1", "A"), dedge("d2", "B"), gedge("A", "C"), gedge("B", "C"), gedge("C", "D"),
         dedge("d1", "E", 0.5)],
    )
    st, sel = acts(g, {"d1": 0.8, "d2": 0.9})
    assert st["A"].activation == pytest.approx(0.8) and st["A"].drive == "d1"
    assert st["B"].activation == pytest.approx(0.9)
    assert st["C"].activation == pytest.approx(0.45) and st["C"].drive == "d2"  # max(0.4, 0.45)
    assert st["D"].activation == pytest.approx(0.225) and st["D"].drive == "d2"
    assert st["E"].activation == pytest.approx(0.4)
    assert sel.goal == "B" and sel.drive == "d2"
    assert sel.path == ["d2", "B"]
    st, sel = acts(g, {"d1": 0.8, "d2": 0.1})
    assert st["C"].activation == pytest.approx(0.4) and st["C"].drive == "d1"
    assert g.path_of("D", "d1") == ["d1", "A", "C", "D"]


def test_edge_weight_scales_goal_edges_too():
    g = build(["d"], [goal("A"), goal("B")], [dedge("d", "A"), gedge("A", "B", 0.5)], decay=0.8)
    st, _ = acts(g, {"d": 1.0})
    assert st["B"].activation == pytest.approx(0.4)


def test_selection_skips_unavailable_and_achieved_goals_down_the_chain():
    # top <- mid <- low, like G7 <- G11 <- G9: activation top > mid > low
    g = build(
        ["task"],
        [goal("top", "stored > 0.5", ("holding > 0.5", "the gripper is empty")),
         goal("mid", "holding > 0.5", ("bricks > 0.5", "no brick on the table")),
         goal("low", "free > 0.5")],
        [dedge("task", "top"), gedge("top", "mid"), gedge("mid", "low")],
    )
    env = {"stored": 0, "holding": 0, "bricks": 1, "free": 1}
    st, sel = acts(g, {"task": 1.0}, env)
    assert not st["top"].available and st["top"].reason == "the gripper is empty"
    assert sel.goal == "mid" and "top" in sel.reason and "the gripper is empty" in sel.reason
    env = {"stored": 0, "holding": 1, "bricks": 1, "free": 0}
    st, sel = acts(g, {"task": 1.0}, env)
    assert sel.goal == "top"
    env = {"stored": 0, "holding": 0, "bricks": 0, "free": 0}
    st, sel = acts(g, {"task": 1.0}, env)
    assert sel.goal == "low"  # the last reachable step
    env = {"stored": 0, "holding": 0, "bricks": 0, "free": 1}
    st, sel = acts(g, {"task": 1.0}, env)
    assert sel.goal == "" and st["low"].achieved and "already achieved" in st["low"].reason
    assert "no available goal" in sel.reason


def test_ties_are_broken_by_goal_id_and_zero_activation_is_never_selected():
    g = build(["d", "e"], [goal("B"), goal("A"), goal("C")],
              [dedge("d", "B"), dedge("d", "A"), dedge("e", "C")])
    _, sel = acts(g, {"d": 0.5, "e": 0.0})
    assert sel.goal == "A"
    _, sel = acts(g, {"d": 0.0, "e": 0.0})
    assert sel.goal == ""


def test_retired_goals_and_weak_learned_edges_do_not_count():
    g = DriveGoalGraph(["d"], decay=0.9, min_evidence=2)
    g.add_goal(goal("A"))
    g.add_goal(goal("B", "false", ("false", "never")))
    g.add_goal(goal("C"))
    g.add_edge(dedge("d", "B"))
    g.add_edge(gedge("B", "A", origin="learned", evidence=1))
    g.add_edge(gedge("B", "C", origin="learned", evidence=2))
    st, sel = acts(g, {"d": 1.0})
    assert st["A"].activation == 0.0 and st["C"].activation == pytest.approx(0.9)
    g.add_goal(Goal(id="C", name="c", predicate="false", retired=True))
    st, sel = acts(g, {"d": 1.0})
    assert "C" not in st and sel.goal == ""


def test_cycles_and_self_loops_are_refused():
    g = build(["d"], [goal("A"), goal("B"), goal("C")], [gedge("A", "B"), gedge("B", "C")])
    with pytest.raises(GraphError, match="cycle"):
        g.add_edge(gedge("C", "A"))
    with pytest.raises(GraphError, match="self-loop"):
        g.add_edge(gedge("A", "A"))
    with pytest.raises(GraphError, match="goal X"):
        g.add_goal(goal("X", "x +"))


def test_bad_context_expression_inhibits_with_reason():
    g = build(["d"], [goal("A", "false", ("missing_scalar > 1", "needs the scalar"))],
              [dedge("d", "A")])
    st, sel = acts(g, {"d": 1.0}, {})
    assert not st["A"].available and "context error" in st["A"].reason
    assert "missing_scalar" in st["A"].reason and sel.goal == ""


def test_dependency_cache_gives_the_same_results_as_full_evaluation():
    rng = random.Random(3)
    names = [f"s{i}" for i in range(12)]
    goals = []
    for i in range(300):
        a, b = rng.sample(names, 2)
        pred = f"{a} > 0.5" if i % 7 else f"delta({a}) > 0.5"
        goals.append(goal(f"G{i}", pred, (f"{b} > 0.3", f"needs {b}")))
    edges = [dedge("d", f"G{i}") for i in range(0, 300, 10)]
    edges += [gedge(f"G{i}", f"G{i + 1}") for i in range(299) if (i + 1) % 10]
    cached = build(["d"], goals, edges, 0.9)
    full = build(["d"], goals, edges, 0.9)
    prev = None
    env = {n: 0.0 for n in names}
    evaluated = 0
    for _ in range(60):
        env = dict(env)
        for n in rng.sample(names, 2):
            env[n] = float(rng.random() > 0.5)
        changed = None if prev is None else {k for k in env if env[k] != prev[k]}
        v1, sel1 = cached.step({"d": 1.0}, env, prev, changed)
        evaluated += cached.last_evaluated
        v2, sel2 = full.step({"d": 1.0}, env, prev, None)
        assert [(s.id, s.achieved, s.context_ok, s.reason) for s in v1.statuses()] == [
            (s.id, s.achieved, s.context_ok, s.reason) for s in v2.statuses()
        ]
        assert sel1 == sel2
        prev = env
    assert evaluated < 60 * 600 * 0.6  # the cache saves work


def test_drive_goals_and_links():
    g = build(["d", "e"], [goal(x) for x in "ABCD"],
              [dedge("d", "A"), gedge("A", "B"), gedge("B", "C"), dedge("e", "D")])
    assert g.drive_goals("d") == {"A", "B", "C"}
    assert g.linked("C", "A") and g.linked("A", "C") and not g.linked("A", "D")


def test_ties_prefer_learned_goals_over_innate_ones():
    g = DriveGoalGraph(["eff"], decay=0.9)
    g.add_goal(goal("G2"))
    g.add_goal(Goal(id="V1", name="v", predicate="false", origin="virtual"))
    g.add_goal(Goal(id="L1", name="l", predicate="false", origin="discovered"))
    for x in ("G2", "V1", "L1"):
        g.add_edge(dedge("eff", x))
    _, sel = acts(g, {"eff": 0.5})
    assert sel.goal == "V1"
    g.add_goal(Goal(id="V1", name="v", predicate="false", origin="virtual", retired=True))
    _, sel = acts(g, {"eff": 0.5})
    assert sel.goal == "L1"
