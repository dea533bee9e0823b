"""The section 4.2 utility models, trained on the robot's own samples, rank states as Fig. 7 shows.

Samples come from the robot acting in the kinematic table world (tests/policies/kinworld.py):
random tool motions around an object, of random length (so random speeds), with the
close-gripper reflex. The effect of each step (the object was pushed; the gripper holds
it) closes the trace, and the utility model learns from the discounted traces only.
"""

from __future__ import annotations

import random

import numpy as np

from services.policies.kinematics import IKError
from services.policies.types import Action
from services.policies.utility import UtilityModel
from tests.policies.kinworld import TABLE_Z, KinWorld, Obj

D = np.linspace(0.0, 0.30, 16)
V = np.linspace(0.0, 0.20, 11)


def collect(kin, effect: str, steps: int, seed: int) -> UtilityModel:
    rng = random.Random(seed)
    um = UtilityModel(f"um_{effect}", "Gv", seed=seed, max_trace=8)
    cls_size = [0.04, 0.04, 0.04]
    w = KinWorld(kin, [Obj("green_brick", [0.68, -0.20], size=cls_size)])
    obs = w.observe()
    for k in range(steps):
        o = w.objects[0]
        mid = np.array([o.xy[0], o.xy[1], TABLE_Z + 0.02])
        r = rng.random()
        if r < 0.3:  # straight at the object (through it, or onto it from above)
            t = mid + np.array([rng.uniform(-0.01, 0.01), rng.uniform(-0.01, 0.01), rng.choice([0.0, 0.0, 0.06])])
        else:
            t = mid + np.array([rng.uniform(-0.2, 0.2), rng.uniform(-0.2, 0.2), rng.uniform(0.0, 0.15)])
        step = t - obs.tool
        n = float(np.linalg.norm(step))
        lim = rng.uniform(0.01, 0.25)
        if n > lim:
            t = obs.tool + step / n * lim
        try:
            q = kin.ik(t, seed=obs.q).q
        except IKError:
            continue
        before = list(o.xy)
        was_holding = obs.holding
        obs = w.advance(Action(arm=q))
        if obs.between_pads and not obs.holding:  # the close-gripper reflex
            obs = w.advance(Action(arm=obs.q, gripper="close"))
        moved = float(np.linalg.norm(np.array(o.xy) - before)) > 0.005 and not obs.holding
        got = obs.holding and not was_holding
        d = float(np.linalg.norm(np.array([o.xy[0], o.xy[1], TABLE_Z + 0.02]) - obs.tool))
        um.observe(d, obs.tool_speed, moved if effect == "push" else got)
        if obs.holding:  # drop it and go on (as the robot does while it learns to grasp)
            obs = w.advance(Action(arm=obs.q, gripper="open"))
        if k % 5 == 0:
            um.train(steps=10)
        if np.linalg.norm(np.array(o.xy) - [0.68, -0.20]) > 0.15:  # keep the object in reach
            o.xy = [0.68 + rng.uniform(-0.05, 0.05), -0.20 + rng.uniform(-0.05, 0.05)]
    for _ in range(300):
        um.train(steps=10)
    return um


def test_push_model_ranks_like_fig7_left(kin):
    um = collect(kin, "push", 700, seed=1)
    assert um.reached >= 10
    U = um.value(D[:, None], V[None, :])
    i, j = np.unravel_index(int(np.argmax(U)), U.shape)
    assert D[i] <= 0.04, f"max at d={D[i]}"
    assert V[j] >= 0.04, f"max at v={V[j]}: the push needs speed"
    assert U[0, j] > U[0, 0] + 0.1  # at the object, standing still is not a push
    assert U[0, j] > U[-1, j] + 0.2  # far from the object there is no push
    assert np.all(np.diff(U[:, j]) <= 0.02)  # falls with distance at that speed


def test_grasp_model_ranks_like_fig7_right(kin):
    um = collect(kin, "grasp", 700, seed=2)
    assert um.reached >= 10
    U = um.value(D[:, None], V[None, :])
    i, j = np.unravel_index(int(np.argmax(U)), U.shape)
    assert D[i] <= 0.04 and V[j] <= 0.06, f"max at d={D[i]}, v={V[j]}"
    near = U[:3, :].mean(axis=0)
    assert near[0] > near[-1] + 0.1  # at the object: the slower the better
    slow = U[:, :3].mean(axis=1)
    assert slow[0] > slow[-1] + 0.2  # slow: the closer the better
    assert np.mean(np.diff(slow) <= 0.02) > 0.9


def test_model_roundtrip_through_ltm_message(kin):
    um = UtilityModel("um_x", "G2")
    um.add_sample(0.0, 0.1, 1.0)
    um.add_sample(0.3, 0.1, 0.0)
    um.train(50)
    m = um.to_model(policy="um_x")
    assert m.kind == "utility" and m.architecture["hidden"] == [5, 5] and m.weights and m.curve
    back = UtilityModel.from_model(m)
    assert np.allclose(back.value([0.0, 0.3], [0.1, 0.1]), um.value([0.0, 0.3], [0.1, 0.1]))
