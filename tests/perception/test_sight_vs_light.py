"""Darkness costs sight: perception on the simulator's noisy camera frames at light levels.

In-process ``Sim`` (the test is the observer and reads its truth; perception does not):
seeded scenes of bench/bench_perception.py, each rendered at several light levels with the
simulator's default camera noise, scored by a fresh perception (first sight). Bright: the
bricks, pieces and button are found; dark: they are not; never objects that are not there.
"""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

from services.perception.config import Config
from services.perception.objects import CameraModel
from services.perception.percept import PerceptionCore
from tests.perception.scenes import Match, match

REPO = Path(__file__).resolve().parents[2]
SMALL = ("green_brick", "orange_brick", "assembled_piece", "button")
LEVELS = (1.0, 0.35, 0.1, 0.05)


@pytest.fixture(scope="module")
def scores() -> dict[float, tuple[Match, Match, list[float]]]:
    sys.path.insert(0, str(REPO / "bench"))
    import bench_perception as bp

    from services.sim_baxter.world import TABLE_TOP

    sim = bp.make_sim("operational")
    assert sim.cfg.camera_noise.enabled
    out = {lv: (Match(), Match(), []) for lv in LEVELS}
    tick = 0
    try:
        for seed in range(4):
            bp.build_sim_scene(sim, seed)
            for lv in LEVELS:
                tick += 1
                sim.light.level = lv
                sim.world.set_lamp(lv)
                inp = bp._sim_inputs(sim, tick, sim.proprio(tick))
                pc = PerceptionCore(Config()).step(inp)
                cam = CameraModel.from_info(inp.ceiling_info)
                truth = bp.sim_truth_objects(sim.truth(tick), cam, TABLE_TOP)
                small, every, light = out[lv]
                small.add(match([o for o in pc.objects if o.cls in SMALL], [t for t in truth if t.cls in SMALL]))
                every.add(match(pc.objects, truth))
                light.append(abs(pc.scalars["light"] - lv))
    finally:
        sim.close()
    return out


@pytest.mark.timeout(600)
@pytest.mark.parametrize("level", [1.0, 0.35])
def test_bright_light_objects_are_seen(scores, level: float) -> None:
    small, every, _ = scores[level]
    assert small.tp >= 15, small  # the scenes hold that many bricks, pieces and buttons
    assert small.recall >= 0.95 and every.recall >= 0.95, (small.misses, every.misses)
    assert every.precision >= 0.95, every.extras


@pytest.mark.timeout(600)
@pytest.mark.parametrize("level", [0.1, 0.05])
def test_dark_bricks_are_not_seen_and_nothing_is_made_up(scores, level: float) -> None:
    small, every, _ = scores[level]
    assert small.tp + small.fn >= 15
    assert small.recall <= 0.2, small
    assert small.fp == 0 and every.fp <= 1, every.extras


@pytest.mark.timeout(600)
def test_light_estimate_holds_through_the_noise(scores) -> None:
    for lv, (_, _, err) in scores.items():
        assert max(err) <= 0.05, (lv, err)
