"""The executive's tick on the kinematic table world: exploration, reflex, world model, failures."""

from __future__ import annotations

import numpy as np

from services.policies.executive import Executive, ExecutiveConfig
from services.policies.exploration import ExploreConfig, local_novelty
from services.policies.types import Action, Observation
from tests.policies.kinworld import KinWorld, Obj


def run(ex, w, goal, n):
    outs = []
    obs = w.observe()
    for _ in range(n):
        out = ex.step(obs, goal)
        assert out.action.arm is not None and len(out.action.arm) == 7  # a command every tick
        outs.append(out)
        obs = w.advance(out.action)
    return outs


def test_exploration_is_novelty_driven_and_recorded(kin):
    calls = []

    def novelty(names, rows):
        calls.append((names, rows))
        return None  # the motivation service did not answer: local buffer

    cfg = ExecutiveConfig(exploration_goals=["G1"], explore=ExploreConfig(seed=3))
    ex = Executive(cfg, kin, None, novelty)
    w = KinWorld(kin, [Obj("orange_brick", [0.70, -0.10], size=[0.02, 0.02, 0.02])])
    outs = run(ex, w, "G1", 30)
    assert all(o.statuses[-1].policy == "explore" and o.statuses[-1].result == "running" for o in outs)
    assert calls and calls[0][0] == cfg.explore.variables and len(calls[0][1]) == cfg.explore.candidates
    assert len(ex.explorer.trajectory) == 30 and ex.explorer.trajectory[-1]["source"] in ("local", "motivation")
    tools = np.array([t["target"] for t in ex.explorer.trajectory])
    assert np.ptp(tools[:, 0]) > 0.15 and np.ptp(tools[:, 1]) > 0.2  # it covers the table


def test_exploration_uses_the_motivation_scores(kin):
    def novelty(names, rows):  # prefer the candidate farthest from the object in focus
        return [r[names.index("focus_distance")] for r in rows]

    cfg = ExecutiveConfig(exploration_goals=["G1"], explore=ExploreConfig(seed=1))
    ex = Executive(cfg, kin, None, novelty)
    w = KinWorld(kin, [Obj("green_brick", [0.70, -0.20])])
    run(ex, w, "G1", 5)
    assert all(t["source"] == "motivation" for t in ex.explorer.trajectory)
    assert np.mean([t["predicted"]["focus_distance"] for t in ex.explorer.trajectory]) > 0.15


def test_local_novelty_prefers_unvisited_states():
    buf = [np.zeros(3) for _ in range(5)]
    nov = local_novelty(buf, np.array([[0.0, 0, 0], [0.1, 0, 0], [0.5, 0, 0]]), 0.5)
    assert nov[2] == 1.0 and nov[0] < nov[1] < nov[2]


def test_reflex_closes_on_object_between_pads_and_world_model_is_surprised(kin):
    cfg = ExecutiveConfig(exploration_goals=["G1"])
    ex = Executive(cfg, kin, None, None)
    w = KinWorld(kin, [Obj("green_brick", [0.70, -0.20])])
    obs = w.observe()
    # put the tool right over the brick, between the pads
    q = kin.ik((0.70, -0.20, -0.16), seed=obs.q).q
    obs = w.advance(ex.step(obs, "").action)
    w.q, w.tool = q, kin.fk(q)[0]
    w.objects[0].captured = True  # placed there from above
    obs = w.observe()
    assert obs.between_pads
    out = ex.step(obs, "G1")
    assert out.action.gripper == "close"
    obs = w.advance(out.action)
    assert obs.holding
    out = ex.step(obs, "G1")  # holding appeared although the model predicted nothing: an effect
    assert out.world_model is not None and out.world_model.error >= 0.9  # normalized: 1 = all unpredicted
    assert "holding" in out.world_model.variables


def test_unknown_goal_without_ltm_goes_safe_and_never_raises(kin):
    ex = Executive(ExecutiveConfig(), kin, None, None)
    w = KinWorld(kin, [])
    out = ex.step(w.observe(), "G42")
    st = out.statuses[-1]
    assert st.result == "failure" and "G42 unknown in LTM" in st.reason
    assert np.allclose(out.action.arm, kin.ready)
    # a tick with nothing at all (no percept, no gripper) is still answered
    empty = Observation(tick=5, percept=None, q=kin.ready.copy(), tool=kin.ready_pos.copy(), tool_speed=0.0)
    out = ex.step(empty, "")
    assert out.action.arm is not None and out.statuses[-1].result == "idle"


