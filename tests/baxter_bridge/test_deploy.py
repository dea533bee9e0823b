"""The real-Baxter deployment files: valid, and only the robot-side entry differs from the sim's."""

from __future__ import annotations

import msgspec

from motive import config as cfgmod
from motive.stack import REPO, load_stack
from services.baxter_bridge.config import BridgeConfig


def test_real_baxter_stack_changes_only_the_robot_side_entry() -> None:
    sim = load_stack(REPO / "deploy" / "stack.yaml")
    real = load_stack(REPO / "deploy" / "stack.real-baxter.yaml")
    assert (sim.bus, sim.router) == (real.bus, real.router)
    s = [msgspec.to_builtins(e) for e in sim.services]
    r = [msgspec.to_builtins(e) for e in real.services]
    assert len(s) == len(r)
    differ = [(a["service"], b["service"]) for a, b in zip(s, r, strict=True) if a != b]
    assert differ == [("sim_baxter", "baxter_bridge")]
    entry = next(e for e in real.services if e.service == "baxter_bridge")
    cfg = cfgmod.load(REPO / entry.config, BridgeConfig)
    assert {c.name for c in cfg.cameras} == {"head", "ceiling"}
    assert cfg.enable_on_start and cfg.disable_on_stop
