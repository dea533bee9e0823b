"""Record then play reproduces the same sequence of messages, with its timing, across processes."""

from __future__ import annotations

import time
from pathlib import Path

import pytest

from motive import keys as K
from motive.bus import Bus, BusConfig
from motive.messages import Clock, ClockAck, MotivationEvent, Percept, encode
from motive.testing import Stack
from tests.cli.examples import example
from tests.recorder.helpers import MOTIVE, run_motive, start_record, wire_messages

pytestmark = pytest.mark.multiprocess


def _publish_sequence(stack: Stack) -> list[tuple[str, bytes]]:
    """A known sequence on reliable keys with uneven gaps (10..60 ms)."""
    sent = []
    with stack.bus("source") as bus:
        for i in range(30):
            if i % 3 == 0:
                kd, msg, params = K.CLOCK, Clock(tick=i, sim_time=i * 0.5, wall_time=1.0 + i,
                                                  mode="lockstep", tick_period=0.5), {}
            elif i % 3 == 1:
                kd, msg, params = K.CLOCK_ACK, ClockAck(tick=i, service="policies"), {"service": "policies"}
            else:
                kd, msg, params = K.MOTIVATION_EVENTS, MotivationEvent(
                    tick=i, kind="goal_achieved", goal_id=f"g{i}", detail={"x": i / 10}), {}
            bus.publish(kd, msg, **params)
            sent.append((bus.key(kd, **params), encode(msg)))
            time.sleep(0.01 + 0.05 * (i % 2))
    return sent


def _gaps(times: list[int]) -> list[float]:
    return [(b - a) / 1e9 for a, b in zip(times, times[1:], strict=False)]


