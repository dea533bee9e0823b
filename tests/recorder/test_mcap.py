"""A recording is valid MCAP: CRCs check, chunked zstd, indexed; JSON views carry a jsonschema."""

from __future__ import annotations

import base64
import json
import time
from pathlib import Path

import cv2
import jsonschema
import numpy as np
import pytest
from mcap.reader import make_reader

from motive import keys as K
from motive.messages import Clock, Image, JointState, Percept, decode
from motive.recorder import Recorder, format_info, read_info
from motive.testing import Stack

pytestmark = pytest.mark.multiprocess


def _image(tick: int) -> Image:
    rng = np.random.default_rng(tick)
    rgb = np.zeros((240, 320, 3), np.uint8)
    rgb[60:180, 80:240] = (30, 160, 60)  # a green brick, easy to find after JPEG
    rgb[:10] = rng.integers(0, 255, (10, 320, 3), dtype=np.uint8)
    depth = np.full((240, 320), 1.25, np.float32)
    return Image(tick=tick, stamp=tick * 1.0, camera="ceiling", width=320, height=240,
                 encoding="rgb8", data=rgb.tobytes(), depth_encoding="32FC1", depth=depth.tobytes())


def _record(stack: Stack, out: Path) -> list[tuple[str, bytes]]:
    sent: list[tuple[str, bytes]] = []
    from motive.messages import encode

    with stack.bus("rec") as rbus, Recorder(rbus, out) as rec, stack.bus("pub") as bus:
        time.sleep(0.3)  # the recorder's subscription reaches the router
        for i in range(5):
            msgs = [
                (K.CLOCK, Clock(tick=i, sim_time=float(i), wall_time=time.time(), mode="lockstep",
                                tick_period=1.0), {}),
                (K.JOINTS, JointState(tick=i, stamp=float(i), names=["right_s0", "right_s1"],
                                      position=[0.1 * i, -0.2], velocity=[0.0, 0.0],
                                      effort=[0.5, 0.25]), {}),
                (K.CAMERA_IMAGE, _image(i), {"camera": "ceiling"}),
                (K.PERCEPT, Percept(tick=i, stamp=float(i), scalars={"light": 0.5},
                                    objects=[], humans=[]), {}),
            ]
            for kd, msg, params in msgs:
                bus.publish(kd, msg, **params)
                sent.append((bus.key(kd, **params), encode(msg)))
            time.sleep(0.05)
        deadline = time.monotonic() + 10
        while rec.stats.received < len(sent) and time.monotonic() < deadline:
            time.sleep(0.05)
    assert rec.stats.dropped == 0 and rec.stats.rejected == 0 and rec.stats.errors == 0
    return sent


