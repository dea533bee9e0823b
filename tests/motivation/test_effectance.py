"""Effectance: a virtual goal is retired only when the world model predicted its reaches."""

from __future__ import annotations

from motive.messages import PerceivedObject, Percept, WorldModelError
from services.motivation.effectance import Effectance, EffectanceConfig, ObjectMotion

PUSH = {"objects_moved": 0.05, "moved_gripper_distance": 0.02, "moved_class": "orange_brick",
        "focus_class": "box", "near_class": "orange_brick", "holding": 0.0, "since_holding": 1000.0}


def wm(tick: int, e: float) -> WorldModelError:
    return WorldModelError(tick=tick, model_id="wm", error=e, variables=[], predicted=[], actual=[])


def reach_often(eff: Effectance, gid: str, reach_error: float, other_error: float) -> list[str]:
    """Reach every other tick; the reach ticks' own errors are ``reach_error``."""
    retired = []
    for t in range(2, 30):
        eff.on_error(wm(t - 1, reach_error if (t - 1) % 2 == 0 else other_error))
        retired += [g.id for g in eff.update(t, {gid} if t % 2 == 0 else set(), 0.0)]
    return retired


def test_reaches_the_world_model_did_not_predict_keep_the_goal():
    eff = Effectance(EffectanceConfig(retire_reaches=5))
    g = eff.detect(1, PUSH, None, 0.9)
    assert g is not None and g.predicate == ("(objects_moved > 0.02) and (moved_gripper_distance < 0.15) and (holding < 0.5)"
                                  " and (since_holding > 2)")
    # reached 14 times, but each push surprised the world model (the steps between did not)
    assert reach_often(eff, g.id, reach_error=0.8, other_error=0.0) == []
    assert g.id in eff.active and eff.virtual_error() > 0.5


def test_reaches_the_world_model_predicted_retire_the_goal():
    eff = Effectance(EffectanceConfig(retire_reaches=5))
    g = eff.detect(1, PUSH, None, 0.9)
    # the steps between reaches surprised it (they do not count), the pushes did not
    assert reach_often(eff, g.id, reach_error=0.05, other_error=0.9) == [g.id]
    assert not eff.active


def test_a_reach_whose_error_never_arrives_takes_the_error_current_at_the_reach():
    eff = Effectance(EffectanceConfig(retire_reaches=1, stale_ticks=2))
    g = eff.detect(1, PUSH, None, 0.9)
    assert eff.update(5, {g.id}, 0.05) == []
    assert eff.update(6, set(), 0.9) == []
    assert [r.id for r in eff.update(7, set(), 0.9)] == [g.id]


def test_the_grasp_goal_names_the_object_caught_not_the_focus():
    eff = Effectance(EffectanceConfig())
    env = dict(PUSH, objects_moved=0.0, holding=1.0, near_class="green_brick", focus_class="box")
    g = eff.detect(3, env, dict(env, holding=0.0), 0.9)
    assert g is not None and g.name.startswith("virtual_grasp")
    assert "near_class == 'green_brick'" in g.predicate and g.target["object"] == "green_brick"


def test_object_motion_reports_the_class_nearest_to_the_gripper():
    def obj(tid, cls, x, d):
        return PerceivedObject(track_id=tid, cls=cls, position=[x, 0.0, -0.16], size=[0.04, 0.04, 0.04],
                               distance={"right": d}, angle={"right": 0.0}, pixels=100)

    om = ObjectMotion("right")
    p = Percept(tick=0, stamp=0.0, scalars={}, objects=[obj(1, "green_brick", 0.6, 0.30),
                                                        obj(2, "box", 0.7, 0.05),
                                                        obj(3, "storage_area", 0.7, 0.01)], humans=[])
    out = om.step(p)
    assert out["near_class"] == "box"  # areas are places, not objects
    out = om.step(Percept(tick=1, stamp=1.0, scalars={}, objects=[], humans=[]))
    assert out["near_class"] == ""


