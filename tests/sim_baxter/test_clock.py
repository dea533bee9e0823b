"""Lockstep reproducibility, stalls, the watchdog, bad commands and SIGTERM (multi-process)."""

from __future__ import annotations

import math
import time

import msgspec
import pytest

from motive import keys as K
from motive.messages import JointCommand, SimResetRequest, encode
from tests.sim_baxter.helpers import Driver, start_sim

pytestmark = pytest.mark.multiprocess


def _run(drv: Driver, n: int) -> list:
    out = []
    for i in range(n):
        drv.arm(["right_s0", "right_e1"], [-0.2 + 0.05 * i, 1.5], speed=0.4)
        drv.gripper("close" if i % 2 else "open")
        t = msgspec.to_builtins(drv.step())
        t.pop("tick"), t.pop("sim_time")  # the clock keeps counting across resets
        out.append(t)
    return out


def test_lockstep_same_seed_same_truth(stack) -> None:
    start_sim(stack, "ack_from=[test]", "cameras=false", "seed=7")
    with stack.bus("test") as bus:
        drv = Driver(bus)
        if drv.first() == 0:
            drv.step()  # as if tick 0 was missed: one tick integrated without commands
        a = _run(drv, 4)
        # reset with the same seed: the same sequence; with another seed: other positions
        assert bus.query(K.SIM_RESET, SimResetRequest(seed=7), timeout=20).ok
        drv.step()  # the reset world's first tick (not integrated)
        drv.step()  # one tick without commands, as in run a
        b = _run(drv, 4)
        assert bus.query(K.SIM_RESET, SimResetRequest(seed=8), timeout=20).seed == 8
        drv.step(2)
        c = _run(drv, 1)
    assert len(a) == len(b) == 4
    assert a == b
    pos = lambda run: [o["position"] for o in run[0]["objects"]]  # noqa: E731
    assert pos(a) != pos(c)
    assert stack.stop("sim_baxter") == 0


def test_tick_0_waits_for_the_services_it_starts_after(stack) -> None:
    start_sim(stack, "ack_from=[test]", "start_after=[late]", "cameras=false")
    with stack.bus("test") as bus:
        clock = bus.inbox(K.CLOCK, 100)
        Driver(bus)  # the acknowledger is alive, "late" is not yet
        assert clock.get(2.0) is None, "tick 0 came before every service listened"
        bus.declare_health("late")
        first = clock.get(10)
        assert first is not None and first.msg.tick == 0
    assert stack.stop("sim_baxter") == 0


def test_missing_ack_is_a_logged_stall_not_a_hang(stack) -> None:
    start_sim(stack, "ack_from=[ghost]", "ack_timeout=0.3", "cameras=false")
    with stack.bus("test") as bus:
        clock = bus.inbox(K.CLOCK, 100)
        events = bus.inbox(K.SIM_EVENTS, 100)
        first = clock.get(10)
        assert first is not None
        second = clock.get(5)
        assert second is not None and second.msg.tick == first.msg.tick + 1
        assert any(e.msg.kind == "stall" for e in events.drain() + [events.get(2)] if e)
    assert "stall: no ClockAck" in stack.procs["sim_baxter"].log()
    assert stack.stop("sim_baxter") == 0


def test_watchdog_holds_the_arms(stack) -> None:
    start_sim(stack, "ack_from=[test]", "cameras=false", "watchdog_timeout=2.0")
    with stack.bus("test") as bus:
        drv = Driver(bus)
        drv.first()
        drv.arm(["right_s0"], [0.3], mode="velocity")  # keeps turning until told otherwise
        drv.step()
        q1 = drv.q()["right_s0"]
        drv.step()
        assert drv.q()["right_s0"] - q1 > 0.2  # moving at 0.3 rad/s
        drv.step(2)  # 2 s of robot time without a command: safe state
        assert "watchdog" in drv.kinds()
        q2 = drv.q()["right_s0"]
        drv.step(2)
        assert abs(drv.q()["right_s0"] - q2) < 0.01
        assert max(abs(v) for v in drv.joints.get().velocity) < 0.05
    assert "watchdog: no joint command" in stack.procs["sim_baxter"].log()
    assert stack.stop("sim_baxter") == 0


def test_bad_commands_are_rejected_and_the_sim_keeps_running(stack) -> None:
    start_sim(stack, "ack_from=[test]", "cameras=false")
    with stack.bus("test") as bus:
        drv = Driver(bus)
        drv.first()
        drv.step()
        before = drv.q()
        bad = [
            ("right", JointCommand(tick=0, limb="right", mode="position", names=["right_x9"], values=[0.0])),
            ("right", JointCommand(tick=0, limb="right", mode="position", names=["right_s0"], values=[math.nan])),
            ("right", JointCommand(tick=0, limb="right", mode="position", names=["right_s1"], values=[2.0])),
            ("right", JointCommand(tick=0, limb="right", mode="velocity", names=["right_s1"], values=[9.0])),
            ("right", JointCommand(tick=0, limb="left", mode="position", names=["left_s0"], values=[0.1])),
            ("head", JointCommand(tick=0, limb="head", mode="position", names=["right_s0"], values=[0.1])),
        ]
        for limb, cmd in bad:
            bus.publish(K.CMD_JOINTS, cmd, limb=limb)
        bus.publish_raw(bus.key(K.CMD_JOINTS, limb="right"), b"\x93\x01\x02\x03")  # not a map
        bus.publish_raw(bus.key(K.CMD_JOINTS, limb="right"),
                        encode(JointCommand(tick=0, limb="right", mode="position", names=[], values=[]))[:-3])
        drv.step(2)
        rejected = [e for e in drv.drain_events() if e.kind == "command_rejected"]
        reasons = " | ".join(str(e.detail["reason"]) for e in rejected)
        assert len(rejected) == len(bad), reasons
        for word in ("unknown joint", "not finite", "outside limits", "velocity limit", "on the key of limb"):
            assert word in reasons, (word, reasons)
        after = drv.q()
        assert all(abs(after[n] - before[n]) < 0.01 for n in before if n.startswith(("right_", "left_")))
        # still alive and obeying
        drv.arm(["right_s0"], [0.0], speed=1.0)
        drv.step(2)
        assert abs(drv.q()["right_s0"]) < 0.01
    log = stack.procs["sim_baxter"].log()
    assert log.count("rejected") >= len(bad) + 2, log[-3000:]
    assert stack.stop("sim_baxter") == 0


def test_sigterm_exits_promptly(stack) -> None:
    start_sim(stack, "mode=realtime")
    t0 = time.monotonic()
    assert stack.stop("sim_baxter", timeout=5) == 0
    assert time.monotonic() - t0 < 3.0


def test_a_bad_scenario_file_stops_the_start_naming_the_field(stack, tmp_path) -> None:
    bad = tmp_path / "bad.yaml"
    bad.write_text("name: bad\nobjects:\n  - {name: g, cls: green_brick, xy: [0.7]}\n")
    proc = stack.start_service("sim_baxter", "--set", f"scenario={bad}")
    assert proc.popen.wait(30) != 0
    assert "bad.yaml: $.objects[0].xy" in proc.log(), proc.log()[-2000:]
