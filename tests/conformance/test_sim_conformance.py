"""The simulator passes `motive conformance` (multi-process: router, sim_baxter, the check)."""

from __future__ import annotations

import sys

import pytest

from motive.testing import REPO, Stack

pytestmark = pytest.mark.multiprocess


@pytest.mark.skipif(not (REPO / "services" / "sim_baxter" / "__main__.py").exists(),
                    reason="services/sim_baxter does not exist yet")
def test_sim_baxter_is_conformant(stack: Stack) -> None:
    # default config: in lockstep the sim starts once 'policies' is alive; the check declares
    # that token (it stands in for the executive), so it sees tick 0
    stack.start_service("sim_baxter")
    stack.wait_alive(["sim_baxter"], 60)
    proc = stack.start("conformance", [sys.executable, "-m", "motive", "conformance", "--duration", "5"])
    code = proc.popen.wait(240)
    out = proc.log()
    assert code == 0, out + "\n--- sim ---\n" + stack.procs["sim_baxter"].log()[-3000:]
    assert "clock: tick 0," in out, out
    for check in ("clock.lockstep", "clock.sequence", "clock.sim_time", "joint_command",
                  "gripper_command", "watchdog", "key sensors/joints", "key sensors/camera/head/image"):
        assert f"PASS  {check}" in out, out
    assert "watchdog" in stack.procs["sim_baxter"].log()  # the sim logged its watchdog trip