def test_recording_validates_crcs_and_json_views_have_jsonschema(stack: Stack, tmp_path: Path) -> None:
    out = tmp_path / "run.mcap"
    sent = _record(stack, out)

    with open(out, "rb") as f:
        reader = make_reader(f, validate_crcs=True)
        summary = reader.get_summary()
        assert summary is not None and summary.chunk_indexes, "not chunked"
        assert {ci.compression for ci in summary.chunk_indexes} == {"zstd"}
        assert summary.statistics is not None
        assert summary.statistics.message_count > len(sent)
        assert summary.chunk_indexes[0].message_index_offsets, "no message indexes"
        wire: list[tuple[str, bytes]] = []
        views: dict[str, list[dict]] = {}
        for schema, ch, msg in reader.iter_messages(log_time_order=True):
            if ch.message_encoding == "msgpack":
                wire.append((ch.metadata["key"], msg.data))
                assert msg.publish_time > 0 and msg.log_time > 0
                continue
            assert ch.message_encoding == "json"
            assert schema is not None and schema.encoding == "jsonschema", ch.topic
            js = json.loads(schema.data)
            doc = json.loads(msg.data)
            jsonschema.validate(doc, js)  # every view message fits its schema
            views.setdefault(ch.topic, []).append(doc)
    # the wire channels hold exactly what was published, in order per key; a latest key
    # (best effort, drops under congestion) may miss samples but never reorders them
    for key in {k for k, _ in sent}:
        got, want = [p for k, p in wire if k == key], [p for k, p in sent if k == key]
        if K.JOINTS.template in key or "image" in key:
            it = iter(want)
            assert got and all(any(p == q for q in it) for p in got), key
        else:
            assert got == want, key
    prefix = f"{stack.ns}/{stack.robot}"
    joints = views[f"json/{prefix}/sensors/joints"]
    assert all(d["position"][0] == pytest.approx(0.1 * d["tick"]) for d in joints)
    img = views[f"json/{prefix}/sensors/camera/ceiling/image"][-1]
    assert img["format"] == "jpeg" and img["frame_id"] == "ceiling_optical"
    assert img["timestamp"]["sec"] in range(5) and img["timestamp"]["nsec"] == 0
    frame = cv2.imdecode(np.frombuffer(base64.b64decode(img["data"]), np.uint8), cv2.IMREAD_COLOR)
    assert frame.shape == (240, 320, 3)
    b, g, r = frame[120, 160]
    assert abs(int(r) - 30) < 12 and abs(int(g) - 160) < 12 and abs(int(b) - 60) < 12
    depth = views[f"json/{prefix}/sensors/camera/ceiling/image/depth"][0]
    assert depth["encoding"] == "32FC1" and depth["step"] == 320 * 4
    assert np.allclose(np.frombuffer(base64.b64decode(depth["data"]), np.float32), 1.25)

    info = read_info(out)
    assert info.messages == summary.statistics.message_count
    assert info.metadata["motive.recorder_stats"]["dropped"] == "0"
    text = format_info(info)
    assert f"{prefix}/sensors/joints" in text and "motive/JointState (jsonschema)" in text


def test_corrupted_file_fails_crc_validation(stack: Stack, tmp_path: Path) -> None:
    out = tmp_path / "run.mcap"
    _record(stack, out)
    data = bytearray(out.read_bytes())
    summary_start = len(data) // 2
    data[summary_start] ^= 0xFF  # flip a byte inside a chunk
    bad = tmp_path / "bad.mcap"
    bad.write_bytes(bytes(data))
    with open(bad, "rb") as f, pytest.raises(Exception):  # noqa: B017, PT011 - any reader error
        for _ in make_reader(f, validate_crcs=True).iter_messages():
            pass


def test_bad_payload_is_counted_and_recording_goes_on(stack: Stack, tmp_path: Path) -> None:
    out = tmp_path / "run.mcap"
    with stack.bus("rec") as rbus, Recorder(rbus, out) as rec, stack.bus("pub") as bus:
        time.sleep(0.3)
        key = bus.key(K.CLOCK)
        bus.publish_raw(key, b"\xc1 not msgpack")
        bus.publish_raw(key, b"\x82\xa6schema\xacmotive/Clock\xa4tick\xa1x")
        for i in range(3):
            bus.publish(K.CLOCK, Clock(tick=i, sim_time=0.0, wall_time=0.0, mode="realtime",
                                       tick_period=1.0))
        deadline = time.monotonic() + 10
        while rec.stats.written < 5 and time.monotonic() < deadline:
            time.sleep(0.05)
    assert rec.stats.rejected == 2 and rec.stats.written == 5
    with open(out, "rb") as f:
        msgs = [(ch.topic, m.data) for _s, ch, m in make_reader(f, validate_crcs=True).iter_messages()]
    views = [json.loads(d)["tick"] for t, d in msgs if t.startswith("json/")]
    assert views == [0, 1, 2]  # bad payloads have no view, the wire keeps all five
    wire = [d for t, d in msgs if not t.startswith("json/")]
    assert len(wire) == 5 and decode(wire[2], Clock).tick == 0
