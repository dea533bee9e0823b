"""Every robot-side key at its contract rate with valid schemas (multi-process)."""

from __future__ import annotations

import json
import time
from collections import Counter, defaultdict

import numpy as np
import pytest

from motive import keys as K
from motive.keys import QoS
from motive.messages import SimResetRequest, decode
from tests.sim_baxter.helpers import Driver, start_sim

pytestmark = pytest.mark.multiprocess

SENSORS = [
    (K.JOINTS, {}), (K.GRIPPER, {"side": "right"}), (K.GRIPPER, {"side": "left"}),
    (K.RANGE, {"side": "right"}), (K.RANGE, {"side": "left"}),
    (K.CAMERA_IMAGE, {"camera": "ceiling"}), (K.CAMERA_IMAGE, {"camera": "head"}),
    (K.CAMERA_INFO, {"camera": "ceiling"}), (K.CAMERA_INFO, {"camera": "head"}),
    (K.SIM_TRUTH, {}),
]


def test_lockstep_rates_per_tick_and_schemas(stack) -> None:
    """In lockstep: per tick, 10 joint/gripper/range samples stamped k, one of each camera,
    one truth, then the clock; every payload validates against its schema."""
    start_sim(stack, "ack_from=[test]")
    with stack.bus("test") as bus:
        per_tick: dict[str, Counter] = defaultdict(Counter)
        raw: dict[str, list[bytes]] = defaultdict(list)
        for kd, params in SENSORS:
            key = bus.key(kd, **params)

            def cb(sample, key=key, kd=kd) -> None:  # noqa: ANN001
                payload = sample.payload.to_bytes()
                raw[key].append(payload)
                per_tick[key][decode(payload, kd.schema, key).tick] += 1

            bus.subscribe_raw(key, cb)
        drv = Driver(bus)
        first = drv.first()
        for _ in range(8):
            drv.step()
        time.sleep(0.3)
        ticks = range(first + 1, drv.tick + 1)  # ticks fully observed
        for kd, params in SENSORS:
            key = bus.key(kd, **params)
            want = int(kd.rate_hz * 1.0)  # per tick of 1.0 s robot time
            got = [per_tick[key][k] for k in ticks]
            if kd.qos is QoS.RELIABLE:
                assert got == [want] * len(got), f"{key}: samples per tick {got}, want {want}"
            else:  # best effort: the contract lets a loaded link drop an old sample, never add one
                # (exact publication counts are checked from the sim's own counters below)
                assert max(got) <= want and sum(got) >= 0.5 * want * len(got), f"{key}: per tick {got}, want {want}"
        js = decode(raw[bus.key(K.JOINTS)][-1], K.JOINTS.schema)
        movable = {f"{s}_{j}" for s in ("right", "left") for j in ("s0", "s1", "e0", "e1", "w0", "w1", "w2")}
        assert movable | {"head_pan"} <= set(js.names)
        assert len(js.names) == len(js.position) == len(js.velocity) == len(js.effort) == 19
        stamps = np.array([decode(b, K.JOINTS.schema).stamp for b in raw[bus.key(K.JOINTS)]])
        steps = np.diff(stamps) / 0.1  # samples 0.1 s of robot time apart (some may be dropped)
        assert np.allclose(steps, np.round(steps), atol=1e-4) and np.all(steps >= 0.999), stamps
        img = decode(raw[bus.key(K.CAMERA_IMAGE, camera="ceiling")][-1], K.CAMERA_IMAGE.schema)
        assert (img.width, img.height, img.encoding, img.depth_encoding) == (320, 240, "rgb8", "32FC1")
        assert len(img.data) == 320 * 240 * 3 and len(img.depth) == 320 * 240 * 4
        depth = np.frombuffer(img.depth, "<f4").reshape(240, 320)
        info = decode(raw[bus.key(K.CAMERA_INFO, camera="ceiling")][-1], K.CAMERA_INFO.schema)
        # the centre pixel looks straight down at the table top (z = -0.18), 1.0 m below
        assert abs(depth[120, 160] - (info.pose.position[2] + 0.18)) < 0.02
        assert info.has_depth and info.fx > 0 and abs(info.cx - 159.5) < 1e-6
        head = decode(raw[bus.key(K.CAMERA_IMAGE, camera="head")][-1], K.CAMERA_IMAGE.schema)
        assert head.depth_encoding == "" and len(head.data) == 320 * 240 * 3
        last = drv.tick
    assert stack.stop("sim_baxter") == 0
    # what the sim published (received counts above may miss best-effort samples): tick 0
    # once, `last` integrated ticks, each republished stalled tick once more
    line = next(ln for ln in stack.procs["sim_baxter"].log().splitlines() if "published: {" in ln)
    published = json.loads(line.split("published: ", 1)[1])
    again = published["clock"] - (last + 1)
    assert again >= 0, published
    for kd, params in SENSORS:
        rel = kd.relative(**params)
        per_tick = int(kd.rate_hz)
        assert published[rel] == per_tick * last + 1 + again, (rel, published, last)


def test_realtime_rates(stack) -> None:
    """In realtime the sim free-runs: 10 Hz proprioception, 1 Hz cameras and clock (wall)."""
    start_sim(stack, "mode=realtime")
    with stack.bus("test") as bus:
        joints = bus.inbox(K.JOINTS, 1000)
        clock = bus.inbox(K.CLOCK, 100)
        cam = bus.inbox(K.CAMERA_IMAGE, 100, camera="head")
        rng = bus.inbox(K.RANGE, 1000, side="right")
        assert clock.get(10) is not None
        joints.drain(), cam.drain(), rng.drain(), clock.drain()
        t0 = time.monotonic()
        time.sleep(3.0)
        dt = time.monotonic() - t0
        rates = {n: len(b.drain()) / dt for n, b in (("joints", joints), ("clock", clock), ("cam", cam), ("range", rng))}
        # a reset keeps the clock running at its rate, ticks still increasing
        before = clock.get(3).msg.tick
        assert bus.query(K.SIM_RESET, SimResetRequest(seed=2), timeout=20).ok
        t0 = time.monotonic()
        after = [clock.get(3) for _ in range(3)]
        assert all(a is not None for a in after) and after[-1].msg.tick > before, (before, after)
        assert time.monotonic() - t0 < 4.5
    assert 8.0 <= rates["joints"] <= 11.5, rates
    assert 8.0 <= rates["range"] <= 11.5, rates
    assert 0.6 <= rates["clock"] <= 1.4, rates
    assert 0.6 <= rates["cam"] <= 1.4, rates
    assert stack.stop("sim_baxter") == 0
