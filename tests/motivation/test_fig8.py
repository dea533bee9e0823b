"""The Fig. 8 drive-goal graph (experiments/operational/ltm.yaml) with the contexts of
PAPER-NOTES, the operational drives, learning of sub-goals and goals, virtual goals."""

import msgspec
import pytest

from motive.messages import PerceivedObject, Percept, WorldModelError
from motive.messages.ltm import ContextCondition
from tests.motivation.helpers import BASE, Runner, fig8_data, motivation


def by_id(state):
    return {g.goal_id: g for g in state.goals}


def test_start_task_drive_only_and_no_human_goal_available():
    r = Runner(motivation())
    s = r.step().state
    drives = {d.name: d for d in s.drives}
    assert drives["task"].weighted == pytest.approx(0.85)
    assert drives["human"].raw == 0.0 and drives["energy"].raw == pytest.approx(0.0, abs=1e-6)
    g = by_id(s)
    assert not g["G5"].available and g["G5"].inhibited_reason == "no human is present"
    assert not g["G6"].available and g["G6"].inhibited_reason == "no human is present"
    # G7 is not reachable yet (no assembled piece): the chain's next reachable step is G8
    assert not g["G7"].available and s.selected_goal == "G8" and s.selected_drive == "task"
    assert g["G11"].activation == pytest.approx(0.85 * 0.95)  # decay per sub-goal edge
    assert g["G10"].activation == pytest.approx(0.85 * 0.95**4)


def test_low_light_energy_selects_the_switch_then_asks_a_human_once_the_button_is_gone():
    r = Runner(motivation())
    r.steps(3)
    s = r.step(light=0.2).state
    assert s.selected_goal == "G4" and s.selected_drive == "energy"
    # too dark to find the switch (the skills need light): asking a human is what is left
    s = r.step(light=0.12).state
    g = by_id(s)
    assert g["G4"].inhibited_reason == "too dark to find the switch" and g["G3"].available
    s = r.step(button_present=0.0, light=0.2).state
    g = by_id(s)
    assert not g["G4"].available and g["G4"].inhibited_reason == "the button has been removed"
    assert s.selected_goal == "G3" and s.selected_drive == "energy"
    assert "G4" in s.reason and "button" in s.reason


def test_the_energy_drive_asks_for_the_helper_while_an_operator_is_there():
    """After the button's removal, light low, the collector present (G3 was "human_present"
    and so already held: Fig. 10 seed 5 shifted asked only once the collector had left)."""
    r = Runner(motivation())
    r.steps(3)
    visit = {"human_present": 1.0, "collector_present": 1.0, "basket_present": 1.0, "button_present": 0.0}
    s = r.step(light=0.3, **visit).state
    assert by_id(s)["G3"].available
    assert s.selected_goal == "G3" and s.selected_drive == "energy", s.reason
    s = r.step(light=0.29, helper_present=1.0, **visit).state  # the helper is here: G3 holds
    assert not by_id(s)["G3"].available


def test_operators_are_told_apart_by_context():
    r = Runner(motivation())
    r.steps(2)
    held = {"holding": 1.0, "gripper_free": 0.0, "assembled_in_gripper": 1.0}
    s = r.step(human_present=1.0, verifier_present=1.0, **held).state
    g = by_id(s)
    assert s.selected_goal == "G6" and s.selected_drive == "human"
    assert not g["G5"].available and "verification operator" in g["G5"].inhibited_reason
    s = r.step(verifier_present=0.0, collector_present=1.0, basket_present=1.0, **held).state
    g = by_id(s)
    assert s.selected_goal == "G5"
    assert not g["G6"].available and "collection operator" in g["G6"].inhibited_reason
    # the thumbs-up satisfies the human drive: back to the task
    res = r.step(thumbs_up=1.0, **held)
    assert res.state.selected_goal == "G7"  # store the piece it holds
    assert any(e.kind == "drive_reduced" and e.drive == "human" for e in res.events)


def test_no_bricks_and_empty_gripper_leaves_the_task_without_goals_and_novelty_leads():
    r = Runner(motivation())
    r.steps(3)
    s = r.steps(3, bricks_on_table=0.0, brick_to_assemble=0.0)[-1].state
    g = by_id(s)
    for gid in ("G7", "G8", "G9", "G11"):
        assert not g[gid].available
        assert g[gid].inhibited_reason == "no brick on the table and the gripper is empty"
    assert s.selected_goal == "G1" and s.selected_drive == "novelty"
    assert "strongest" not in s.reason  # a goal was selected
    assert max(s.drives, key=lambda d: d.weighted).name == "task"


