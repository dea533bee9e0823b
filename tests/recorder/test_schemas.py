"""The JSON views: every topic schema's JSON Schema is a top-level object that its messages fit."""

from __future__ import annotations

import json

import jsonschema
import msgspec
import pytest

from motive import keys as K
from motive.keys import QoS
from motive.recorder import schemas as S
from tests.cli.examples import example

TOPICS = sorted({kd.schema for kd in K.ALL_KEYS if kd.qos in (QoS.LATEST, QoS.RELIABLE) and kd.schema},
                key=lambda t: t.SCHEMA)


@pytest.mark.parametrize("schema_type", TOPICS, ids=lambda t: t.SCHEMA)
def test_view_of_every_topic_fits_its_json_schema(schema_type: type) -> None:
    js = json.loads(S.json_schema_bytes(schema_type))
    assert js["type"] == "object" and js["title"] == schema_type.SCHEMA
    jsonschema.Draft202012Validator.check_schema(js)
    doc = json.loads(S.message_json(example(schema_type)))
    jsonschema.validate(doc, js)
    bad = dict(doc)
    bad.pop(next(f for f in js["required"] if f != "schema"))
    with pytest.raises(jsonschema.ValidationError):
        jsonschema.validate(bad, js)


def test_image_views_fit_the_foxglove_schemas() -> None:
    import numpy as np

    from motive.messages import Image

    img = Image(tick=1, stamp=2.5, camera="head", width=4, height=2, encoding="rgb8",
                data=bytes(range(24)), depth_encoding="32FC1",
                depth=np.ones((2, 4), np.float32).tobytes())
    for fmt in ("jpeg", "png"):
        view = json.loads(S.compressed_image_json(img, fmt) or b"{}")
        jsonschema.validate(view, S.COMPRESSED_IMAGE_SCHEMA)
        assert view["format"] == fmt and view["timestamp"] == {"sec": 2, "nsec": 500000000}
    depth = json.loads(S.depth_image_json(img) or b"{}")
    jsonschema.validate(depth, S.RAW_IMAGE_SCHEMA)
    assert depth["step"] == 16
    assert S.compressed_image_json(msgspec.structs.replace(img, data=b"short")) is None
