"""``motive topics / echo / hz / pub`` against a live stack (real router, real processes)."""

from __future__ import annotations

import re
import subprocess
import threading
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager

import pytest

from motive import keys as K
from motive.bus import Bus
from motive.messages import Clock, GripperCommand, JointState
from motive.testing import Stack
from tests.recorder.helpers import MOTIVE, run_motive

pytestmark = pytest.mark.multiprocess


@contextmanager
def publishing(stack: Stack, rate: float, step: Callable[[Bus, int], None]) -> Iterator[None]:
    """Call ``step(bus, i)`` at ``rate`` Hz in a thread for the duration of the block."""
    stop = threading.Event()
    with stack.bus("source") as bus:

        def loop() -> None:
            i, t = 0, time.monotonic()
            while not stop.is_set():
                step(bus, i)
                i += 1
                t += 1.0 / rate
                stop.wait(max(0.0, t - time.monotonic()))

        th = threading.Thread(target=loop, daemon=True)
        th.start()
        try:
            yield
        finally:
            stop.set()
            th.join(5)


def _clock(bus: Bus, i: int) -> None:
    bus.publish(K.CLOCK, Clock(tick=i, sim_time=i * 0.05, wall_time=time.time(), mode="realtime",
                               tick_period=0.05))


def _joints(bus: Bus, i: int) -> None:
    bus.publish(K.JOINTS, JointState(tick=i, stamp=i * 0.1, names=["head_pan"], position=[0.5],
                                     velocity=[0.0], effort=[0.0]))


def test_echo_decodes_and_survives_malformed_payloads(stack: Stack) -> None:
    def step(bus: Bus, i: int) -> None:
        if i % 2 == 0:
            bus.publish_raw(bus.key(K.CLOCK), b"\x82\xa6schema\xacmotive/Clock\xa4tick\xa1x")
        else:
            _clock(bus, i)

    with publishing(stack, 20, step):
        out = run_motive(stack, "echo", "clock", "--count", "3", timeout=30)
    assert out.returncode == 0, out.stderr
    docs = [d for d in out.stdout.split("---\n") if d.strip()]
    assert len(docs) == 3
    ticks = [int(re.search(r"^tick: (\d+)$", d, re.M).group(1)) for d in docs]  # type: ignore[union-attr]
    assert all(t % 2 == 1 for t in ticks) and ticks == sorted(ticks)
    assert f"# {stack.ns}/{stack.robot}/clock (motive/Clock)" in docs[0]
    assert "mode: realtime" in docs[0]
    assert "rejected" in out.stderr and "at $.tick" in out.stderr and "motive/Clock" in out.stderr


def test_echo_summarizes_bytes(stack: Stack) -> None:
    from tests.cli.examples import example

    img = example(K.CAMERA_IMAGE.schema)
    img.data = bytes(320 * 240 * 3)

    with publishing(stack, 10, lambda bus, i: bus.publish(K.CAMERA_IMAGE, img, camera="head")):
        out = run_motive(stack, "echo", "sensors/camera/*/image", "--count", "1", timeout=30)
    assert out.returncode == 0, out.stderr
    assert "data: <230400 bytes>" in out.stdout and "camera/head/image" in out.stdout


def test_hz_measures_the_rate(stack: Stack) -> None:
    with publishing(stack, 20, _clock):
        out = run_motive(stack, "hz", "clock", "--duration", "2.6", timeout=30)
    assert out.returncode == 0, out.stderr
    rates = [float(x) for x in re.findall(r"average rate: ([\d.]+)", out.stdout)]
    assert rates, out.stdout
    assert rates[-1] == pytest.approx(20, rel=0.2)
    assert re.search(r"min: [\d.]+s max: [\d.]+s std dev: [\d.]+s window: \d+", out.stdout)


def test_topics_lists_keys_schemas_and_rates(stack: Stack) -> None:
    def step(bus: Bus, i: int) -> None:
        _clock(bus, i)
        if i % 2 == 0:
            _joints(bus, i)

    with publishing(stack, 20, step):
        out = run_motive(stack, "topics", "--duration", "2", timeout=30)
    assert out.returncode == 0, out.stderr
    rows = {line.split()[0]: line.split() for line in out.stdout.splitlines()[1:]}
    clock, joints = rows[f"{stack.ns}/{stack.robot}/clock"], rows[f"{stack.ns}/{stack.robot}/sensors/joints"]
    assert clock[1] == "motive/Clock" and joints[1] == "motive/JointState"
    assert float(clock[3]) == pytest.approx(20, rel=0.3)
    assert float(joints[3]) == pytest.approx(10, rel=0.3)
    assert int(joints[4]) > 50  # average bytes per sample


def test_pub_publishes_typed_messages_to_another_process(stack: Stack) -> None:
    got: list[GripperCommand] = []
    done = threading.Event()
    with stack.bus("sink") as bus:

        def on_cmd(item: object) -> None:
            got.append(item.msg)  # type: ignore[attr-defined]
            if len(got) >= 3:
                done.set()

        bus.subscribe(K.CMD_GRIPPER, on_cmd, side="right")
        time.sleep(0.2)
        out = run_motive(stack, "pub", "cmd/gripper/right", "{tick: 7, side: right, action: close}",
                         "--rate", "20", "--count", "3", timeout=30)
        assert out.returncode == 0, out.stderr
        assert done.wait(5), got
    assert all(isinstance(m, GripperCommand) and m.tick == 7 and m.action == "close" for m in got)
    assert bus.counters[bus.key(K.CMD_GRIPPER, side="right")].rejected == 0


def test_pub_rejects_a_message_that_does_not_fit(stack: Stack) -> None:
    out = run_motive(stack, "pub", "cmd/gripper/right", "{tick: soon, side: right, action: close}")
    assert out.returncode == 2
    assert "motive/GripperCommand" in out.stderr and "$.tick" in out.stderr
    out = run_motive(stack, "pub", "no/such/key", "{}")
    assert out.returncode == 2 and "not a concrete key" in out.stderr


def test_echo_exits_on_sigterm(stack: Stack) -> None:
    proc = subprocess.Popen([*MOTIVE, "echo", "clock"], env=stack.env, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE)
    time.sleep(1.0)
    proc.terminate()
    assert proc.wait(10) == 0


def test_topics_all_lists_unseen_contract_keys(stack: Stack) -> None:
    with publishing(stack, 20, _clock):
        out = run_motive(stack, "topics", "--duration", "1", "--all", timeout=30)
    assert out.returncode == 0, out.stderr
    rows = {line.split()[0]: line.split() for line in out.stdout.splitlines()[1:]}
    prefix = f"{stack.ns}/{stack.robot}"
    assert int(rows[f"{prefix}/clock"][2]) > 5
    assert rows[f"{prefix}/percept"][1:3] == ["motive/Percept", "0"]
    assert rows[f"{prefix}/sensors/gripper/{{side}}"][1] == "motive/GripperState"
