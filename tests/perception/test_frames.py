"""Frames perception cannot use are counted and skipped with a reason; it never crashes."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
import pytest

from services.perception.config import Config
from services.perception.percept import FrameError, Inputs, PerceptionCore, decode_frame
from tests.perception.helpers import clock
from tests.perception.scenes import CEILING, HEAD, World


@pytest.fixture(scope="module")
def frames(tmp_path_factory):
    with World(tmp_path_factory.mktemp("w")) as w:
        w.brick("green_brick", 0.9, 0.0)
        w.area("storage_area", 0.55, -0.35)
        w.human("verifier", 1, 0.42)
        return w.render(CEILING, 0.7), w.render(HEAD, 0.7)


def _bad(frames):
    (img, info), (himg, hinfo) = frames
    small = info.__copy__()
    small.width, small.height = 160, 120
    yield "size_mismatch", img, small
    yield "corrupt", img.__copy__() if False else _with(img, data=img.data[:-7]), info
    yield "depth_size_mismatch", _with(img, depth=img.depth[:1000]), info
    yield "no_depth", _with(img, depth_encoding="", depth=b""), info
    yield "no_camera_info", img, None
    yield "corrupt", _with(img, encoding="jpeg", data=b"\xff\xd8 not a jpeg"), info
    nan = np.full((240, 320), np.nan, "<f4").tobytes()
    yield "corrupt", _with(img, depth=nan), info
    bad_info = info.__copy__()
    bad_info.fx = 0.0
    yield "bad_camera_info", img, bad_info


def _with(img, **kw):
    c = img.__copy__()
    for k, v in kw.items():
        setattr(c, k, v)
    return c


def test_each_bad_frame_has_its_reason(frames) -> None:
    for reason, img, info in _bad(frames):
        with pytest.raises(FrameError) as exc:
            decode_frame(img, info, True, 320, 240)
        assert exc.value.reason == reason, str(exc.value)
        assert "ceiling" in str(exc.value)


def test_wrong_size_against_config(frames) -> None:
    (img, info), _ = frames
    with pytest.raises(FrameError) as exc:
        decode_frame(img, info, True, 640, 480)
    assert exc.value.reason == "wrong_size"


def test_core_counts_skips_and_keeps_last_scene(frames) -> None:
    (img, info), (himg, hinfo) = frames
    core = PerceptionCore(Config())
    good = core.step(Inputs(clock=clock(0), ceiling=img, ceiling_info=info, head=himg, head_info=hinfo))
    assert good.stale == [] or set(good.stale) <= {"joints", "gripper_right", "range_right"}
    n = 0
    for k, (reason, bimg, binfo) in enumerate(_bad(frames), start=1):
        pc = core.step(Inputs(clock=clock(k), ceiling=bimg, ceiling_info=binfo, head=himg, head_info=hinfo))
        n += 1
        assert "ceiling" in pc.stale, reason
        assert [o.cls for o in pc.objects] == [o.cls for o in good.objects]  # last good scene kept
        assert pc.scalars["verifier_present"] == 1.0
    assert sum(v for k, v in core.errors.items() if k.startswith("ceiling:")) == n
    assert core.errors["ceiling:corrupt"] == 3


def test_png_and_jpeg_frames_decode(frames) -> None:
    (img, info), _ = frames
    rgb = np.frombuffer(img.data, np.uint8).reshape(240, 320, 3)
    ok, png = cv2.imencode(".png", cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR))
    out, depth = decode_frame(_with(img, encoding="png", data=png.tobytes()), info, True)
    assert np.array_equal(out, rgb) and depth.shape == (240, 320)


def test_head_bad_frame(frames, tmp_path: Path) -> None:
    (img, info), (himg, hinfo) = frames
    core = PerceptionCore(Config())
    pc = core.step(Inputs(clock=clock(0), ceiling=img, ceiling_info=info,
                          head=_with(himg, data=b"abc"), head_info=hinfo))
    assert "head" in pc.stale and pc.humans == [] and core.errors["head:corrupt"] == 1
