"""Head camera humans (badges, roles, thumbs-up) and the ambient light estimate."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from services.perception.config import Config, LightConfig
from services.perception.light import calibrate, estimate
from tests.perception.helpers import perceive
from tests.perception.scenes import World


@pytest.mark.parametrize(
    "people",
    [
        [],
        [("verifier", 1, 0.42, False)],
        [("verifier", 1, 0.42, True)],
        [("collector", 2, -0.42, True)],
        [("verifier", 1, 0.42, False), ("collector", 2, -0.42, True)],
        [("helper", 3, 0.0, False)],
        [("stranger", 7, 0.42, True)],
        [("verifier", 1, 0.42, True), ("collector", 2, -0.42, True), ("helper", 3, 0.0, False)],
        [("verifier", 1, 0.42, True), ("collector", 2, -0.42, False), ("helper", 3, 0.0, False)],
    ],
)
def test_identity_presence_and_thumbs_up(tmp_path: Path, people) -> None:
    with World(tmp_path) as w:
        w.brick("green_brick", 0.9, 0.0)
        for role, badge, y, thumbs in people:
            w.human(role, badge, y, thumbs)
        pc, _ = perceive(w, 0.5)
    got = sorted((h.role, h.badge_id, h.thumbs_up) for h in pc.humans)
    want = sorted((r if r != "stranger" else "unknown", b, t) for r, b, _, t in people)
    assert got == want
    s = pc.scalars
    assert s["human_present"] == float(bool(people))
    assert s["verifier_present"] == float(any(r == "verifier" for r, *_ in people))
    assert s["collector_present"] == float(any(r == "collector" for r, *_ in people))
    assert s["helper_present"] == float(any(r == "helper" for r, *_ in people))
    assert s["thumbs_up"] == float(any(t for *_, t in people))
    for h in pc.humans:  # bearing: positive to the robot's left
        y = next(y for r, b, y, _ in people if b == h.badge_id)
        assert np.sign(h.bearing) == np.sign(y) or abs(y) < 1e-9


@pytest.mark.parametrize("level", [0.0, 0.03, 0.1])
def test_humans_in_dim_light(tmp_path: Path, level: float) -> None:
    with World(tmp_path) as w:
        w.human("verifier", 1, 0.42, True)
        w.human("collector", 2, -0.42, False)
        pc, _ = perceive(w, level)
    assert sorted((h.role, h.thumbs_up) for h in pc.humans) == [("collector", False), ("verifier", True)]


def test_roles_come_from_config(tmp_path: Path) -> None:
    cfg = Config()
    cfg.humans.roles = {"1": "collector", "2": "verifier"}
    from services.perception.percept import PerceptionCore

    with World(tmp_path) as w:
        w.human("verifier", 1, 0.42)
        pc, _ = perceive(w, core=PerceptionCore(cfg))
    assert pc.scalars["collector_present"] == 1.0 and pc.scalars["verifier_present"] == 0.0


def _brightness_at(tmp_path: Path, levels) -> list[float]:
    from services.perception.percept import PerceptionCore

    core = PerceptionCore(Config(light=LightConfig(brightness=[0, 255], level=[0, 1])))
    out = []
    with World(tmp_path) as w:
        w.brick("green_brick", 0.9, 0.0)
        w.area("storage_area", 0.55, -0.35)
        for lv in levels:
            pc, _ = perceive(w, lv, core=core, head=False)
            out.append(pc.scalars["light"] * 255)  # identity map: the raw brightness
    return out


def test_light_is_monotonic_and_calibrates_within_005(tmp_path: Path) -> None:
    levels = list(np.linspace(0.0, 1.0, 11))
    raw = _brightness_at(tmp_path, levels)
    assert all(b2 > b1 for b1, b2 in zip(raw, raw[1:], strict=False))
    br, lv = calibrate(list(zip(raw, levels, strict=True)), bins=11)
    cfg = LightConfig(brightness=br, level=lv)
    # a different scene at levels between the calibration points
    test_levels = [0.05, 0.33, 0.5, 0.77, 0.95]
    with World(tmp_path) as w:
        w.assembled(1.0, 0.2)
        w.basket(1.05, -0.4)
        from services.perception.percept import PerceptionCore

        core = PerceptionCore(Config(light=cfg))
        est = [perceive(w, t, core=core, head=False)[0].scalars["light"] for t in test_levels]
    assert max(abs(e - t) for e, t in zip(est, test_levels, strict=True)) <= 0.05
    assert est == sorted(est)


def test_default_calibration_matches_the_convention_renderer(tmp_path: Path) -> None:
    levels = [0.0, 0.25, 0.5, 0.75, 1.0]
    with World(tmp_path) as w:
        w.brick("green_brick", 0.9, 0.0)
        est = [perceive(w, t, head=False)[0].scalars["light"] for t in levels]
    assert max(abs(e - t) for e, t in zip(est, levels, strict=True)) <= 0.05


def test_calibrate_is_isotonic() -> None:
    br, lv = calibrate([(10, 0.0), (50, 0.3), (40, 0.35), (90, 0.7), (120, 1.0)], bins=5)
    assert br == sorted(br) and lv == sorted(lv)
    assert estimate(-5, LightConfig(brightness=br, level=lv)) == 0.0
    assert estimate(500, LightConfig(brightness=br, level=lv)) == 1.0
    with pytest.raises(ValueError):
        calibrate([(1.0, 0.5)])


def test_humans_searched_ahead_give_the_same_percept(tmp_path: Path) -> None:
    """The service searches the head frame for humans as soon as it arrives
    (PerceptionCore.detect_humans into head_ahead); the tick then uses that result for that
    very frame and info only, and the percept is the one the tick would have made itself."""
    from services.perception.humans import HumanDetector
    from services.perception.percept import Inputs, PerceptionCore
    from tests.perception.helpers import clock
    from tests.perception.scenes import CEILING, HEAD

    with World(tmp_path) as w:
        w.brick("green_brick", 0.9, 0.0)
        w.human("verifier", 1, 0.42, True)
        w.human("collector", 2, -0.42, False)
        img, info = w.render(CEILING, 0.6, 0)
        head, hinfo = w.render(HEAD, 0.6, 0)
    cfg = Config()
    plain, ahead = PerceptionCore(cfg), PerceptionCore(cfg)
    ahead.head_ahead = (head, hinfo, ahead.detect_humans(head, hinfo, HumanDetector(cfg.humans)))
    a = plain.step(Inputs(clock=clock(0), ceiling=img, ceiling_info=info, head=head, head_info=hinfo))
    b = ahead.step(Inputs(clock=clock(0), ceiling=img, ceiling_info=info, head=head, head_info=hinfo))
    assert a == b and {h.role for h in a.humans} == {"verifier", "collector"}
    assert ahead.counts["head_searched_ahead"] == 1 and plain.counts["head_searched_ahead"] == 0
    # used for that frame only: a result ahead for another frame is ignored
    other = PerceptionCore(cfg)
    other.head_ahead = (img, hinfo, [])  # not this head frame
    c = other.step(Inputs(clock=clock(0), ceiling=img, ceiling_info=info, head=head, head_info=hinfo))
    assert c == a
    # and it is what the tick reads: a (wrong) result ahead for this frame shows
    fake = PerceptionCore(cfg)
    fake.head_ahead = (head, hinfo, [])
    d = fake.step(Inputs(clock=clock(0), ceiling=img, ceiling_info=info, head=head, head_info=hinfo))
    assert d.humans == [] and d.scalars["human_present"] == 0.0
