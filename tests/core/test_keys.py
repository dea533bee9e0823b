"""Keys: one registry, parameters checked, concrete keys matched back to their definitions."""

from __future__ import annotations

import pytest

from motive import keys as K


def test_templates_are_unique() -> None:
    templates = [k.template for k in K.ALL_KEYS]
    assert len(templates) == len(set(templates))


def test_params_are_checked() -> None:
    ks = K.KeySpace("motive", "baxter")
    assert ks.key(K.GRIPPER, side="left") == "motive/baxter/sensors/gripper/left"
    assert ks.key(K.GRIPPER, side="*") == "motive/baxter/sensors/gripper/*"
    with pytest.raises(KeyError):
        ks.key(K.GRIPPER)
    with pytest.raises(KeyError):
        ks.key(K.CLOCK, side="left")
    with pytest.raises(ValueError):
        ks.key(K.GRIPPER, side="a/b")


@pytest.mark.parametrize("bad", ["", "a*", "a/b", "x y"])
def test_namespace_is_one_chunk(bad: str) -> None:
    with pytest.raises(ValueError):
        K.KeySpace(bad, "baxter")


def test_match_and_params_of() -> None:
    ks = K.KeySpace("n", "r")
    kd = ks.match("n/r/sensors/camera/ceiling/image")
    assert kd is K.CAMERA_IMAGE
    assert ks.params_of(kd, "n/r/sensors/camera/ceiling/image") == {"camera": "ceiling"}
    assert ks.match("n/other/clock") is None
    assert ks.match("n/r/nothing/here") is None


def test_robot_side_keys_are_sensors_and_clock() -> None:
    for kd in K.ROBOT_SIDE_KEYS:
        assert kd.template == "clock" or kd.template.startswith("sensors/")


def test_contract_page_lists_every_key_and_schema() -> None:
    from motive.cli.contract import CONTRACT, message_types

    page = CONTRACT.read_text()
    for kd in K.ALL_KEYS:
        shown = kd.template.replace("{", "<").replace("}", ">")
        if kd.template.startswith("ltm/"):
            assert "ltm/" in page
            continue
        assert f"`{shown}`" in page, f"docs/contract.md does not list key {shown}"
    for tp in message_types():
        assert f"`{tp.SCHEMA}`" in page, f"docs/contract.md does not describe {tp.SCHEMA}"
