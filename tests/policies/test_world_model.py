"""The world model of effectance: a normalized error, ~1 for a surprise, ~0 once predicted."""

from __future__ import annotations

import random

import numpy as np

from services.policies.world_model import WorldModel, action_vector


def _state(wm: WorldModel, holding: float, between: float, green=(0.70, -0.20)) -> tuple[np.ndarray, np.ndarray]:
    s = np.zeros(len(wm.variables))
    m = np.zeros(len(wm.variables), dtype=bool)
    s[0], s[1] = holding, between
    m[:2] = True
    i = wm.variables.index("green_brick_x")
    s[i:i + 2] = green
    m[i:i + 2] = True
    return s, m


def test_a_rare_grasp_becomes_predicted_and_the_error_falls_from_1_to_near_0():
    wm = WorldModel(seed=1)
    rng = random.Random(1)
    tool = np.array([0.70, -0.20, -0.16])
    s0, m0 = _state(wm, 0.0, 1.0)
    s1, m1 = _state(wm, 1.0, 1.0)
    close = action_vector(tool, tool, True)
    first = wm.error(wm.predict(tool, s0, m0, close), s1, m0 & m1)
    assert first >= 0.99  # the holding sensor turned on and nothing predicted it
    open_ = action_vector(tool, tool, False)
    for k in range(300):  # one grasp in 15 steps; the rest: moves with no effect
        if k % 15 == 0:
            wm.learn(tool, s0, m0, close, s1, m1)
        elif k % 15 == 7:  # between the pads without closing: nothing happens
            wm.learn(tool, s0, m0, open_, s0, m0)
        else:
            t = np.array([rng.uniform(0.5, 0.85), rng.uniform(-0.5, 0.1), rng.uniform(-0.15, 0.0)])
            a = action_vector(t, t + np.array([rng.uniform(-0.1, 0.1) for _ in range(3)]), False)
            s, m = _state(wm, 0.0, 0.0)
            wm.learn(t, s, m, a, s, m)
    after = wm.error(wm.predict(tool, s0, m0, close), s1, m0 & m1)
    assert after < 0.3, after  # predicted: no longer an effect (EffectanceConfig.effect_error)
    # and it did not learn to expect a grasp without the close command
    still = wm.error(wm.predict(tool, s0, m0, open_), s0, m0)
    assert still < 0.3, still


def test_the_error_scale_of_a_position_is_the_size_of_its_real_changes():
    wm = WorldModel(seed=2)
    i = wm.variables.index("green_brick_x")
    tool = np.array([0.70, -0.20, -0.16])
    for _ in range(60):  # pushes of 8 cm
        s, m = _state(wm, 0.0, 0.0, (0.70, -0.20))
        s2, m2 = _state(wm, 0.0, 0.0, (0.78, -0.20))
        wm.adapt_scale(s, s2, m & m2)
    assert abs(wm.scale[i] - (0.08 - wm.floor[i])) < 0.005
    # a push predicted to within 1 cm is not an effect; half of it predicted is still one
    s, m = _state(wm, 0.0, 0.0, (0.78, -0.20))
    near = s.copy()
    near[i] += 0.01
    half = s.copy()
    half[i] -= 0.04
    assert wm.error(near, s, m) == 0.0
    assert 0.3 < wm.error(half, s, m) < 1.0
    assert wm.error(s + 1.0, s, m) == 1.0  # bounded
    _ = tool