def test_learning_asking_a_human_becomes_a_sub_goal_of_piece_in_gripper():
    r = Runner(motivation())
    r.steps(3)
    r.steps(4, bricks_on_table=0.0, brick_to_assemble=0.0)  # bricks run out: novelty explores
    arrive = r.step(human_present=1.0, helper_present=1.0)  # ask_nicely brought the helper (G3)
    assert any(e.kind == "goal_achieved" and e.goal_id == "G3" for e in arrive.events)
    refill = r.step(bricks_on_table=4.0, brick_to_assemble=1.0)  # the operator puts new bricks on the table
    learned = [e for e in arrive.events + refill.events if e.kind == "edge_learned"]
    assert any(e.detail["src"] == "G8" and e.detail["dst"] == "G3" for e in learned), learned
    assert not any(e.detail["src"] in ("G7", "G9", "G11") for e in learned)  # only the deepest
    assert ("G8", "G3") in r.m.graph.edges
    assert r.m.graph.edges[("G8", "G3")].origin == "learned"
    writes = [op for op in refill.writes]
    assert any(getattr(op, "edge", None) is not None and op.edge.src == "G8" for op in writes)
    # the same situation again: now G3 is reachable for the task drive and beats novelty
    r.step(human_present=0.0, helper_present=0.0)
    s = r.steps(3, bricks_on_table=0.0, brick_to_assemble=0.0)[-1].state
    g = by_id(s)
    assert g["G3"].drive == "task"
    assert g["G3"].activation == pytest.approx(0.85 * 0.95**4)
    assert s.selected_goal == "G3" and s.selected_drive == "task"
    assert "G8 > G3" in s.reason


def test_a_helper_called_for_light_who_refills_the_table_just_emptied_teaches_g3_for_g8():
    """The energy drive asks for light (G3); the bricks run out; the helper, arriving 3 steps
    after the request, turns the light on and refills the table: G8 was blocked for only 2
    steps (the helper's delay less the step of the request), and asking a human brought
    bricks all the same (Fig. 10 seed 3 shifted: not learned with min_blocked 3, and the
    refill lasted to step 400). One blocked step (a flicker) still teaches nothing."""
    r = Runner(motivation())
    r.steps(3)
    s = r.step(button_present=0.0, light=0.3).state
    assert s.selected_goal == "G3" and s.selected_drive == "energy"
    empty = {"button_present": 0.0, "light": 0.28, "bricks_on_table": 0.0, "brick_to_assemble": 0.0}
    r.steps(2, **empty)
    res = r.step(button_present=0.0, light=1.0, human_present=1.0, helper_present=1.0, bricks_on_table=4.0,
                 brick_to_assemble=1.0)
    assert any(e.kind == "goal_achieved" and e.goal_id == "G3" for e in res.events)
    learned = [e for e in res.events if e.kind == "edge_learned"]
    assert [(e.detail["src"], e.detail["dst"]) for e in learned] == [("G8", "G3")], learned


def test_a_goal_reached_while_its_context_ruled_it_out_is_not_what_brought_the_bricks():
    """After the button's removal the helper, called for light, turns the light on: G4's
    predicate (the light jumped) holds, a step after the helper is seen (G3) and as the new
    bricks are: G3 is learned for G8, not G4, which the robot could not pursue then (run
    h1-d-9 learned G8 -> G4)."""
    r = Runner(motivation())
    r.steps(3)
    empty = {"button_present": 0.0, "light": 0.3, "bricks_on_table": 0.0, "brick_to_assemble": 0.0}
    r.steps(4, **empty)
    arrive = r.step(**dict(empty, human_present=1.0, helper_present=1.0))
    assert any(e.kind == "goal_achieved" and e.goal_id == "G3" for e in arrive.events)
    res = r.step(button_present=0.0, human_present=1.0, helper_present=1.0, light=1.0, bricks_on_table=4.0,
                 brick_to_assemble=1.0)
    assert any(e.kind == "goal_achieved" and e.goal_id == "G4" for e in res.events)
    learned = [(e.detail["src"], e.detail["dst"]) for e in arrive.events + res.events if e.kind == "edge_learned"]
    assert learned == [("G8", "G3")], learned


