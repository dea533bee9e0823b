"""Novelty: the formula against a naive implementation, normalization, determinism."""

import math

import numpy as np
import pytest

from motive.messages import WorldModelError
from services.motivation.effectance import Effectance, EffectanceConfig
from services.motivation.novelty import Novelty, NoveltyConfig, NoveltyError

CFG = NoveltyConfig(variables={"a": (0.0, 1.0), "b": (0.0, 2.0)}, buffer=4, candidates=5,
                    exponent=0.5)


def naive(cand, states, n, d):
    m = len(states)
    s = sum(math.dist(cand, x) ** n for x in states) / m
    return s / d ** (n / 2)


def test_matches_the_formula_over_the_last_m_states():
    nov = Novelty(CFG, seed=1)
    states = [(0.1, 0.2), (0.5, 1.0), (0.9, 1.8), (0.3, 0.4), (0.7, 0.2), (0.2, 1.6)]
    for a, b in states:
        nov.step({"a": a, "b": b})
    scaled = [(a, b / 2) for a, b in states[-4:]]  # the buffer holds M = 4
    cands = [[0.0, 0.0], [1.0, 2.0], [0.5, 1.0]]
    got = nov.score(["a", "b"], cands)
    want = [naive((a, b / 2), scaled, 0.5, 2) for a, b in cands]
    assert got == pytest.approx(want)
    assert all(0.0 <= v <= 1.0 for v in got)


def test_current_state_scored_before_it_is_appended_and_empty_buffer_is_novel():
    nov = Novelty(CFG, seed=1)
    first, best = nov.step({"a": 0.5, "b": 1.0})
    assert first == 1.0 and best == 1.0
    again, _ = nov.step({"a": 0.5, "b": 1.0})
    assert again == 0.0  # the same state: nothing new
    far, _ = nov.step({"a": 1.0, "b": 2.0})
    assert 0.0 < far < 1.0


def test_subset_of_variables_and_clipping():
    nov = Novelty(CFG, seed=1)
    nov.step({"a": 0.0, "b": 0.0})
    (v,) = nov.score(["a"], [[5.0]])  # clipped to 1: distance 1 in one dimension
    assert v == pytest.approx(1.0)


def test_random_candidates_are_seeded():
    def run(seed):
        nov = Novelty(CFG, seed=seed)
        return [nov.step({"a": 0.1 * i, "b": 0.05 * i})[1] for i in range(8)]

    assert run(3) == run(3)
    assert run(3) != run(4)


@pytest.mark.parametrize(
    "variables,cands,match",
    [(["zz"], [[1.0]], "unknown variables"), (["a"], [[1.0, 2.0]], "1-vectors"),
     ([], [], "no variables"), (["a"], [[float("nan")]], "NaN")],
)
def test_bad_requests_are_clear(variables, cands, match):
    with pytest.raises(NoveltyError, match=match):
        Novelty(CFG).score(variables, cands)


def test_missing_scalar_is_named():
    with pytest.raises(NoveltyError, match="'b'"):
        Novelty(CFG).step({"a": 1.0})


def test_vectorized_scales():
    cfg = NoveltyConfig(variables={f"v{i}": (0.0, 1.0) for i in range(6)}, buffer=20,
                        candidates=25)
    nov = Novelty(cfg, seed=0)
    rng = np.random.default_rng(0)
    for _ in range(20):
        nov.step({f"v{i}": float(x) for i, x in enumerate(rng.random(6))})
    out = nov.score(list(cfg.variables), rng.random((500, 6)).tolist())
    assert len(out) == 500 and all(0 <= v <= 1 for v in out)


def wm(tick, e):
    return WorldModelError(tick=tick, model_id="wm", error=e, variables=[], predicted=[], actual=[])


def test_prediction_error_for_a_tick_uses_the_newest_not_later_and_not_stale():
    eff = Effectance(EffectanceConfig(stale_ticks=2))
    eff.on_error(wm(5, 0.4))
    eff.on_error(wm(8, 0.9))
    assert eff.error_at(4) == 0.0
    assert eff.error_at(5) == 0.4 and eff.error_at(7) == 0.4
    assert eff.error_at(8) == 0.9 and eff.error_at(10) == 0.9
    assert eff.error_at(11) == 0.0  # stale
    with pytest.raises(ValueError):
        eff.on_error(wm(9, float("nan")))
