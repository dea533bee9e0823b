"""Scalars the task chain's contexts read: brick_to_assemble (from the scene's loose bricks)."""

from __future__ import annotations

import numpy as np

from services.perception.detectors import SceneObject, counts


def _obj(cls: str, inside: str = "") -> SceneObject:
    return SceneObject(cls=cls, position=np.zeros(3), size=np.full(3, 0.04), pixels=50,
                       support=-0.18, blob=None, inside=inside)  # type: ignore[arg-type]


def test_green_is_needed_first() -> None:
    assert counts([_obj("green_brick")], False, "")["brick_to_assemble"] == 1.0
    assert counts([_obj("orange_brick")], False, "")["brick_to_assemble"] == 0.0


def test_orange_is_needed_once_a_green_waits_in_the_assembly_area() -> None:
    scene = [_obj("green_brick", "assembly_area"), _obj("orange_brick")]
    s = counts(scene, False, "")
    assert s["piece_in_assembly_area"] == 1.0 and s["brick_to_assemble"] == 1.0
    s = counts([_obj("green_brick", "assembly_area"), _obj("green_brick")], False, "")
    assert s["brick_to_assemble"] == 0.0


def test_bricks_inside_areas_do_not_count() -> None:
    scene = [_obj("green_brick", "storage_area"), _obj("green_brick", "basket")]
    s = counts(scene, False, "")
    assert s["brick_to_assemble"] == 0.0