def test_a_refill_that_came_while_the_robot_held_a_piece_teaches_g3_for_g8():
    """Fig. 10 seeds 7 and 9 (session 8): the helper, asked for at the run-out, brought bricks
    while the robot held a piece; G8 became available only when the robot put the piece down
    (its own doing, which teaches nothing by itself). The bricks' condition came to hold right
    after G3, while G8 was blocked, with no progress on G8's chain: G8 -> G3 is learned then.
    Not when the condition came with such progress (a brick put in the assembly area, G9)."""
    def run(progress: bool) -> list[tuple[str, str, str]]:
        r = Runner(motivation())
        r.steps(3)
        held = {"holding": 1.0, "gripper_free": 0.0, "piece_in_gripper": 1.0}
        # the bricks run out while the robot holds one, in the dark: it asks for help (G3)
        r.steps(3, bricks_on_table=0.0, brick_to_assemble=0.0, button_present=0.0, light=0.3, **held)
        assert r.step().state.selected_goal == "G3"
        events = list(r.step(light=1.0, human_present=1.0, helper_present=1.0).events)  # G3
        refill = {"bricks_on_table": 2.0, "brick_to_assemble": 1.0}
        if progress:  # it also put its brick in the assembly area (G9) as the bricks came
            refill.update(piece_in_assembly_area=1.0)
        events += r.step(**refill).events
        events += [e for res in r.steps(2) for e in res.events]
        events += r.step(holding=0.0, gripper_free=1.0, piece_in_gripper=0.0).events  # G8 available
        return [(e.detail["src"], e.detail["dst"], e.detail["rule"]) for e in events if e.kind == "edge_learned"]

    assert run(progress=False) == [("G8", "G3", "subgoal_earlier")]
    assert ("G8", "G3", "subgoal_earlier") not in run(progress=True)


def test_reachability_contexts_walk_the_chain_to_the_next_reachable_step():
    """With a reachability precondition on each goal of the chain, the most activated
    available goal is always the next step towards G7."""
    extra = {
        "G7": ("assembled_in_gripper > 0.5", "no assembled piece in the gripper"),
        "G11": ("assembled > 0.5 and gripper_free > 0.5", "no assembled piece to pick up"),
        "G9": ("piece_in_gripper > 0.5", "no brick in the gripper"),
        "G8": ("gripper_free > 0.5", "the gripper is not free"),
        "G10": ("holding > 0.5", "the gripper holds nothing"),
    }
    data = fig8_data()
    data.goals = [
        msgspec.structs.replace(
            g, contexts=[*g.contexts, ContextCondition(expr=extra[g.id][0], reason=extra[g.id][1])]
        ) if g.id in extra else g
        for g in data.goals
    ]
    m = motivation(data)
    r = Runner(m)
    assert r.step().state.selected_goal == "G8"  # grasp a brick
    s = r.step(holding=1.0, gripper_free=0.0, piece_in_gripper=1.0).state
    assert s.selected_goal == "G9"  # put it in the assembly area
    assert "G7" in s.reason and "G11" in s.reason
    s = r.step(holding=0.0, gripper_free=1.0, piece_in_gripper=0.0, assembled=1.0).state
    assert s.selected_goal == "G11"  # pick the assembled piece up
    s = r.step(holding=1.0, gripper_free=0.0, assembled=0.0, assembled_in_gripper=1.0).state
    assert s.selected_goal == "G7"  # store it
    s = r.step(holding=1.0, gripper_free=0.0, assembled_in_gripper=0.0).state
    assert s.selected_goal == "G10"  # holding something useless: free the gripper


def test_a_drive_reduced_during_exploration_creates_a_goal_for_it():
    data = fig8_data()
    data.edges = [e for e in data.edges if e.src == "novelty"]  # only novelty -> G1
    data.goals = [g for g in data.goals if g.id == "G1"]
    r = Runner(motivation(data))
    r.steps(3)
    dark = r.steps(3, light=0.0)[-1].state
    assert dark.selected_goal == "G1"  # the energy drive has no goal yet
    res = r.step(light=1.0)  # the light came back while exploring
    ev = [e for e in res.events if e.kind == "goal_learned"]
    assert len(ev) == 1 and ev[0].drive == "energy"
    gid = ev[0].goal_id
    goal = r.m.graph.goals[gid].goal
    assert goal.origin == "discovered" and goal.predicate == "light > 0.5"
    assert ("energy", gid) in r.m.graph.edges
    s = r.steps(2, light=0.0)[-1].state
    assert s.selected_goal == gid and s.selected_drive == "energy"


