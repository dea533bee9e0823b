"""The utility-model learner on the kinematic table world: it keeps the arm and the objects
in the workspace and opens the fingers for anything but a push."""

from __future__ import annotations

import numpy as np

from motive.messages.ltm import Goal
from services.policies.executive import ExecutiveConfig
from services.policies.exploration import pushes_outward
from services.policies.learner import UtilityLearner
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
