"""The utility-model learner on the kinematic table world: it keeps the arm and the objects
in the workspace and opens the fingers for anything but a push."""

from __future__ import annotations

import numpy as np

from motive.messages.ltm import Goal
from services.policies.executive import ExecutiveConfig
from services.policies.exploration import pushes_outward
from services.policies.learner import UtilityLearner
from services.policies.types import Action
from tests.policies.kinworld import TABLE_Z, KinWorld, Obj


def _goal(effect: str) -> Goal:
    return Goal(id="V1", name=f"virtual_{effect}_V1", predicate="holding > 0.5", origin="virtual",
                target={"object": "green_brick", "effect": effect})


def test_targets_stay_in_the_workspace_and_pushes_go_towards_its_middle(kin):
    cfg = ExecutiveConfig()
    lr = UtilityLearner(kin, "V1", _goal("push"), cfg, seed=3)
    w = KinWorld(kin, [Obj("green_brick", [0.80, -0.05])])  # near the far corner
    obs = w.observe()
    centre = (0.5 * sum(cfg.explore.x_range), 0.5 * sum(cfg.explore.y_range))
    for _ in range(40):
        res = lr.step(obs, False, None)
        t = res.action.tool_target
        assert t is not None
        if res.reason in ("no reachable candidate", "closing the fingers for a push"):
            # back to the ready pose, or still while the fingers close (by design)
            assert np.allclose(t, kin.ready_pos if res.reason.startswith("no") else obs.tool)
            obs = w.advance(res.action)
            continue
        assert cfg.explore.x_range[0] - 0.1 - 1e-9 <= t[0] <= cfg.explore.x_range[1] + 0.1 + 1e-9
        assert cfg.explore.y_range[0] - 0.1 - 1e-9 <= t[1] <= cfg.explore.y_range[1] + 0.1 + 1e-9
        assert t[2] <= TABLE_Z + 0.2 + 1e-9
        if res.phase == "learn":
            assert not pushes_outward(obs, t, centre)
            # a push is made with closed fingers (open only to let go of what is between them)
            assert res.action.gripper in ("close", None) or obs.between_pads
        obs = w.advance(res.action)
    x, y = w.objects[0].xy
    assert np.hypot(x - centre[0], y - centre[1]) <= np.hypot(0.80 - centre[0], -0.05 - centre[1]) + 0.02


def test_a_grasp_learner_opens_fingers_left_closed(kin):
    lr = UtilityLearner(kin, "V1", _goal("grasp"), ExecutiveConfig(), seed=1)
    w = KinWorld(kin, [Obj("green_brick", [0.70, -0.20])])
    w.opening = 0.0  # closed by a push learner before
    obs = w.observe()
    assert not obs.gripper_open
    res = lr.step(obs, False, None)
    assert res.action.gripper == "open"


def _stall(kin, still_ticks: int) -> list[float]:
    """Tool speeds of a grasp learner whose model rates standing still above every move."""
    lr = UtilityLearner(kin, "V1", _goal("grasp"), ExecutiveConfig(), seed=2)
    lr.still_ticks = still_ticks
    for _ in range(200):  # slow is good, anything moving is not: a model that says "stay"
        lr.um.add_sample(0.05, 0.0, 1.0)
        lr.um.add_sample(0.05, 0.10, 0.0)
        lr.um.add_sample(0.02, 0.05, 0.0)
    lr.um.train(steps=400)
    assert lr.um.value(0.05, 0.0)[0] > lr.um.value(0.02, 0.05)[0] + 0.3
    lr.um.train = lambda steps=20, batch=32: 0.0  # keep that model while it acts
    lr.um._rng.random = lambda: 1.0  # no random exploration: the model decides
    w = KinWorld(kin, [Obj("green_brick", [0.70, -0.20])])
    # the tool 4 cm beside and 5 cm above the brick's top: points over the brick are near it
    w.q = kin.ik((0.70, -0.16, TABLE_Z + 0.05 + 0.05), seed=w.q).q
    w.tool = kin.fk(w.q)[0]
    w.prev_tool = w.tool.copy()
    obs = w.observe()
    speeds = []
    for _ in range(24):
        res = lr.step(obs, False, None)
        obs = w.advance(res.action)
        speeds.append(obs.tool_speed)
    return speeds


def test_a_learner_that_stands_still_moves_on(kin):
    """Standing still reaches nothing: when the tool moved less than unstick_step in
    still_ticks ticks, the best-rated move of at least unstick_step is taken (measured
    before: 60 ticks creeping in place 4 cm from the brick)."""
    stuck = _stall(kin, still_ticks=10**6)
    assert max(stuck[6:]) < 0.03, stuck  # the model alone keeps the arm creeping in place
    moving = _stall(kin, still_ticks=4)
    assert sum(v >= 0.03 for v in moving[6:]) >= 2, moving


def _hidden(obs, pixels: int = 0):
    """The observation with the goal's object only remembered by perception (``pixels`` 0:
    the arm hides it from the ceiling camera; its last seen position is kept)."""
    import msgspec

    objs = [msgspec.structs.replace(o, pixels=pixels) for o in obs.percept.objects]
    obs.percept = msgspec.structs.replace(obs.percept, objects=objs)
    return obs