def test_a_thumbs_up_is_not_learned_as_a_goal_of_the_human_drive():
    """The drive's own satisfaction (thumbs_up > 0.5 for the human drive) restates the need:
    a thumbs-up arriving while the robot was busy elsewhere creates no goal."""
    data = fig8_data()
    data.edges = [e for e in data.edges if e.src == "novelty"]
    data.goals = [g for g in data.goals if g.id == "G1"]
    r = Runner(motivation(data))
    r.steps(3)
    r.steps(3, human_present=1.0, verifier_present=1.0)
    res = r.step(thumbs_up=1.0)
    assert any(e.kind == "drive_reduced" and e.drive == "human" for e in res.events)
    assert not [e for e in res.events if e.kind == "goal_learned"]


def test_coefficient_override_changes_the_order():
    m = motivation(coefficients={"task": 0.99})
    r = Runner(m)
    r.steps(2)
    s = r.step(human_present=1.0, verifier_present=1.0).state
    assert s.selected_goal == "G8"  # c_task > c_human: the operator is ignored (Fig. 9 a)
    assert s.selected_drive == "task"
    with pytest.raises(ValueError, match="coefficients.tsk"):
        motivation(coefficients={"tsk": 1.0})


def _obj_percept(tick, x, speed, dist, err_scalars=None):
    sc = dict(BASE, focus_distance=dist, gripper_speed=speed, operating_time=float(tick))
    sc.update(err_scalars or {})
    obj = PerceivedObject(track_id=7, cls="orange_brick", position=[x, 0.0, 0.8],
                          size=[0.05, 0.05, 0.05], distance={"right": dist}, angle={"right": 0.0},
                          pixels=200)
    return Percept(tick=tick, stamp=float(tick), scalars=sc, objects=[obj], humans=[], focus=7)


def wm(tick, error):
    return WorldModelError(tick=tick, model_id="wm", error=error, variables=[], predicted=[],
                           actual=[])


def with_virtual_goals(m):
    """The operational spec with virtual goals switched on for the effectance drive."""
    m.spec.drives["effectance"] = msgspec.structs.replace(m.spec.drives["effectance"],
                                                          virtual_goals=True)
    return m


def test_no_virtual_goals_unless_the_drive_spec_asks_for_them():
    m = motivation()
    m.step(_obj_percept(0, 0.50, 0.05, 0.02))
    m.step(_obj_percept(1, 0.55, 0.0, 0.3))
    m.effectance.on_error(wm(1, 0.9))
    res = m.step(_obj_percept(2, 0.55, 0.0, 0.3))
    assert not [e for e in res.events if e.kind == "virtual_goal_created"]


