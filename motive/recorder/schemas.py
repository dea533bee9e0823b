"""What the recorder writes next to each MessagePack channel: JSON views and their schemas.

Every recorded key gets two MCAP channels:

- the **wire** channel: topic = the Zenoh key, ``message_encoding`` ``msgpack``, the exact
  payload bytes that were on the bus (this is what ``motive play`` publishes back);
- the **view** channel: topic = ``json/<key>``, ``message_encoding`` ``json``, schema encoding
  ``jsonschema``, so Foxglove (or any JSON tool) can show the run. Images are written as
  ``foxglove.CompressedImage`` (rgb8 frames compressed to JPEG or PNG with OpenCV) and depth
  as ``foxglove.RawImage`` (``32FC1``) on ``json/<key>/depth``.

MessagePack is not one of the MCAP specification's well-known message encodings (ros1, cdr,
protobuf, flatbuffer, cbor, json); custom encodings are allowed, and the schema encoding
``""`` is reserved for self-describing data with an *empty* schema. So the wire channels
carry the same ``jsonschema`` schema record as their view channel (name ``motive/<Name>``):
it describes the same fields, with ``bytes`` fields being MessagePack ``bin`` on the wire and
base64 strings in JSON.
"""

from __future__ import annotations

import json
from typing import Any

import msgspec

from motive.messages import Image, Message

WIRE_ENCODING = "msgpack"
VIEW_ENCODING = "json"
SCHEMA_ENCODING = "jsonschema"
VIEW_PREFIX = "json/"

_TIME = {
    "type": "object",
    "title": "time",
    "properties": {
        "sec": {"type": "integer", "minimum": 0},
        "nsec": {"type": "integer", "minimum": 0, "maximum": 999999999},
    },
}

# The parts of Foxglove's well-known image schemas that we fill.
COMPRESSED_IMAGE_SCHEMA: dict[str, Any] = {
    "title": "foxglove.CompressedImage",
    "description": "A compressed image",
    "type": "object",
    "properties": {
        "timestamp": {**_TIME, "description": "Timestamp of image"},
        "frame_id": {"type": "string", "description": "Frame of the camera's optical centre"},
        "data": {"type": "string", "contentEncoding": "base64", "description": "Compressed image data"},
        "format": {"type": "string", "description": "Image format: jpeg or png"},
    },
    "required": ["timestamp", "frame_id", "data", "format"],
}

RAW_IMAGE_SCHEMA: dict[str, Any] = {
    "title": "foxglove.RawImage",
    "description": "A raw image",
    "type": "object",
    "properties": {
        "timestamp": {**_TIME, "description": "Timestamp of image"},
        "frame_id": {"type": "string"},
        "width": {"type": "integer", "minimum": 0},
        "height": {"type": "integer", "minimum": 0},
        "encoding": {"type": "string", "description": "32FC1: float32 metres"},
        "step": {"type": "integer", "minimum": 0},
        "data": {"type": "string", "contentEncoding": "base64"},
    },
    "required": ["timestamp", "frame_id", "width", "height", "encoding", "step", "data"],
}


def json_schema(schema_type: type[Message]) -> dict[str, Any]:
    """The JSON Schema of a motive message type with the object itself at the top level.

    msgspec puts every struct under ``$defs`` and a ``$ref`` at the top; viewers read the top
    level more readily, so the message's own definition is lifted there (nested structs stay
    in ``$defs``, where their ``#/$defs/...`` references still point).
    """
    doc = msgspec.json.schema(schema_type)
    defs = dict(doc.get("$defs", {}))
    ref = doc.get("$ref", "")
    name = ref.rsplit("/", 1)[-1] if ref.startswith("#/$defs/") else ""
    if not name or name not in defs:
        return doc
    top = dict(defs[name])
    top["title"] = schema_type.SCHEMA
    if any(k != name for k in defs):
        top["$defs"] = defs  # keep every def: a nested struct may refer back to this one
    return top


def json_schema_bytes(schema_type: type[Message]) -> bytes:
    """The JSON Schema of a motive message type, as MCAP schema data."""
    return json.dumps(json_schema(schema_type), sort_keys=True).encode()


def json_bytes(schema: dict[str, Any]) -> bytes:
    return json.dumps(schema, sort_keys=True).encode()


def view_topic(key: str) -> str:
    return VIEW_PREFIX + key


def _stamp(seconds: float) -> dict[str, int]:
    seconds = max(0.0, float(seconds))
    sec = int(seconds)
    return {"sec": sec, "nsec": min(999_999_999, int(round((seconds - sec) * 1e9)))}


_json = msgspec.json.Encoder()


def message_json(msg: Message) -> bytes:
    """A message as JSON (bytes fields as base64), matching :func:`json_schema_bytes`."""
    return _json.encode(msg)


def compress_image(img: Image, fmt: str = "jpeg", quality: int = 90) -> tuple[bytes, str] | None:
    """The colour frame as (compressed bytes, format), or None if it cannot be converted."""
    if img.encoding in ("jpeg", "png"):
        return img.data, img.encoding
    import cv2  # only the recorder process pays for OpenCV
    import numpy as np

    if img.encoding != "rgb8" or len(img.data) != img.width * img.height * 3:
        return None
    rgb = np.frombuffer(img.data, np.uint8).reshape(img.height, img.width, 3)
    bgr = cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR)
    if fmt == "png":
        ok, buf = cv2.imencode(".png", bgr, [cv2.IMWRITE_PNG_COMPRESSION, 1])
    else:
        ok, buf = cv2.imencode(".jpg", bgr, [cv2.IMWRITE_JPEG_QUALITY, quality])
        fmt = "jpeg"
    return (buf.tobytes(), fmt) if ok else None


def compressed_image_json(img: Image, fmt: str = "jpeg") -> bytes | None:
    """A foxglove.CompressedImage JSON message for a motive Image."""
    out = compress_image(img, fmt)
    if out is None:
        return None
    data, fmt = out
    return _json.encode(
        {"timestamp": _stamp(img.stamp), "frame_id": f"{img.camera}_optical", "data": data, "format": fmt}
    )


def depth_image_json(img: Image) -> bytes | None:
    """A foxglove.RawImage (32FC1) JSON message for the depth of a motive Image."""
    if img.depth_encoding != "32FC1" or len(img.depth) != img.width * img.height * 4:
        return None
    return _json.encode(
        {
            "timestamp": _stamp(img.stamp),
            "frame_id": f"{img.camera}_optical",
            "width": img.width,
            "height": img.height,
            "encoding": "32FC1",
            "step": img.width * 4,
            "data": img.depth,
        }
    )
