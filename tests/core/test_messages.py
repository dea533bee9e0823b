"""Messages: MessagePack round trip, plain-msgpack readability, validation errors."""

from __future__ import annotations

import msgpack
import pytest

from motive.cli.contract import message_types
from motive.messages import (
    Clock,
    DecodeError,
    Image,
    JointState,
    Percept,
    decode,
    encode,
    from_builtins,
)


def test_every_schema_is_named_after_its_class() -> None:
    for tp in message_types():
        assert f"motive/{tp.__name__}" == tp.SCHEMA
        assert tp.__struct_config__.tag == tp.SCHEMA


def test_round_trip_and_plain_msgpack() -> None:
    js = JointState(tick=4, stamp=0.4, names=["right_s0"], position=[0.1], velocity=[0.0], effort=[1.5])
    raw = encode(js)
    assert decode(raw, JointState, "k") == js
    plain = msgpack.unpackb(raw)
    assert plain["schema"] == "motive/JointState" and plain["v"] == 1
    assert plain["position"] == [0.1]


def test_bytes_stay_bytes_for_plain_msgpack() -> None:
    img = Image(tick=1, stamp=1.0, camera="head", width=2, height=1, encoding="rgb8", data=b"\x00" * 6)
    assert msgpack.unpackb(encode(img))["data"] == b"\x00" * 6


@pytest.mark.parametrize(
    ("payload", "field"),
    [
        (msgpack.packb({"schema": "motive/Clock", "v": 1, "tick": "x", "sim_time": 0.0,
                        "wall_time": 0.0, "mode": "lockstep", "tick_period": 1.0}), "$.tick"),
        (msgpack.packb({"schema": "motive/Clock", "v": 1, "tick": 1, "sim_time": 0.0,
                        "wall_time": 0.0, "mode": "warp", "tick_period": 1.0}), "$.mode"),
        (msgpack.packb({"schema": "motive/JointState", "v": 1}), "$.schema"),
        (msgpack.packb({"schema": "motive/Clock", "v": 9, "tick": 1, "sim_time": 0.0,
                        "wall_time": 0.0, "mode": "lockstep", "tick_period": 1.0}), "$.v"),
        (b"\xc1\xc1", "$"),
        (msgpack.packb([1, 2, 3]), "$"),
    ],
)
def test_decode_errors_name_key_schema_and_field(payload: bytes, field: str) -> None:
    with pytest.raises(DecodeError) as err:
        decode(payload, Clock, "ns/r/clock")
    assert err.value.key == "ns/r/clock"
    assert err.value.schema == "motive/Clock"
    assert err.value.field == field
    assert "ns/r/clock" in str(err.value) and "motive/Clock" in str(err.value)


def test_unknown_fields_are_ignored_for_forward_compatibility() -> None:
    raw = msgpack.packb({"schema": "motive/ClockAck", "v": 1, "tick": 2, "service": "p", "extra": 1})
    assert decode(raw, __import__("motive.messages", fromlist=["ClockAck"]).ClockAck).tick == 2


def test_from_builtins_validates_nested() -> None:
    p = from_builtins({"tick": 1, "stamp": 0.0, "scalars": {"light": 0.5}, "objects": [], "humans": []}, Percept)
    assert p.scalars["light"] == 0.5
    with pytest.raises(DecodeError) as err:
        from_builtins({"tick": 1, "stamp": 0.0, "scalars": {"light": "dark"}, "objects": [], "humans": []}, Percept)
    assert err.value.field == "$.scalars[...]" or err.value.field.startswith("$.scalars")