def test_virtual_goal_created_on_an_unpredicted_push_and_retired_once_mastered():
    m = with_virtual_goals(motivation(effectance={"retire_reaches": 3, "retire_window": 30}))
    m.step(_obj_percept(0, 0.50, 0.05, 0.02))  # the gripper at the brick
    m.step(_obj_percept(1, 0.55, 0.0, 0.3))  # the brick has moved 5 cm
    m.effectance.on_error(wm(1, 0.9))  # the executive's world model did not predict it
    res = m.step(_obj_percept(2, 0.55, 0.0, 0.3))  # (the error of tick 1 arrives after it)
    created = [e for e in res.events if e.kind == "virtual_goal_created"]
    assert len(created) == 1
    vid = created[0].goal_id
    vg = m.graph.goals[vid].goal
    assert vg.origin == "virtual" and vg.created_tick == 1
    assert vg.predicate == ("(objects_moved > 0.02) and (moved_gripper_distance < 0.15) and (holding < 0.5)"
                            " and (since_holding > 2)")
    assert vg.target == {"object": "orange_brick", "effect": "push"}
    assert ("effectance", vid) in m.graph.edges
    assert any(getattr(op, "goal", None) == vg for op in res.writes)
    # while the effect is unpredicted, the virtual goal leads (effectance 1.0 > task 0.85)
    s = m.step(_obj_percept(3, 0.55, 0.05, 0.02)).state  # back at the brick
    assert s.selected_goal == vid and s.selected_drive == "effectance"
    # the same effect again, still unpredicted: the virtual goal covers it, no second one
    m.effectance.on_error(wm(3, 0.9))
    res = m.step(_obj_percept(4, 0.60, 0.0, 0.3))
    m.effectance.on_error(wm(4, 0.9))
    res = m.step(_obj_percept(5, 0.60, 0.0, 0.3))
    assert not [e for e in res.events if e.kind == "virtual_goal_created"]
    # the robot learns to push it: reached 3 times and the world model predicts the push ->
    # retired. The error that counts is the one of the reach tick itself (it arrives after
    # that percept), not the error of the step before (high here: the approach surprised it)
    tick, x = 6, 0.60
    retired = []
    for _ in range(4):
        m.effectance.on_error(wm(tick - 1, 0.9))
        x += 0.05
        res = m.step(_obj_percept(tick, x, 0.0, 0.3))  # moved: reached
        retired += [e for e in res.events if e.kind == "virtual_goal_retired"]
        m.effectance.on_error(wm(tick, 0.02))
        res = m.step(_obj_percept(tick + 1, x, 0.0, 0.02))  # the gripper back at the brick
        retired += [e for e in res.events if e.kind == "virtual_goal_retired"]
        tick += 2
    assert [e.goal_id for e in retired] == [vid]
    assert m.graph.goals[vid].goal.retired
    s = m.step(_obj_percept(tick, x, 0.0, 0.3)).state
    assert vid not in by_id(s)
    eff = next(d for d in s.drives if d.name == "effectance")
    assert eff.raw < 0.1  # mastered: the effectance drive is back near its floor


def test_an_unmastered_virtual_goal_keeps_the_bootstrap_effectance_drive_up():
    from services.motivation.store import load_memory_file
    from tests.motivation.helpers import REPO

    m = motivation(load_memory_file(REPO / "experiments/bootstrap/ltm.yaml"),
                   drives=REPO / "experiments/bootstrap/drives.yaml")
    m.step(_obj_percept(0, 0.50, 0.05, 0.02))
    m.step(_obj_percept(1, 0.55, 0.0, 0.3))
    m.effectance.on_error(wm(1, 0.9))
    m.step(_obj_percept(2, 0.55, 0.0, 0.3))
    assert m.effectance.active
    # no surprise any more (no world-model errors at all), but the goal was never reached
    for t in range(3, 23):
        s = m.step(_obj_percept(t, 0.55, 0.0, 0.3)).state
    eff = next(d for d in s.drives if d.name == "effectance")
    vid = next(iter(m.effectance.active))
    assert eff.raw > 0.9 and by_id(s)[vid].activation > 0.9


def test_a_tick_going_back_resets_the_step_state_and_replays_identically():
    from tests.motivation.helpers import percept

    m = motivation()
    frames = [percept(t, light=1.0 - 0.1 * t, bricks_on_table=float(t % 3)) for t in range(8)]
    first = [msgspec.to_builtins(m.step(p).state) for p in frames]
    edges = dict(m.graph.edges)
    second = [msgspec.to_builtins(m.step(p).state) for p in frames]
    assert m.graph.edges == edges  # nothing was learned in between
    assert first == second


def test_a_predicate_that_cannot_be_evaluated_counts_as_not_reached_and_is_reported():
    m = motivation()
    p = Percept(tick=0, stamp=0.0, scalars={k: v for k, v in dict(
        BASE, human_present=1.0, verifier_present=1.0, assembled_in_gripper=1.0, holding=1.0,
        gripper_free=0.0).items() if k != "gripper_towards_human"}, objects=[], humans=[])
    res = m.step(p)
    g = by_id(res.state)
    assert g["G6"].available and res.state.selected_goal == "G6"  # still pursued
    assert "G6" not in res.state.achieved
    assert "unknown name 'gripper_towards_human'" in res.state.reason
    assert any("gripper_towards_human" in e for e in res.errors)


