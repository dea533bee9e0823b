"""A tick's sensor sample is its last one in lockstep, whatever order the threads run in."""

from __future__ import annotations

import threading
import time

from motive.bus import Latest, Received
from motive.clock import is_sample_of, tick_end, wait_sample
from motive.messages import Clock, JointState


def joints(tick: int, stamp: float) -> JointState:
    return JointState(tick=tick, stamp=stamp, names=["head_pan"], position=[stamp], velocity=[0.0], effort=[0.0])


def feed(latest: Latest, msgs: list, gap: float) -> threading.Thread:
    def run() -> None:
        for m in msgs:
            time.sleep(gap)
            latest._set(Received(m, "k", time.monotonic()))

    t = threading.Thread(target=run, daemon=True)
    t.start()
    return t


def test_tick_end_is_the_clocks_robot_time_in_lockstep_only():
    assert tick_end(Clock(tick=3, sim_time=3.0, wall_time=0.0, mode="lockstep", tick_period=1.0)) == 3.0
    assert tick_end(Clock(tick=3, sim_time=3.0, wall_time=0.0, mode="realtime", tick_period=1.0)) is None


def test_only_the_last_sample_of_the_tick_counts_in_lockstep():
    end = 2.0
    assert not is_sample_of(joints(1, 1.0), 2, end)
    assert not is_sample_of(joints(2, 1.1), 2, end)
    assert is_sample_of(joints(2, 2.0 - 1e-12), 2, end)  # float sums of the sensor period
    assert is_sample_of(joints(3, 2.1), 2, end)  # a newer tick also ends the wait
    assert is_sample_of(joints(2, 1.1), 2)  # realtime: any sample of the tick


def test_wait_sample_waits_for_the_last_sample_not_the_first_seen():
    latest: Latest[JointState] = Latest()
    samples = [joints(5, 4.0 + 0.1 * i) for i in range(1, 11)]
    feeder = feed(latest, samples, gap=0.01)
    msg, ok = wait_sample(latest, 5, time.monotonic() + 5.0, end=5.0)
    feeder.join()
    assert ok and msg is samples[-1]


def test_wait_sample_gives_up_at_the_deadline_with_the_newest_sample():
    latest: Latest[JointState] = Latest()
    latest._set(Received(joints(5, 4.5), "k", time.monotonic()))
    t0 = time.monotonic()
    msg, ok = wait_sample(latest, 5, t0 + 0.3, end=5.0)
    assert not ok and msg is not None and msg.stamp == 4.5
    assert time.monotonic() - t0 >= 0.3


def test_wait_sample_returns_at_once_when_stopped():
    latest: Latest[JointState] = Latest()
    stop = threading.Event()
    stop.set()
    msg, ok = wait_sample(latest, 5, time.monotonic() + 30.0, end=5.0, stop=stop)
    assert msg is None and not ok