def test_no_sample_of_a_hidden_object_nor_right_after_letting_go(kin):
    """A sample's distance is to where the object is seen: one remembered for more than
    ``trust_hidden`` ticks (hidden by the arm, which may have moved it) is no sample, nor are
    the ticks right after the gripper let go of what it held (the effect's end); a reach is a
    sample whatever is seen."""
    lr = UtilityLearner(kin, "V1", _goal("grasp"), ExecutiveConfig(), seed=1)
    w = KinWorld(kin, [Obj("green_brick", [0.70, -0.20])])
    lr.watch(w.observe(), False)
    assert len(lr.um.trace) == 1
    for k in range(lr.trust_hidden):  # just hidden: where it was seen a moment ago
        lr.watch(_hidden(w.advance(Action(arm=w.q.copy()))), False)
        assert len(lr.um.trace) == 2 + k
    n = len(lr.um.trace)
    lr.watch(_hidden(w.advance(Action(arm=w.q.copy()))), False)
    assert len(lr.um.trace) == n  # hidden longer: no sample
    lr.watch(_hidden(w.advance(Action(arm=w.q.copy()))), True)
    assert len(lr.um.trace) == 0 and lr.um.reached == 1  # a reach closes the trace, hidden or not
    assert [t for _, t in lr.um.samples][-2:] == [0.7, 1.0]
    lr.watch(w.advance(Action(arm=w.q.copy())), False)  # seen again
    assert len(lr.um.trace) == 1
    w.held = w.objects[0]  # holding (the reflex caught it): no sample while held
    lr.watch(w.advance(Action(arm=w.q.copy())), False)
    w.held = None
    for _ in range(lr.after_holding):  # let go: the piece between the open pads, the arm still
        lr.watch(w.advance(Action(arm=w.q.copy())), False)
    assert len(lr.um.trace) == 1
    lr.watch(w.advance(Action(arm=w.q.copy())), False)
    assert len(lr.um.trace) == 2


def test_a_learner_explores_at_random_until_its_first_reach(kin):
    """Before the first reach every target of the model is 0: its argmax is noise, so every
    candidate is random; then the rate falls with the reaches. A model loaded from LTM (a
    skill learned before) is followed from the start."""
    from services.policies.utility import UtilityModel

    lr = UtilityLearner(kin, "V1", _goal("grasp"), ExecutiveConfig(), seed=1)
    for _ in range(30):
        lr.um.observe(0.10, 0.05, False)
    assert lr.um.samples and lr.exploration_rate() == 1.0
    lr.um.observe(0.0, 0.0, True)
    assert lr.exploration_rate() == 0.25
    loaded = UtilityLearner(kin, "V1", _goal("grasp"), ExecutiveConfig(), seed=1)
    loaded.um = UtilityModel.from_model(lr.um.to_model())
    assert loaded.um.reached == 0 and loaded.exploration_rate() == 0.5


def test_a_push_learner_lifts_clear_of_the_object_before_closing_its_fingers(kin):
    """Fingers that close over an object's footprint catch it (measured: bootstrap seed 3, a
    brick caught and put down 50 times in 100 ticks). With open fingers over the brick, the
    push learner first lifts above its top, then closes them there."""
    lr = UtilityLearner(kin, "V1", _goal("push"), ExecutiveConfig(), seed=1)
    brick = Obj("green_brick", [0.70, -0.20])
    w = KinWorld(kin, [brick])
    # the tool 4 cm beside the brick's middle, 1 cm below its top (not between the pads)
    w.q = kin.ik((0.70, -0.16, brick.top - 0.01), seed=w.q).q
    w.tool = kin.fk(w.q)[0]
    w.prev_tool = w.tool.copy()
    obs = w.observe()
    assert obs.gripper_open and not obs.between_pads
    res = lr.step(obs, False, None)
    assert res.reason.startswith("lifting clear") and res.action.gripper is None
    assert res.action.tool_target[2] >= brick.top + lr.clear_above - 1e-9
    for _ in range(10):
        obs = w.advance(res.action)
        if obs.tool[2] >= brick.top + lr.clear_above:
            break
        res = lr.step(obs, False, None)
    res = lr.step(obs, False, None)
    assert res.reason == "closing the fingers for a push" and res.action.gripper == "close"
    w.advance(res.action)
    assert w.held is None  # nothing caught


def test_a_goal_naming_no_object_takes_another_when_its_object_is_lost(kin):
    """A push goal ("an object moved") starts with the object whose move made it; one not
    perceived for ``lost_ticks`` ticks (measured: a brick swept under the arm's ready pose,
    unseen for the goal's last 50-106 ticks) gives way to the one in focus then. A goal whose
    predicate names its object (a grasp of the green brick) keeps it."""
    goal = Goal(id="V1", name="virtual_push_V1", predicate="objects_moved > 0.02", origin="virtual",
                target={"object": "green_brick", "effect": "push"})
    lr = UtilityLearner(kin, "V1", goal, ExecutiveConfig(), seed=1)
    grasp = Goal(id="V2", name="virtual_grasp_V2", predicate="(delta(holding) > 0.5) and (near_class == 'green_brick')",
                 origin="virtual", target={"object": "green_brick", "effect": "grasp"})
    named = UtilityLearner(kin, "V2", grasp, ExecutiveConfig(), seed=1)
    w = KinWorld(kin, [Obj("green_brick", [0.70, -0.20]), Obj("box", [0.60, -0.05])])
    obs = w.observe()
    assert lr._object(obs).cls == "green_brick" and named._object(obs).cls == "green_brick"
    lost = w.objects.pop(0)
    for _ in range(lr.lost_ticks):
        obs = w.advance(Action(arm=w.q.copy()))
        assert lr._object(obs) is None and named._object(obs) is None
    obs = w.advance(Action(arm=w.q.copy()))
    assert lr._object(obs).cls == "box" and lr.cls == "box"
    assert named._object(obs) is None
    w.objects.insert(0, lost)