def test_a_goal_never_reached_again_is_abandoned_not_mastered():
    eff = Effectance(EffectanceConfig(abandon_after=20))
    g = eff.detect(1, PUSH, None, 0.9)
    assert eff.update(10, {g.id}, 0.9) == []  # reached once (not predicted)
    for t in range(11, 31):
        assert eff.update(t, set(), 0.0) == []
    out = eff.update(31, set(), 0.0)
    assert [r.id for r in out] == [g.id] and out[0].retired and not Effectance.mastered(out[0])
    assert not eff.active
    assert eff.detect(40, PUSH, None, 0.9) is None  # not made again at once


def test_an_abandoned_goal_is_made_again_sooner_than_a_mastered_one():
    """recreate_abandoned_after: an effect the robot could not reproduce (its object out of
    reach) becomes a new goal when it happens again unpredicted; a mastered one waits."""
    eff = Effectance(EffectanceConfig(abandon_after=20, recreate_after=100, recreate_abandoned_after=10))
    g = eff.detect(1, PUSH, None, 0.9)
    for t in range(2, 23):
        eff.update(t, set(), 0.0)
    assert not eff.active  # abandoned at 22
    assert eff.detect(30, PUSH, None, 0.9) is None  # 8 steps later: not yet
    g2 = eff.detect(33, PUSH, None, 0.9)
    assert g2 is not None and g2.id != g.id
    # mastered: retired on predicted reaches, then not made again for recreate_after steps
    assert reach_often(eff, g2.id, reach_error=0.05, other_error=0.9) == [g2.id]
    assert eff.detect(60, PUSH, None, 0.9) is None
    assert eff.detect(140, PUSH, None, 0.9) is not None


def test_an_object_the_gripper_just_let_go_of_is_not_a_push():
    """A piece the gripper lets go of drops by centimetres with the arm still, and its blob
    shifts as the arm uncovers it: the robot's own gripper did that, not a push."""
    def obj(x):
        return PerceivedObject(track_id=1, cls="green_brick", position=[x, 0.0, -0.16], size=[0.04, 0.04, 0.04],
                               distance={"right": 0.03}, angle={"right": 0.0}, pixels=100)

    def percept(t, x, holding=0.0, between=0.0):
        return Percept(tick=t, stamp=float(t), scalars={"holding": holding, "object_between_pads": between},
                       objects=[obj(x)], humans=[])

    om = ObjectMotion("right")
    assert om.step(percept(0, 0.60))["since_holding"] == 1000.0  # never held anything
    # held at 1, let go at 2: the piece lands 3 cm away (percepts 2 and 3), the arm uncovers it (4)
    seen = [om.step(p) for p in (percept(1, 0.60, holding=1.0, between=1.0), percept(2, 0.63, between=1.0),
                                 percept(3, 0.66), percept(4, 0.69), percept(5, 0.72, between=1.0))]
    assert [s["since_holding"] for s in seen] == [0.0, 1.0, 2.0, 3.0, 4.0]
    eff = Effectance(EffectanceConfig())
    goals = [eff.detect(t, {**PUSH, **s}, None, 0.9) for t, s in enumerate(seen[:3], start=1)]
    assert goals == [None] * 3, goals
    # three percepts after the gripper held something, a move near it is a push (also one that
    # drags an object between the open pads: the arm moved it)
    g = eff.detect(4, {**PUSH, **seen[3]}, None, 0.9)
    assert g is not None and g.name.startswith("virtual_push")


def test_an_unmastered_goal_keeps_its_minimum_interest_until_retired_or_dropped():
    """min_interest: the effectance drive stays up while the robot does not reach the goal
    consistently, also once the world model predicts the effect at the reaches."""
    eff = Effectance(EffectanceConfig(min_interest=0.45, retire_reaches=5, retire_window=50, abandon_after=40))
    g = eff.detect(1, PUSH, None, 0.35)
    assert eff.virtual_error() == 0.45  # made with a small surprise: still the floor
    for t in range(2, 40):
        eff.on_error(wm(t, 0.02))  # predicted reaches, but only two of them
        eff.update(t, {g.id} if t in (10, 20) else set(), 0.02)
    assert g.id in eff.active and abs(eff.virtual_error() - 0.45) < 1e-9
    no_floor = Effectance(EffectanceConfig(retire_reaches=5, retire_window=50, abandon_after=40))
    g2 = no_floor.detect(1, PUSH, None, 0.35)
    for t in range(2, 40):
        no_floor.on_error(wm(t, 0.02))
        no_floor.update(t, {g2.id} if t in (10, 20) else set(), 0.02)
    assert no_floor.virtual_error() < 0.25  # it faded: the drive would lose to novelty
    # dropped when never reached again: the floor ends with the goal
    for t in range(40, 70):
        eff.update(t, set(), 0.0)
    assert not eff.active and eff.virtual_error() == 0.0


