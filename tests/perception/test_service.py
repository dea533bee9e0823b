"""Multi-process: the perception service under a real router, fed with rendered frames."""

from __future__ import annotations

import time
from pathlib import Path

import msgpack
import pytest

from motive.keys import CAMERA_IMAGE, CAMERA_INFO, CLOCK, GRIPPER, JOINTS, PERCEPT, RANGE
from motive.messages import Clock, GripperState, Image, JointState, RangeState, encode, to_builtins
from services.perception.percept import SCALARS
from tests.perception.scenes import CEILING, HEAD, World

pytestmark = pytest.mark.multiprocess


def _publish_tick(bus, k, ceiling, head, ceiling_override=None):
    bus.publish(JOINTS, JointState(tick=k, stamp=float(k), names=["right_s0"], position=[0.0],
                                   velocity=[0.0], effort=[0.0]))
    bus.publish(GRIPPER, GripperState(tick=k, stamp=float(k), side="right", holding=False,
                                      opening=1.0, force=0.0), side="right")
    bus.publish(RANGE, RangeState(tick=k, stamp=float(k), side="right", distance=0.3,
                                  max_range=0.4, object_between_pads=False), side="right")
    for (img, info), cam in ((ceiling, "ceiling"), (head, "head")):
        info.tick = img.tick = k
        bus.publish(CAMERA_INFO, info, camera=cam)
        if cam == "ceiling" and ceiling_override is not None:
            bus.publish_raw(bus.key(CAMERA_IMAGE, camera=cam), ceiling_override)
        else:
            bus.publish(CAMERA_IMAGE, img, camera=cam)
    bus.publish(CLOCK, Clock(tick=k, sim_time=float(k), wall_time=time.time(), mode="lockstep",
                             tick_period=1.0))


def test_service_publishes_percepts_and_survives_bad_frames(stack, tmp_path: Path) -> None:
    with World(tmp_path) as w:
        w.area("storage_area", 0.62, -0.38)
        w.assembled(0.62, -0.38).inside = "storage_area"
        w.brick("green_brick", 0.9, 0.1)
        w.human("verifier", 1, 0.1, thumbs=True)
        ceiling = w.render(CEILING, 0.8)
        head = w.render(HEAD, 0.8)
    stack.start_service("perception")
    stack.wait_alive(["perception"])
    with stack.bus("test") as bus:
        inbox = bus.inbox(PERCEPT)
        time.sleep(0.5)  # let the subscriptions reach the router
        bad_size = Image(tick=0, stamp=0.0, camera="ceiling", width=320, height=240,
                         encoding="rgb8", data=b"\x00" * 100, depth_encoding="32FC1",
                         depth=ceiling[0].depth)
        got = {}
        for k in range(6):
            override = None
            if k == 2:
                bad_size.tick = k
                override = encode(bad_size)
            if k >= 4:  # an encoding the contract does not know: rejected by the decoder
                raw = to_builtins(ceiling[0])
                raw.update(tick=k, encoding="yuv422")
                override = msgpack.packb(raw)
            _publish_tick(bus, k, ceiling, head, override)
            item = inbox.get(timeout=10)
            assert item is not None, stack.procs["perception"].log()[-3000:]
            got[item.msg.tick] = item.msg
        assert sorted(got) == [0, 1, 2, 3, 4, 5]
        p = got[1]
        assert set(p.scalars) == set(SCALARS)
        assert p.scalars["in_storage"] == 1.0 and p.scalars["pieces_in_storage"] == 1.0
        assert p.scalars["bricks_on_table"] == 1.0
        assert p.scalars["verifier_present"] == 1.0 and p.scalars["thumbs_up"] == 1.0
        assert p.scalars["range"] == pytest.approx(0.3)
        assert p.stale == []
        assert {o.cls for o in p.objects} >= {"assembled_piece", "green_brick", "storage_area"}
        # the corrupt frame: stale ceiling, last scene kept, service alive
        assert "ceiling" in got[2].stale
        assert got[2].scalars["pieces_in_storage"] == 1.0
        assert got[3].stale == []
        # rejected frames never reach perception: tick 4 uses the frame of tick 3 (one tick
        # old is within stale_ticks), tick 5 has nothing newer than two ticks: stale
        assert got[4].stale == [] and "ceiling" in got[5].stale
        # a tick with no sensors at all: everything stale, still a percept
        bus.publish(CLOCK, Clock(tick=10, sim_time=10.0, wall_time=time.time(), mode="lockstep",
                                 tick_period=1.0))
        item = inbox.get(timeout=10)
        assert item is not None and item.msg.tick == 10
        assert {"ceiling", "head", "joints"} <= set(item.msg.stale)
    assert stack.procs["perception"].alive()
    log = stack.procs["perception"].log()
    assert "corrupt" in log
    assert "rejected" in log and "encoding" in log
    assert stack.stop("perception") == 0
