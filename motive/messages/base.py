"""The message base class, the codec and the decode error every receiver reports."""

from __future__ import annotations

from typing import Any, ClassVar

import msgspec


def _schema_name(class_name: str) -> str:
    return f"motive/{class_name}"


class Message(msgspec.Struct, kw_only=True, tag_field="schema", tag=_schema_name):
    """Base of every wire message.

    On the wire a message is a MessagePack map. Two fields are always present:
    ``schema`` (the schema name, ``"motive/<ClassName>"``) and ``v`` (its version).
    A schema that changes incompatibly bumps ``VERSION`` and redeclares ``v``'s default.
    """

    SCHEMA: ClassVar[str] = "motive/Message"
    VERSION: ClassVar[int] = 1

    v: int = 1


class DecodeError(ValueError):
    """A payload that does not fit the schema bound to its key.

    Carries the key it arrived on, the schema expected and the offending field
    (a JSONPath-like location such as ``$.objects[2].position``).
    """

    def __init__(self, key: str, schema: str, field: str, reason: str) -> None:
        self.key = key
        self.schema = schema
        self.field = field
        self.reason = reason
        super().__init__(f"bad payload on '{key}' for schema {schema} at {field}: {reason}")


_encoder = msgspec.msgpack.Encoder()
_decoders: dict[type, msgspec.msgpack.Decoder] = {}


def encode(msg: Message) -> bytes:
    """Encode a message to MessagePack bytes."""
    return _encoder.encode(msg)


def _decoder(schema_type: type[Message]) -> msgspec.msgpack.Decoder:
    dec = _decoders.get(schema_type)
    if dec is None:
        dec = msgspec.msgpack.Decoder(schema_type)
        _decoders[schema_type] = dec
    return dec


def decode(payload: bytes, schema_type: type[Message], key: str = "?") -> Any:
    """Decode and validate ``payload`` as ``schema_type``; raise DecodeError naming key, schema, field."""
    try:
        msg = _decoder(schema_type).decode(payload)
    except msgspec.ValidationError as exc:
        text = str(exc)
        if text.startswith("Object missing required field `schema`"):
            raise DecodeError(key, schema_type.SCHEMA, "$.schema", "missing schema name") from None
        field = "$"
        if " - at `" in text:
            text, _, loc = text.partition(" - at `")
            field = loc.rstrip("`")
        raise DecodeError(key, schema_type.SCHEMA, field, text) from None
    except msgspec.DecodeError as exc:
        raise DecodeError(key, schema_type.SCHEMA, "$", f"not MessagePack: {exc}") from None
    if msg.v > schema_type.VERSION:
        raise DecodeError(
            key, schema_type.SCHEMA, "$.v", f"version {msg.v} is newer than supported {schema_type.VERSION}"
        )
    return msg


def to_builtins(msg: Message) -> dict[str, Any]:
    """A message as plain Python (dicts, lists, numbers, bytes), as `msgpack.unpackb` would give."""
    return msgspec.to_builtins(msg, builtin_types=(bytes,))


def from_builtins(data: Any, schema_type: type[Message], key: str = "?") -> Any:
    """Build and validate a message from plain Python data (e.g. parsed YAML)."""
    if isinstance(data, dict):
        data = {"schema": schema_type.SCHEMA, **data}
    return decode(msgspec.msgpack.encode(data), schema_type, key)


def json_schema(schema_type: type[Message]) -> dict[str, Any]:
    """The JSON Schema of a message type (for MCAP JSON channels and docs)."""
    return msgspec.json.schema(schema_type)
