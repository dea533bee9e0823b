"""The light decays, pressing the switch (the button) restores it, and the mean
brightness of the ceiling image follows the level (multi-process)."""

from __future__ import annotations

import time

import numpy as np
import pytest

from motive import keys as K
from tests.sim_baxter.helpers import IK, Driver, move_to, start_sim, write_scenario

pytestmark = pytest.mark.multiprocess


class Brightness:
    """Mean grey level of the ceiling image per tick (best effort: a frame may be dropped)."""

    def __init__(self, bus) -> None:  # noqa: ANN001
        self.box = bus.inbox(K.CAMERA_IMAGE, 100, camera="ceiling")
        self.by_tick: dict[int, float] = {}

    def __call__(self, tick: int) -> float | None:
        deadline = time.monotonic() + 2.0
        while tick not in self.by_tick and time.monotonic() < deadline:
            item = self.box.get(0.1)
            if item is not None:
                self.by_tick[item.msg.tick] = float(np.frombuffer(item.msg.data, np.uint8).mean())
        return self.by_tick.get(tick)


def test_light_decays_switch_restores_and_image_follows(stack, tmp_path) -> None:
    objects = [
        {"name": "green_block", "cls": "green_brick", "xy": [0.72, -0.05]},
        {"name": "button", "cls": "button", "xy": [0.70, -0.25], "graspable": False},
    ]
    sc = write_scenario(tmp_path, objects=objects,
                        light={"initial": 1.0, "decay_per_tick": 0.15, "press_force": 3.0})
    start_sim(stack, "ack_from=[test]", scenario=sc)
    ik = IK()
    with stack.bus("test") as bus:
        brightness = Brightness(bus)
        drv = Driver(bus)
        drv.first()
        levels, bright = [], []
        for _ in range(5):
            t = drv.step()
            b = brightness(t.tick)
            if b is not None:
                levels.append(t.light_level)
                bright.append(b)
        assert len(levels) >= 3 and np.all(np.diff(levels) < 0), levels
        assert np.all(np.diff(bright) < 0), bright
        assert bright[0] - bright[-1] > 40, bright
        # press the button from above with the closed gripper
        button = drv.obj("button")
        drv.gripper("close")
        move_to(drv, ik, button + [0, 0, 0.12], ticks=3)
        assert drv.truth.get().light_level < 0.3
        dark = brightness(drv.tick) or brightness(drv.step().tick)
        move_to(drv, ik, button + [0, 0, 0.0], ticks=2, waypoints=2)
        kinds = drv.kinds()
        if "light_on" not in kinds:  # events and the clock are different keys: no order between them
            time.sleep(1.0)
            kinds += drv.kinds()
        assert "light_on" in kinds, kinds
        t = drv.step()
        assert t.light_level >= 1.0 - 2 * 0.15 - 1e-6, t.light_level  # restored to 1, then decays
        lit = brightness(t.tick) or brightness(drv.step().tick)
        assert lit is not None and dark is not None and lit - dark > 40, (dark, lit)
        on = next(e for e in drv.seen_events if e.kind == "light_on")
        assert on.detail["by"] == "button"
    assert stack.stop("sim_baxter") == 0
