"""Operators appear in the head camera with badges that decode (cv2.aruco DICT_4X4_50),
show a thumbs-up (marker 10) when satisfied and leave; the helper answers a help request."""

from __future__ import annotations

import time

import cv2
import numpy as np
import pytest

from motive import keys as K
from motive.messages import SayCommand
from tests.sim_baxter.helpers import Driver, start_sim, write_scenario

pytestmark = pytest.mark.multiprocess

_DETECTOR = cv2.aruco.ArucoDetector(cv2.aruco.getPredefinedDictionary(cv2.aruco.DICT_4X4_50),
                                    cv2.aruco.DetectorParameters())


class Markers:
    """ArUco ids decoded in the head image of each tick (frames are best effort)."""

    def __init__(self, bus) -> None:  # noqa: ANN001
        self.box = bus.inbox(K.CAMERA_IMAGE, 100, camera="head")
        self.by_tick: dict[int, set[int]] = {}

    def __call__(self, tick: int) -> set[int] | None:
        deadline = time.monotonic() + 2.0
        while tick not in self.by_tick and time.monotonic() < deadline:
            item = self.box.get(0.1)
            if item is not None:
                m = item.msg
                rgb = np.frombuffer(m.data, np.uint8).reshape(m.height, m.width, 3)
                _, ids, _ = _DETECTOR.detectMarkers(cv2.cvtColor(rgb, cv2.COLOR_RGB2GRAY))
                self.by_tick[m.tick] = set() if ids is None else {int(i) for i in ids.ravel()}
        return self.by_tick.get(tick)


def test_operators_badges_thumbs_up_and_leaving(stack, tmp_path) -> None:
    sc = write_scenario(tmp_path, light={"decay_per_tick": 0.0}, operators=[
        {"role": "verifier", "arrive": {"min": 2, "max": 2}, "min_shown": 0, "leave_after_thumbs": 2},
        {"role": "collector", "arrive": {"min": 7, "max": 7}, "basket_target": 0, "leave_after_thumbs": 2},
    ])
    start_sim(stack, "ack_from=[test]", scenario=sc)
    with stack.bus("test") as bus:
        markers = Markers(bus)
        drv = Driver(bus)
        drv.first()
        seen: dict[int, set[int] | None] = {}
        truths = {}
        while drv.tick < 12:
            t = drv.step()
            truths[t.tick] = t
            seen[t.tick] = markers(t.tick)
    got = {k: v for k, v in seen.items() if v is not None}
    assert len(got) >= 6, seen  # head frames are best effort
    # verifier: present from tick 2, satisfied at 3 (nothing to verify), thumbs 3-4, gone at 5
    assert truths[2].humans_present == ["verifier"] and truths[2].thumbs_up == []
    assert truths[3].thumbs_up == ["verifier"]
    assert truths[5].humans_present == []
    assert truths[7].humans_present == ["collector"]
    assert any(o.cls == "basket" for o in truths[7].objects)
    assert truths[8].thumbs_up == ["collector"]
    assert not any(o.cls == "basket" for o in truths[10].objects)
    for k, ids in got.items():
        t = truths[k]
        want = {({"verifier": 1, "collector": 2})[r] for r in t.humans_present}
        if t.thumbs_up:
            want.add(10)
        assert ids == want, (k, ids, t.humans_present, t.thumbs_up)
    assert any(1 in v for v in got.values()) and any(2 in v for v in got.values())
    assert any(10 in v for v in got.values())
    assert stack.stop("sim_baxter") == 0


def test_helper_turns_the_light_on_when_asked_in_the_dark(stack, tmp_path) -> None:
    sc = write_scenario(tmp_path, light={"decay_per_tick": 0.25, "dark_threshold": 0.3},
                        helper={"delay_ticks": 2, "stay_ticks": 3})
    start_sim(stack, "ack_from=[test]", scenario=sc)
    with stack.bus("test") as bus:
        markers = Markers(bus)
        drv = Driver(bus)
        drv.first()
        t = drv.step(3)
        assert t.light_level < 0.3
        bus.publish(K.CMD_SAY, SayCommand(tick=drv.tick, text="please help", kind="help"))
        ask = drv.tick
        arrived = None
        for _ in range(4):
            t = drv.step()
            if "helper" in t.humans_present and arrived is None:
                arrived = t
                ids = markers(t.tick)
        assert arrived is not None and arrived.tick == ask + 1 + 2, (ask, arrived)
        assert arrived.light_level > 0.7
        kinds = drv.kinds()
        assert "help_requested" in kinds and "helper_light_on" in kinds and "light_on" in kinds
        assert ids is None or ids == {3}, ids
    assert stack.stop("sim_baxter") == 0
