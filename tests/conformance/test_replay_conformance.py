"""A replay as a robot: `motive play --robot-side` serves the robot-side keys of the contract.

The robot-side keys of a run of the bridge (against the rosbridge test server) are recorded;
the bridge is stopped; the replay then passes the passive conformance check (clock, rates,
schemas) and fails the full one (a recording does not obey joint commands).
"""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

from motive.testing import REPO, Stack
from tests.baxter_bridge.rosbridge_server import RosbridgeServer

pytestmark = pytest.mark.multiprocess


def _check(stack: Stack, name: str, recording: Path, *flags: str) -> tuple[int, str]:
    check = stack.start(name, [sys.executable, "-m", "motive", "conformance", "--duration", "4",
                               "--first-clock-timeout", "60", *flags])
    play = stack.start(f"play-{name}", [sys.executable, "-m", "motive", "play", str(recording),
                                        "--robot-side"])
    code = check.popen.wait(120)
    stack.stop(f"play-{name}")
    return code, check.log() + play.log()[-1500:]


def test_replay_serves_the_robot_side(stack: Stack, tmp_path: Path) -> None:
    recording = tmp_path / "bridge.mcap"
    with RosbridgeServer() as server:
        stack.start_service("baxter_bridge", "--config", str(REPO / "tests/baxter_bridge/bridge_test.yaml"),
                            "--set", f"rosbridge_url={server.url}")
        stack.wait_alive(["baxter_bridge"], 30)
        rec = stack.start("record", [sys.executable, "-m", "motive", "record", "-o", str(recording),
                                     "--duration", "14", "clock", "sensors/**"])
        assert rec.popen.wait(60) == 0, rec.log()
        assert stack.stop("baxter_bridge") == 0
    # the robot side is gone; the replay is now the only publisher of the robot-side keys
    code, out = _check(stack, "passive", recording, "--passive")
    assert code == 0, out
    assert "PASS  key sensors/joints" in out and "PASS  key sensors/camera/ceiling/image" in out, out
    assert "PASS  clock.sequence" in out and "PASS  passive" in out, out
    code, out = _check(stack, "full", recording)
    assert code == 1, out
    assert "FAIL  joint_command" in out, out
