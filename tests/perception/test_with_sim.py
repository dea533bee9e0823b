"""Multi-process: sim_baxter + perception under one router, in lockstep driven by the test.

The test is the external observer: it reads ``sim/truth`` (perception never does) and is
the clock's acknowledger, so each tick advances only after Percept(k) arrived.
"""

from __future__ import annotations

import importlib.util
import math

import numpy as np
import pytest

from motive.keys import CLOCK_ACK, PERCEPT, SIM_TRUTH
from motive.messages import ClockAck

pytestmark = pytest.mark.multiprocess

try:
    _SIM = importlib.util.find_spec("services.sim_baxter.service") is not None
except ModuleNotFoundError:
    _SIM = False


@pytest.mark.skipif(not _SIM, reason="services.sim_baxter is not importable yet (built in parallel)")
@pytest.mark.timeout(240)
def test_percepts_follow_the_simulated_world(stack) -> None:
    stack.start_service("sim_baxter", "--set", "scenario=operational", "--set", "ack_from=[perception_test]",
                        "--set", "ack_timeout=60")
    stack.start_service("perception")
    stack.wait_alive(["sim_baxter", "perception"], timeout=90)
    ticks = 6
    with stack.bus("perception_test") as bus:
        percepts = bus.inbox(PERCEPT)
        truths = bus.inbox(SIM_TRUTH)
        ack = bus.publisher(CLOCK_ACK, service="perception_test")
        bus.declare_health()  # the simulator waits for its acknowledgers to be alive
        got, truth = {}, {}
        k = -1
        while len(got) < ticks:
            item = percepts.get(timeout=60)
            assert item is not None, stack.procs["perception"].log()[-3000:] + stack.procs["sim_baxter"].log()[-3000:]
            got[item.msg.tick] = item.msg
            for t in truths.drain():
                truth[t.msg.tick] = t.msg
            if item.msg.tick > k:
                k = item.msg.tick
                ack.put(ClockAck(tick=k, service="perception_test"))
        for t in truths.drain():
            truth[t.msg.tick] = t.msg
    assert stack.procs["perception"].alive() and stack.procs["sim_baxter"].alive()
    both = sorted(set(got) & set(truth))
    assert len(both) >= ticks - 1
    # tick 0 may be published before perception's subscriptions reach the router, and camera
    # frames are best-effort ("latest" QoS): a frame dropped under load makes one tick stale
    both = [k for k in both if k >= 1]
    stale = {k: got[k].stale for k in both if got[k].stale}
    assert len(stale) <= 1, stale
    for k in both:
        p, t = got[k], truth[k]
        if p.stale:
            continue
        assert abs(p.scalars["light"] - t.light_level) <= 0.05
        assert p.scalars["operating_time"] == pytest.approx(t.sim_time, abs=1e-6)
        assert p.scalars["bricks_on_table"] == t.bricks_on_table
        assert p.scalars["button_present"] == float(t.button_present)
        assert p.scalars["human_present"] == float(bool(t.humans_present))
        # every truth object on the table is perceived with its class within 1.5 cm (xy)
        for o in t.objects:
            if o.cls in ("storage_area", "assembly_area", "basket"):
                continue
            near = [q for q in p.objects if q.cls == o.cls
                    and math.hypot(q.position[0] - o.position[0], q.position[1] - o.position[1]) < 0.015]
            assert near, (k, o.name, o.position, [(q.cls, q.position) for q in p.objects])
    # track ids stay stable across the ticks (nothing moves while the robot is idle)
    ids = [sorted(o.track_id for o in got[k].objects) for k in both]
    assert all(i == ids[0] for i in ids)
    assert np.isfinite(got[both[-1]].scalars["focus_distance"])
    assert stack.stop("perception") == 0