def test_a_goal_that_waited_for_another_gets_its_turn_before_it_is_dropped():
    """Virtual goals share the effectance drive: when one is retired, the clock of a goal
    that waited meanwhile starts again, so it is not dropped before it was practised."""
    eff = Effectance(EffectanceConfig(abandon_after=30, retire_reaches=3, retire_window=50))
    push = eff.detect(1, PUSH, None, 0.9)
    grasp_env = dict(PUSH, objects_moved=0.0, holding=1.0, near_class="green_brick")
    grasp = eff.detect(5, grasp_env, dict(grasp_env, holding=0.0), 0.9)
    assert push is not None and grasp is not None
    dropped = []
    for t in range(6, 80):  # the push is practised and mastered at 25; the grasp waited
        eff.on_error(wm(t, 0.02))
        out = eff.update(t, {push.id} if t in (15, 20, 25) else set(), 0.02)
        dropped += [(t, g.id, Effectance.mastered(g)) for g in out]
    # the push retired at its third reach (25); the grasp is dropped 30 steps after that, not
    # 30 after it was made (36, before this rule)
    assert dropped == [(25, push.id, True), (56, grasp.id, False)], dropped


def test_an_object_the_arm_hid_while_pushing_it_has_moved_when_seen_again():
    """Pushed, a small brick goes under the arm and comes back in view 1-3 percepts later
    elsewhere: compared with its last sighting, it moved (bootstrap seed 9, session 9: 3 of 7
    pushes of the orange brick were missed, and the push goal was dropped). Gone longer than
    ``recall`` percepts, or while the gripper held something, it is not matched."""
    def obj(tid, x, d=0.04):
        return PerceivedObject(track_id=tid, cls="orange_brick", position=[x, 0.0, -0.17], size=[0.02, 0.02, 0.02],
                               distance={"right": d}, angle={"right": 0.0}, pixels=100)

    def percept(t, objs, holding=0.0):
        return Percept(tick=t, stamp=float(t), scalars={"holding": holding}, objects=objs, humans=[])

    om = ObjectMotion("right", recall=8)
    om.step(percept(0, [obj(4, 0.70, d=0.05)]))
    assert om.step(percept(1, []))["objects_moved"] == 0.0  # hidden
    assert om.step(percept(2, []))["objects_moved"] == 0.0
    out = om.step(percept(3, [obj(4, 0.75, d=0.20)]))  # back in view, 5 cm on
    assert abs(out["objects_moved"] - 0.05) < 1e-9 and out["moved_class"] == "orange_brick"
    assert out["moved_gripper_distance"] == 0.05  # the gripper's distance at its last sighting
    # a new track id of the same class is the same brick seen again
    om.step(percept(4, []))
    assert abs(om.step(percept(5, [obj(9, 0.78)]))["objects_moved"] - 0.03) < 1e-9
    # gone longer than recall: a brick that comes later is not that one moved
    om.step(percept(6, []))
    for t in range(7, 16):
        om.step(percept(t, []))
    assert om.step(percept(16, [obj(9, 0.60)]))["objects_moved"] == 0.0
    # while the gripper holds something, what vanishes is not remembered
    om.step(percept(17, [obj(9, 0.60)]))
    om.step(percept(18, [], holding=1.0))
    om.step(percept(19, []))
    assert om.step(percept(20, [obj(9, 0.66)]))["objects_moved"] == 0.0
