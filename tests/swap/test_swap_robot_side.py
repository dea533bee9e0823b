"""Swap proof: the cognitive services run unchanged on three robot sides.

The cognitive processes of deploy/stack.yaml, with the same code and config (no flag differs), run
against (1) the simulator, (2) the Baxter bridge talking to the rosbridge protocol test
server and (3) a replay (`motive play --robot-side`) of the robot-side keys recorded in (1).
Only the robot-side process changes. In each case every cognitive service stays alive and
perception and motivation publish their state tick after tick.
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

import pytest

from motive.keys import CLOCK, MOTIVATION_STATE, PERCEPT
from motive.stack import load_stack, service_argv
from motive.testing import REPO, Stack, running_stack
from tests.baxter_bridge.rosbridge_server import RosbridgeServer

pytestmark = [pytest.mark.multiprocess, pytest.mark.slow]

# the cognitive side: the entries of deploy/stack.yaml that are not the robot side (whatever
# exists of them), started exactly as the stack file says, the same in every case
ROBOT_SIDE = {"sim_baxter", "baxter_bridge"}
ENTRIES = [e for e in load_stack(REPO / "deploy" / "stack.yaml").services
           if e.service not in ROBOT_SIDE and e.enabled
           and (REPO / "services" / e.service / "__main__.py").exists()]
COGNITIVE = [e.instance for e in ENTRIES]
SIM_ENTRY = next(e for e in load_stack(REPO / "deploy" / "stack.yaml").services if e.service == "sim_baxter")
BRIDGE_CONFIG = str(REPO / "tests" / "baxter_bridge" / "bridge_test.yaml")
TICKS = 4  # percepts and motivation states required in each case


def _start_cognitive(stack: Stack) -> None:
    for entry in ENTRIES:
        stack.start(entry.instance, service_argv(entry))
    stack.wait_alive(COGNITIVE, 120)


def _observe(stack: Stack, case: str, timeout: float = 120.0) -> dict[str, list]:
    """Ticks of the percepts and motivation states seen; fails with the logs if too few."""
    got: dict[str, list] = {"percept": [], "motivation": [], "stale": []}
    with stack.bus("swap-test") as bus:
        percepts, states = bus.inbox(PERCEPT), bus.inbox(MOTIVATION_STATE)
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline and (
            len(got["percept"]) < TICKS or len(got["motivation"]) < TICKS
        ):
            p = percepts.get(timeout=0.2)
            if p is not None:
                got["percept"].append(p.msg.tick)
                got["stale"].append(sorted(p.msg.stale))
            for s in states.drain():
                got["motivation"].append(s.msg.tick)
    dead = [n for n in COGNITIVE if not stack.procs[n].alive()]
    if dead or len(got["percept"]) < TICKS or len(got["motivation"]) < TICKS:
        logs = "\n".join(f"--- {n} ---\n{p.log()[-2500:]}" for n, p in stack.procs.items())
        pytest.fail(f"{case}: got {got}, dead {dead}\n{logs}")
    return got


def _stop_all(stack: Stack, case: str) -> None:
    codes = {n: stack.stop(n) for n in reversed(COGNITIVE)}
    bad = {n: c for n, c in codes.items() if c != 0}
    assert not bad, f"{case}: exit codes {bad}"


@pytest.mark.skipif("perception" not in COGNITIVE or "motivation" not in COGNITIVE,
                    reason="perception and motivation are needed for the swap proof")
@pytest.mark.skipif(not (REPO / "services" / "sim_baxter" / "__main__.py").exists(),
                    reason="services/sim_baxter does not exist yet")
def test_same_cognitive_side_on_sim_bridge_and_replay(tmp_path: Path) -> None:
    recording = tmp_path / "sim_robot_side.mcap"
    results = {}

    # 1. the simulator (lockstep; policies acknowledges), recorded for case 3
    with running_stack(tmp_path / "sim") as stack:
        stack.start("sim_baxter", service_argv(SIM_ENTRY))  # the stack file's sim entry
        stack.wait_alive(["sim_baxter"], 60)
        stack.start("record", [sys.executable, "-m", "motive", "record", "-o", str(recording),
                               "clock", "sensors/**"])
        _start_cognitive(stack)
        results["sim"] = _observe(stack, "sim")
        with stack.bus("swap-test") as bus:  # record well beyond what the replay case observes
            clock = bus.latest(CLOCK)
            deadline = time.monotonic() + 120
            while time.monotonic() < deadline:
                c = clock.wait(1.0, after_seq=clock.seq)
                if c is not None and c.tick >= 3 * TICKS:
                    break
        assert stack.stop("record") == 0
        assert stack.procs["sim_baxter"].alive()
        _stop_all(stack, "sim")

    # 2. the Baxter bridge, over rosbridge, to the protocol test server (realtime)
    with RosbridgeServer() as server, running_stack(tmp_path / "bridge") as stack:
        stack.start_service("baxter_bridge", "--config", BRIDGE_CONFIG, "--set", f"rosbridge_url={server.url}")
        stack.wait_alive(["baxter_bridge"], 30)
        _start_cognitive(stack)
        results["bridge"] = _observe(stack, "bridge")
        assert stack.procs["baxter_bridge"].alive()
        _stop_all(stack, "bridge")

    # 3. a replay of the robot-side keys recorded in case 1, into this stack's namespace
    assert recording.stat().st_size > 0
    with running_stack(tmp_path / "replay") as stack:
        _start_cognitive(stack)
        stack.start("play", [sys.executable, "-m", "motive", "play", str(recording), "--robot-side", "--loop"])
        results["replay"] = _observe(stack, "replay")
        assert stack.procs["play"].alive()
        _stop_all(stack, "replay")

    for case, got in results.items():
        print(f"{case}: percept ticks {got['percept']}, motivation ticks {got['motivation']}, "
              f"stale sources of the last percept {got['stale'][-1]}")
        # perception used the robot side's proprioception and cameras in every case
        assert got["stale"][-1] == [], (case, got)
