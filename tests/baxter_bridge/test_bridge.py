"""The bridge against the rosbridge protocol test server: `motive conformance` passes through it.

The server (tests/baxter_bridge/rosbridge_server.py) runs in this test process; the bridge,
the router and `motive conformance` are separate processes.
"""

from __future__ import annotations

import sys
import time
from collections.abc import Iterator
from pathlib import Path

import pytest

from motive.keys import CAMERA_INFO, CMD_GRIPPER, CMD_JOINTS, CMD_SAY, JOINTS
from motive.messages import GripperCommand, JointCommand, SayCommand
from motive.testing import Stack
from tests.baxter_bridge.rosbridge_server import RosbridgeServer

pytestmark = pytest.mark.multiprocess
CONFIG = str(Path(__file__).with_name("bridge_test.yaml"))


@pytest.fixture
def server() -> Iterator[RosbridgeServer]:
    with RosbridgeServer() as srv:
        yield srv


def start_bridge(stack: Stack, server: RosbridgeServer, *sets: str) -> None:
    args = ["--config", CONFIG, "--set", f"rosbridge_url={server.url}"]
    for s in sets:
        args += ["--set", s]
    stack.start_service("baxter_bridge", *args)
    stack.wait_alive(["baxter_bridge"], 30)


def conformance(stack: Stack, *extra: str, timeout: float = 150) -> tuple[int, str]:
    proc = stack.start("conformance", [sys.executable, "-m", "motive", "conformance", "--duration", "5", *extra])
    code = proc.popen.wait(timeout)
    return code, proc.log()


def test_conformance_passes_through_the_bridge(stack: Stack, server: RosbridgeServer) -> None:
    start_bridge(stack, server)
    code, out = conformance(stack)
    assert code == 0, out + stack.procs["baxter_bridge"].log()[-3000:]
    for check in ("clock.realtime", "joint_command", "gripper_command", "watchdog",
                  "key sensors/camera/ceiling/image", "key sensors/joints"):
        assert f"PASS  {check}" in out, out
    # the bridge enabled the robot, and the commands reached it as Baxter messages
    assert server.baxter.enable_history[:1] == [True]
    cmds = server.received["/robot/limb/right/joint_command"]
    assert {c["mode"] for c in cmds} == {1, 2}  # position moves and the watchdog's velocity command
    assert any(c["command"] == "go" for c in server.received["/robot/end_effector/right_gripper/command"])
    assert not server.errors, server.errors
    assert stack.stop("baxter_bridge") == 0
    assert server.baxter.enable_history[-1] is False  # safe-stop disabled the robot
    assert "safe-stop" in stack.procs["baxter_bridge"].log()


def test_conformance_fails_on_a_broken_robot_side(stack: Stack, server: RosbridgeServer) -> None:
    # a bridge whose watchdog never trips and whose joints come at half the contract rate
    start_bridge(stack, server, "watchdog_timeout=600", "sensor_rate_hz=5")
    code, out = conformance(stack)
    assert code == 1, out
    assert "FAIL  watchdog" in out and "FAIL  key sensors/joints" in out, out
    assert "PASS  joint_command" in out and "PASS  clock.sequence" in out, out


def test_bad_commands_are_rejected_and_the_bridge_lives(stack: Stack, server: RosbridgeServer) -> None:
    start_bridge(stack, server)
    with stack.bus("test") as bus:
        joints = bus.latest(JOINTS)
        assert joints.wait(10) is not None
        bus.publish(CMD_JOINTS, JointCommand(tick=0, limb="right", mode="position",
                                             names=["right_e1"], values=[3.5]), limb="right")
        bus.publish(CMD_JOINTS, JointCommand(tick=0, limb="left", mode="position",
                                             names=["left_s0"], values=[0.0]), limb="right")
        bus.publish_raw(bus.key(CMD_GRIPPER, side="right"), b"\x93not a map")
        bus.publish(CMD_SAY, SayCommand(tick=0, text="could you bring more bricks?", kind="help"))
        bus.publish(CMD_GRIPPER, GripperCommand(tick=0, side="right", action="close"), side="right")
        deadline = time.monotonic() + 10
        while time.monotonic() < deadline and not server.baxter.said:
            time.sleep(0.1)
        # the head pans, and the head camera's pose on the bus turns with it
        info = bus.latest(CAMERA_INFO, camera="head")
        bus.publish(CMD_JOINTS, JointCommand(tick=0, limb="head", mode="position",
                                             names=["head_pan"], values=[0.5]), limb="head")
        deadline = time.monotonic() + 15
        while time.monotonic() < deadline:
            msg = info.wait(2.0, after_seq=info.seq)
            if msg is not None and msg.pose.position[1] > 0.05:
                break
        assert 0.1 < server.baxter.head_pan <= 0.5 + 1e-6  # on its way to the target
        assert msg is not None and msg.pose.position[1] > 0.05, msg
    log = stack.procs["baxter_bridge"].log()
    assert server.baxter.said == ["could you bring more bricks?"]
    assert "outside limits" in log and "on the key of limb 'right'" in log, log[-2000:]
    assert "bad payload on" in log and "motive/GripperCommand" in log, log[-2000:]
    assert "/robot/limb/right/joint_command" not in server.received  # nothing unsafe was sent
    assert stack.procs["baxter_bridge"].alive()


def test_rosbridge_restart_sensors_stop_then_resume(stack: Stack) -> None:
    with RosbridgeServer() as first:
        port = first.port
        start_bridge(stack, first)
        with stack.bus("test") as bus:
            joints = bus.latest(JOINTS)
            assert joints.wait(10) is not None
            first.stop()  # rosbridge goes away
            time.sleep(2.5)  # > stale_after: the bridge stops republishing what it no longer gets
            seq = joints.seq
            assert joints.wait(1.5, after_seq=seq) is None, "stale joint states were republished"
            # a command while the link is down is not queued for later
            bus.publish(CMD_JOINTS, JointCommand(tick=0, limb="right", mode="position",
                                                 names=["right_w2"], values=[0.1]), limb="right")
            time.sleep(0.5)
            with RosbridgeServer(port=port) as second:
                assert joints.wait(30, after_seq=joints.seq) is not None, stack.procs["baxter_bridge"].log()[-3000:]
                # re-subscribed and re-advertised: commands flow again (the one given while
                # disconnected is re-sent as the limb's current target, not replayed stale)
                bus.publish(CMD_JOINTS, JointCommand(tick=1, limb="right", mode="position",
                                                     names=["right_w2"], values=[0.2]), limb="right")
                deadline = time.monotonic() + 10
                while time.monotonic() < deadline and not any(
                    c["command"] == [0.2] for c in second.received.get("/robot/limb/right/joint_command", [])
                ):
                    time.sleep(0.1)
                assert any(c["command"] == [0.2] for c in second.received["/robot/limb/right/joint_command"])
    log = stack.procs["baxter_bridge"].log()
    assert "connection lost" in log and "reconnected" in log, log[-3000:]
    assert stack.procs["baxter_bridge"].alive()
