"""A valid example of every wire schema, built from its type annotations (no hand-written data)."""

from __future__ import annotations

from typing import Any

import msgspec

from motive.messages import Message


def _value(t: msgspec.inspect.Type, depth: int = 0) -> Any:
    ins = msgspec.inspect
    if isinstance(t, ins.BoolType):
        return True
    if isinstance(t, ins.IntType):
        return 3
    if isinstance(t, ins.FloatType):
        return 0.25
    if isinstance(t, ins.StrType):
        return "example"
    if isinstance(t, ins.BytesType):
        return b"\x00\x01\x02"
    if isinstance(t, ins.LiteralType):
        return t.values[0]
    if isinstance(t, ins.ListType | ins.VarTupleType):
        return [_value(t.item_type, depth + 1)]
    if isinstance(t, ins.DictType):
        return {"k": _value(t.value_type, depth + 1)}
    if isinstance(t, ins.UnionType):
        return _value(t.types[0], depth)
    if isinstance(t, ins.StructType):
        return example(t.cls)
    raise TypeError(f"no example for {t!r}")


def example(schema_type: type[Message]) -> Any:
    """An instance of ``schema_type`` with every field set (required and optional)."""
    info = msgspec.inspect.type_info(schema_type)
    assert isinstance(info, msgspec.inspect.StructType)
    kwargs = {f.name: _value(f.type) for f in info.fields if f.name != "v"}
    return schema_type(**kwargs)
