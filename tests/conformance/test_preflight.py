"""The check refuses to drive a robot side while a live executive ('policies') is on the bus."""

from __future__ import annotations

import sys

import pytest

from motive.testing import Stack

pytestmark = pytest.mark.multiprocess


def test_refuses_next_to_a_live_policies(stack: Stack) -> None:
    with stack.bus("policies") as bus:
        bus.declare_health("policies")
        proc = stack.start("conformance", [sys.executable, "-m", "motive", "conformance",
                                           "--first-clock-timeout", "2"])
        code = proc.popen.wait(60)
    out = proc.log()
    assert code == 1, out
    assert "FAIL  preflight" in out and "live 'policies'" in out, out
