"""context_grace: the goal being pursued survives a one-step flicker of its context (the
arm hiding the basket from the ceiling camera), not a lasting change."""

from tests.motivation.helpers import Runner, motivation

HELD = {"holding": 1.0, "gripper_free": 0.0, "assembled_in_gripper": 1.0, "piece_in_gripper": 0.0}


def run(grace: int):
    r = Runner(motivation(context_grace=grace, selection="drive_first"))
    r.steps(2)
    s = r.step(human_present=1.0, collector_present=1.0, basket_present=1.0, **HELD).state
    assert s.selected_goal == "G5"
    flick = r.step(basket_present=0.0).state  # the arm hides the basket for one step
    back = r.step(basket_present=1.0).state
    r.step(basket_present=0.0)
    gone = [r.step().state for _ in range(3)]  # the basket is really gone
    return flick, back, gone


def test_a_one_step_flicker_keeps_the_goal():
    flick, back, gone = run(2)
    assert flick.selected_goal == "G5" and "kept while its context is false" in flick.reason
    assert back.selected_goal == "G5"
    assert [s.selected_goal for s in gone][-1] != "G5"  # after the grace: another goal


def test_without_grace_the_goal_flips_at_once():
    flick, back, _ = run(0)
    assert flick.selected_goal != "G5" and back.selected_goal == "G5"
