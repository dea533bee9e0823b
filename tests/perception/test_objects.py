"""Colour segmentation, blobs and 3D positions on rendered ceiling frames."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from services.perception.config import ObjectsConfig
from services.perception.objects import CameraModel, ObjectDetector
from tests.perception.helpers import perceive
from tests.perception.scenes import CEILING, TABLE_Z, World, match, random_scene


def _every_class(w: World) -> None:
    w.area("storage_area", 0.55, -0.35)
    w.area("assembly_area", 0.55, 0.1, half=(0.07, 0.07))
    w.basket(1.05, -0.4)
    w.brick("green_brick", 0.85, 0.0, yaw=0.4)
    w.brick("orange_brick", 0.95, 0.2)
    w.box("button", (0.025, 0.025, 0.015), (0.8, 0.35, TABLE_Z + 0.015))
    w.box("box", (0.011, 0.011, 0.015), (1.05, 0.05, TABLE_Z + 0.015))


@pytest.mark.parametrize("level", [1.0, 0.45, 0.1, 0.02])
def test_every_class_found_and_placed_at_every_light_level(tmp_path: Path, level: float) -> None:
    with World(tmp_path) as w:
        _every_class(w)
        pc, _ = perceive(w, level, head=False)
        m = match(pc.objects, w.truth)
    assert m.fp == 0 and m.fn == 0, (m.misses, m.extras)
    assert max(m.errors) < 0.015


def test_sizes_and_pixels(tmp_path: Path) -> None:
    with World(tmp_path) as w:
        w.brick("green_brick", 0.85, 0.0)
        w.area("storage_area", 0.55, -0.35)
        pc, _ = perceive(w, head=False)
    by = {o.cls: o for o in pc.objects}
    assert by["green_brick"].size == pytest.approx([0.04, 0.04, 0.04], abs=0.008)
    assert by["storage_area"].size[:2] == pytest.approx([0.2, 0.2], abs=0.01)
    assert by["storage_area"].size[2] == 0.0
    assert by["green_brick"].pixels > 60


def test_red_robot_part_above_the_table_is_not_a_storage_area(tmp_path: Path) -> None:
    with World(tmp_path) as w:
        w.area("storage_area", 0.55, -0.35)
        # an upper arm of Baxter's red (0.62, 0.10, 0.10) 30 cm over the table, partly over the area
        w.box("storage_area", (0.12, 0.03, 0.03), (0.62, -0.27, TABLE_Z + 0.25), rgb=(158, 26, 26), truth=False)
        pc, _ = perceive(w, head=False)
        m = match(pc.objects, w.truth)
    areas = [o for o in pc.objects if o.cls == "storage_area"]
    assert len(areas) == 1 and m.fp == 0 and m.fn == 0, (m.misses, m.extras)


def test_noise_and_tiny_specks_are_not_objects(tmp_path: Path) -> None:
    with World(tmp_path) as w:
        w.brick("green_brick", 0.85, 0.0)
        img, info = w.render(CEILING, 0.7)
    rgb = np.frombuffer(img.data, np.uint8).reshape(240, 320, 3).copy()
    rng = np.random.default_rng(0)
    noisy = np.clip(rgb.astype(int) + rng.normal(0, 6, rgb.shape), 0, 255).astype(np.uint8)
    noisy[10:12, 10:12] = (240, 130, 20)  # a 4-pixel orange speck
    depth = np.frombuffer(img.depth, "<f4").reshape(240, 320)
    det = ObjectDetector(ObjectsConfig())
    blobs, _ = det.detect(noisy, depth, CameraModel.from_info(info))
    assert [b.cls for b in blobs] == ["green_brick"]


def test_back_projection_round_trip(tmp_path: Path) -> None:
    with World(tmp_path) as w:
        _, info = w.render(CEILING, 0.5)
    cam = CameraModel.from_info(info)
    for pt in ([0.8, -0.05, TABLE_Z], [1.0, 0.3, -0.1], [0.6, -0.4, TABLE_Z]):
        u, v, d = cam.project(np.array(pt))
        ray = cam.rays[int(round(v)), int(round(u))]
        back = cam.t + ray * d
        assert np.linalg.norm(back - pt) < 0.005  # within one pixel at 1 m


def test_seeded_scenes_precision_recall(tmp_path: Path) -> None:
    total = None
    for seed in range(4):
        with World(tmp_path) as w:
            random_scene(w, seed)
            pc, _ = perceive(w, 0.6, head=False)
            m = match(pc.objects, w.truth)
        if total is None:
            total = m
        else:
            total.add(m)
    assert total.precision >= 0.95 and total.recall >= 0.95, (total.misses, total.extras)
    assert float(np.median(total.errors)) <= 0.015


@pytest.mark.parametrize("n", [2, 3])
def test_touching_bricks_of_one_colour_are_split(tmp_path: Path, n: int) -> None:
    with World(tmp_path) as w:
        for i in range(n):
            w.brick("orange_brick", 0.85 + 0.041 * i, 0.05 + 0.01 * i)
        w.brick("green_brick", 0.85, -0.2)
        pc, _ = perceive(w, head=False)
        m = match(pc.objects, w.truth)
    assert m.fp == 0 and m.fn == 0, (m.misses, m.extras)
    assert max(m.errors) < 0.015
    assert pc.scalars["bricks_on_table"] == n + 1
