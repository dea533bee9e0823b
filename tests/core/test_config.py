"""Config loading: errors name the file and the field."""

from __future__ import annotations

from pathlib import Path

import pytest

from motive import config as cfgmod
from motive.bus import BusConfig
from motive.stack import load_stack


def test_bad_field_is_named(tmp_path: Path) -> None:
    p = tmp_path / "bus.yaml"
    p.write_text("mode: warp\n")
    with pytest.raises(cfgmod.ConfigError) as err:
        cfgmod.load(p, BusConfig)
    assert str(p) in str(err.value) and "$.mode" in str(err.value)


def test_unknown_field_is_rejected(tmp_path: Path) -> None:
    p = tmp_path / "bus.toml"
    p.write_text('nss = "x"\n')
    with pytest.raises(cfgmod.ConfigError) as err:
        cfgmod.load(p, BusConfig)
    assert "nss" in str(err.value)


def test_syntax_error_is_reported(tmp_path: Path) -> None:
    p = tmp_path / "bad.yaml"
    p.write_text("a: [1, 2\n")
    with pytest.raises(cfgmod.ConfigError):
        cfgmod.read_file(p)


def test_overrides() -> None:
    data: dict = {"a": {"b": 1}}
    cfgmod.apply_override(data, "a.b=2.5")
    cfgmod.apply_override(data, "c=[1, 2]")
    assert data == {"a": {"b": 2.5}, "c": [1, 2]}


def test_stack_rejects_unknown_service(tmp_path: Path) -> None:
    p = tmp_path / "stack.yaml"
    p.write_text("services:\n  - service: percepton\n")
    with pytest.raises(cfgmod.ConfigError) as err:
        load_stack(p)
    assert "$.services[0].service" in str(err.value) and "perception" in str(err.value)


def test_default_stack_is_valid() -> None:
    from motive.stack import DEFAULT_STACK

    stack = load_stack(DEFAULT_STACK)
    assert {e.service for e in stack.services} >= {"sim_baxter", "perception", "motivation", "ltm", "policies"}