def test_world_model_learning_after_the_ack_gives_the_same_errors(kin):
    """The service runs the world model's SGD step after acknowledging a tick
    (Executive.learn_pending); a step that finds it pending runs it first. Either way the
    errors published are the same, tick for tick, and the weights wait for learn_pending."""
    import torch

    def run(after_ack: bool) -> list[float]:
        torch.manual_seed(0)
        ex = Executive(ExecutiveConfig(exploration_goals=["G1"]), kin, None, None)
        w = KinWorld(kin, [Obj("green_brick", [0.70, -0.20])])
        obs, errors, changed = w.observe(), [], 0
        for _ in range(8):
            before = [p.detach().clone() for p in ex.world_model.net.parameters()]
            out = ex.step(obs, "G1")
            if out.world_model is not None:
                errors.append(out.world_model.error)
            if after_ack:
                stepped = list(ex.world_model.net.parameters())
                assert all(torch.equal(b, a) for b, a in zip(before, stepped, strict=True))
                ex.learn_pending()
                assert ex._pending_learn is None
                learned = list(ex.world_model.net.parameters())
                changed += any(not torch.equal(b, a) for b, a in zip(before, learned, strict=True))
            obs = w.advance(out.action)
        assert changed or not after_ack  # the step itself left the weights alone; learning did not
        return errors

    deferred, inline = run(True), run(False)
    assert len(deferred) == 7 and deferred == inline


def test_the_reflex_lets_go_of_a_piece_wedged_between_closed_fingers(kin):
    """Closed fingers brought down onto a brick can wedge it between them: not held (no
    pinch), yet carried along. The reflex opens them (arm still), and then closes onto it.
    Bootstrap seed 6 (session 9): a green brick wedged so was carried 23 ticks and dropped
    out of exploration's way; no grasp in the 600 ticks after."""
    import msgspec

    cfg = ExecutiveConfig(exploration_goals=["G1"])
    ex = Executive(cfg, kin, None, None)
    w = KinWorld(kin, [Obj("green_brick", [0.70, -0.20], size=[0.04, 0.04, 0.04])])
    obs = w.observe()
    ex.step(obs, "G1")
    ex.gripper_cmd = "close"  # a push learner closed the fingers
    q = kin.ik((0.70, -0.20, -0.16), seed=obs.q).q
    w.q, w.tool, w.opening = q, kin.fk(q)[0], 0.3  # spread by the brick between them
    obs = w.observe()
    obs.range = msgspec.structs.replace(obs.range, object_between_pads=True)
    assert obs.between_pads and not obs.gripper_open and not obs.holding
    out = ex.step(obs, "G1")
    assert out.action.gripper == "open" and np.allclose(out.action.arm, obs.q)
    # nothing between them: closed fingers stay closed
    ex.gripper_cmd = "close"
    obs.range = msgspec.structs.replace(obs.range, object_between_pads=False)
    assert ex.step(obs, "G1").action.gripper is None


def test_to_the_ready_pose_from_low_goes_straight_up_first(kin):
    """From low beside a brick the ready pose's joint motion swept it 3-24 cm (bootstrap seed
    5, session 9); the way to the ready pose starts straight up."""
    from services.policies.skills.base import Skill, SkillConfig
    from tests.policies.kinworld import TABLE_Z

    w = KinWorld(kin, [Obj("green_brick", [0.70, -0.20], size=[0.04, 0.04, 0.04])])
    obs = w.observe()
    low = np.array([0.70, -0.16, TABLE_Z + 0.015])
    q = kin.ik(low, seed=obs.q).q
    obs = w.advance(Action(arm=q))
    mover = Skill(kin, SkillConfig(), {})
    act = mover.to_ready(obs, TABLE_Z)
    assert act.tool_target is not None and np.allclose(act.tool_target[:2], obs.tool[:2], atol=1e-6)
    assert act.tool_target[2] > obs.tool[2] + 0.03
    for _ in range(5):
        act = mover.to_ready(obs, TABLE_Z)
        obs = w.advance(act)
    assert np.allclose(w.objects[0].xy, [0.70, -0.20])  # nothing swept
    assert np.allclose(obs.q, kin.ready, atol=0.05)  # and then the ready pose