def test_record_then_play_reproduces_the_sequence(stack: Stack, tmp_path: Path) -> None:
    first, second = tmp_path / "first.mcap", tmp_path / "second.mcap"
    start_record(stack, "rec1", first)
    sent = _publish_sequence(stack)
    assert stack.stop("rec1") == 0, stack.procs["rec1"].log()
    rec1 = wire_messages(first)
    assert [(k, p) for k, p, _ in rec1] == sent

    start_record(stack, "rec2", second)
    played = run_motive(stack, "play", str(first))
    assert played.returncode == 0, played.stderr
    assert "published 30 messages" in played.stderr
    assert stack.stop("rec2") == 0, stack.procs["rec2"].log()
    rec2 = wire_messages(second)
    assert [(k, p) for k, p, _ in rec2] == sent
    # original timing (gaps of 10 and 60 ms): typical gap error under 15 ms, none over 250 ms
    # (both recordings stamp the receive time on a shared, loaded machine), total within 15 %
    g1, g2 = _gaps([t for *_, t in rec1]), _gaps([t for *_, t in rec2])
    errors = sorted(abs(a - b) for a, b in zip(g1, g2, strict=True))
    assert errors[len(errors) // 2] < 0.015 and errors[-1] < 0.250, (g1, g2)
    assert sum(g2) == pytest.approx(sum(g1), rel=0.15), (g1, g2)

    info = run_motive(stack, "info", str(second))
    assert info.returncode == 0 and "messages:" in info.stdout and "motive/Clock" in info.stdout


def test_play_speed_key_filter_and_namespace_remap(stack: Stack, tmp_path: Path) -> None:
    first, second = tmp_path / "first.mcap", tmp_path / "second.mcap"
    start_record(stack, "rec1", first)
    sent = _publish_sequence(stack)
    assert stack.stop("rec1") == 0
    rec1 = wire_messages(first)
    # replay only the clock, twice as fast, into another namespace
    other = f"{stack.ns}x"
    stack.start("rec2", [*MOTIVE, "record", "-o", str(second), "--name", "rec2", "--ns", other])
    with Bus(BusConfig(connect=[stack.endpoint], ns=other, robot=stack.robot), "probe") as probe:
        assert not probe.wait_alive(["rec2"], 20), stack.procs["rec2"].log()
    played = run_motive(stack, "play", str(first), "--speed", "2", "--keys", "clock", "--ns", other)
    assert played.returncode == 0, played.stderr
    assert stack.stop("rec2") == 0
    rec2 = wire_messages(second)
    want = [(k.replace(f"{stack.ns}/", f"{other}/", 1), p) for k, p in sent if k.endswith("/clock")]
    assert [(k, p) for k, p, _ in rec2] == want and len(want) == 10
    t1 = [t for k, _, t in rec1 if k.endswith("/clock")]
    t2 = [t for *_, t in rec2]
    assert (t2[-1] - t2[0]) == pytest.approx((t1[-1] - t1[0]) / 2, rel=0.15)


def test_recorder_service_records_and_survives_bad_payloads(stack: Stack, tmp_path: Path) -> None:
    out = tmp_path / "svc.mcap"
    stack.start_service("recorder", "--set", f"output={out}", "--set", "keys=[clock, 'cmd/**']",
                        "--set", "report_period=0.2")
    stack.wait_alive(["recorder"])
    # the runner declares health/recorder before run() subscribes: wait for the recorder's
    # own "recording ..." line, written once its subscriptions are declared
    deadline = time.monotonic() + 20
    while "recording " not in stack.procs["recorder"].log() and time.monotonic() < deadline:
        time.sleep(0.05)
    time.sleep(0.2)
    with stack.bus("source") as bus:
        bus.publish_raw(bus.key(K.CLOCK), b"\xc1 not msgpack")
        bus.publish_raw(bus.key(K.CLOCK), b"\x81\xa6schema\xabmotive/Nope")
        for i in range(5):
            bus.publish(K.CLOCK, Clock(tick=i, sim_time=0.0, wall_time=0.0, mode="realtime",
                                       tick_period=1.0))
        bus.publish(K.PERCEPT, example(Percept))  # not selected: must not be recorded
        time.sleep(0.5)
        assert stack.procs["recorder"].alive()
    assert stack.stop("recorder") == 0
    log = stack.procs["recorder"].log()
    assert "bad payload on" in log and "motive/Clock" in log and "rejected 2" in log
    msgs = wire_messages(out)
    assert [k.rsplit("/", 1)[-1] for k, _, _ in msgs] == ["clock"] * 7


def test_play_loop_repeats_until_sigterm(stack: Stack, tmp_path: Path) -> None:
    first, second = tmp_path / "first.mcap", tmp_path / "second.mcap"
    start_record(stack, "rec1", first)
    sent = _publish_sequence(stack)
    assert stack.stop("rec1") == 0
    start_record(stack, "rec2", second)
    play = stack.start("play", [*MOTIVE, "play", str(first), "--loop", "--speed", "20"])
    time.sleep(1.5)
    assert play.alive()
    assert stack.stop("play") == 0
    assert stack.stop("rec2") == 0
    log = play.log()
    loops = int(log.split(" loop(s)")[0].rsplit("(", 1)[1])
    assert loops >= 2, log
    rec2 = [(k, p) for k, p, _ in wire_messages(second)]
    assert rec2[: 2 * len(sent)] == sent * 2


def test_record_duration_and_info_of_an_empty_recording(stack: Stack, tmp_path: Path) -> None:
    out = tmp_path / "empty.mcap"
    t0 = time.monotonic()
    done = run_motive(stack, "record", "-o", str(out), "--duration", "1")
    assert done.returncode == 0 and 0.9 < time.monotonic() - t0 < 15, done.stderr
    assert "written 0" in done.stderr
    info = run_motive(stack, "info", str(out))
    assert info.returncode == 0 and "messages:    0" in info.stdout
    missing = run_motive(stack, "info", str(tmp_path / "nope.mcap"))
    assert missing.returncode == 2 and "nope.mcap" in missing.stderr


def test_a_killed_recorder_leaves_a_readable_playable_file(stack: Stack, tmp_path: Path) -> None:
    import os
    import signal

    first, second = tmp_path / "killed.mcap", tmp_path / "replayed.mcap"
    start_record(stack, "rec1", first)
    sent = _publish_sequence(stack)
    time.sleep(3.0)  # the recorder flushes its open chunk every 2 s
    os.killpg(stack.procs["rec1"].popen.pid, signal.SIGKILL)
    stack.procs["rec1"].popen.wait(10)
    info = run_motive(stack, "info", str(first))
    assert info.returncode == 0, info.stderr
    assert "TRUNCATED" in info.stdout and f"messages:    {2 * len(sent)} in" in info.stdout
    start_record(stack, "rec2", second)
    played = run_motive(stack, "play", str(first), "--speed", "5")
    assert played.returncode == 0, played.stderr
    assert stack.stop("rec2") == 0
    assert [(k, p) for k, p, _ in wire_messages(second)] == sent
