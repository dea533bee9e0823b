"""Perception reads only the robot-side contract: no simulator imports, keys or state."""

from __future__ import annotations

import ast
from pathlib import Path

import services.perception as pkg

FORBIDDEN = ("sim_baxter", "sim/", "SIM_TRUTH", "SIM_EVENTS", "SIM_RESET", "SimTruth", "pybullet",
             "torch")


def _sources() -> list[Path]:
    root = Path(pkg.__file__).parent
    files = sorted(root.rglob("*"))
    return [f for f in files if f.is_file() and f.suffix in (".py", ".yaml", ".yml", ".json", ".toml")]


def test_package_source_never_names_the_simulator() -> None:
    files = _sources()
    assert len(files) >= 8
    hits = []
    for f in files:
        text = f.read_text()
        hits += [f"{f.name}: {word}" for word in FORBIDDEN if word in text]
    assert hits == []


def test_only_robot_side_and_own_keys_are_used() -> None:
    import motive.keys as K

    allowed = {"CAMERA_IMAGE", "CAMERA_INFO", "CLOCK", "GRIPPER", "JOINTS", "PERCEPT", "RANGE"}
    used = set()
    for f in _sources():
        if f.suffix != ".py":
            continue
        for node in ast.walk(ast.parse(f.read_text())):
            if isinstance(node, ast.ImportFrom) and node.module == "motive.keys":
                used |= {a.name for a in node.names}
            if isinstance(node, ast.Attribute) and isinstance(node.value, ast.Name) and node.value.id == "K":
                used.add(node.attr)
    assert used and used <= allowed, used - allowed
    for name in used:
        kd = getattr(K, name)
        assert kd.side in (K.Side.ROBOT, K.Side.COGNITIVE)