def test_a_retired_point_is_not_made_a_virtual_goal_again_at_once():
    from services.motivation.effectance import Effectance, EffectanceConfig

    eff = Effectance(EffectanceConfig(retire_reaches=1, recreate_after=10))
    env = {"objects_moved": 0.05, "moved_gripper_distance": 0.02, "moved_class": "box",
           "focus_class": "box", "holding": 0.0, "since_holding": 1000.0}
    g = eff.detect(1, env, None, 0.9)
    assert g is not None
    assert eff.update(2, {g.id}, 0.01) == []  # the reach's own error has not arrived yet
    eff.on_error(wm(2, 0.01))
    assert [r.id for r in eff.update(3, set(), 0.5)] == [g.id]
    assert eff.detect(5, env, None, 0.9) is None
    again = eff.detect(14, env, None, 0.9)
    assert again is not None and again.id != g.id


def test_with_equal_weights_the_switch_beats_asking_because_it_is_more_specific():
    r = Runner(motivation(fig8_data(energy_g3_weight=None)))
    r.steps(2)
    s = r.step(light=0.2).state
    g = by_id(s)
    assert g["G3"].activation == g["G4"].activation
    assert s.selected_goal == "G4"
    s = r.step(button_present=0.0).state
    assert s.selected_goal == "G3"


def test_a_flickering_context_or_an_older_achievement_teaches_nothing():
    r = Runner(motivation())
    r.steps(3)
    # the arm hides the button for one step, just as G8 is reached
    out = r.steps(1, button_present=0.0, piece_in_gripper=1.0, holding=1.0, gripper_free=0.0)
    out += r.steps(2, button_present=1.0)
    assert not [e for res in out for e in res.events if e.kind == "edge_learned"]
    # blocked long enough, but G8 was reached before the button went away: no evidence
    out = r.steps(5, button_present=0.0) + r.steps(2, button_present=1.0)
    assert not [e for res in out for e in res.events if e.kind == "edge_learned"]


def test_drive_first_selection_keeps_the_strongest_drive_in_control():
    """selection: drive_first. With c_task > c_energy the task keeps control in the dark while
    its chain has an available goal (the Fig. 9 cases c, d, f); with the activation rule the
    energy goal G4 outranks the task's decayed sub-goal G8."""
    dark = {"light": 0.2}  # the energy drive at its limit, the switch still findable
    coeffs = {"task": 1.0, "energy": 0.95, "human": 0.85}
    first = Runner(motivation(selection="drive_first", coefficients=coeffs))
    first.steps(2)
    s = first.step(**dark).state
    assert s.selected_drive == "task" and s.selected_goal == "G8"
    assert "takes control" in s.reason
    by_act = Runner(motivation(coefficients=coeffs))
    by_act.steps(2)
    assert by_act.step(**dark).state.selected_goal == "G4"
    # a drive without an available goal passes control on (4.3.4): no usable brick -> energy
    s = first.step(bricks_on_table=0.0, brick_to_assemble=0.0, **dark).state
    assert s.selected_drive == "energy" and s.selected_goal == "G4"
    assert "stronger drives without an available goal: task" in s.reason


def test_selection_rule_is_validated():
    with pytest.raises(msgspec.ValidationError):
        motivation(selection="loudest")


def test_a_helper_arriving_while_the_robot_frees_its_gripper_teaches_nothing():
    """G8 blocked by a full gripper; the helper arrives (G3) on the step the robot puts
    the piece down: the robot's own body change explains the unlocking, no G8 -> G3."""
    for self_vars, learned in ((None, False), ([], True)):  # [] : the rule off
        kw = {} if self_vars is None else {"learning": {"self_vars": self_vars}}
        r = Runner(motivation(selection="drive_first", **kw))
        r.steps(2)
        # G8 blocked by the held piece; the robot is after the light switch (G4)
        r.steps(4, holding=1.0, gripper_free=0.0, piece_in_gripper=1.0, light=0.2)
        r.step(holding=0.0, gripper_free=1.0, piece_in_gripper=0.0, brick_to_assemble=0.0)
        res = r.step(human_present=1.0, helper_present=1.0, brick_to_assemble=1.0)
        assert any(e.kind == "goal_achieved" and e.goal_id == "G3" for e in res.events)
        assert (("G8", "G3") in r.m.graph.edges) == learned, self_vars
