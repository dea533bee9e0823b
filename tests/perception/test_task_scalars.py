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


def test_perception_and_the_skills_agree_on_which_area_holds_a_piece() -> None:
    """One membership definition (motive.regions): perception's scalars and the executive's
    ``in_area`` give the same area for every piece, near the edges too."""
    from motive.messages import PerceivedObject, Percept
    from services.perception.detectors import membership
    from services.policies.skills.base import in_area
    from services.policies.types import Observation

    rng = np.random.default_rng(3)
    areas = [("storage_area", [0.62, -0.40], [0.16, 0.16]), ("assembly_area", [0.72, -0.20], [0.14, 0.14]),
             ("basket", [0.62, -0.45], [0.10, 0.10])]  # a basket standing on the storage area
    for _ in range(200):
        scene = [SceneObject(cls=c, position=np.array([*xy, -0.18]), size=np.array([*s, 0.0]), pixels=500,
                             support=-0.18, blob=None) for c, xy, s in areas]  # type: ignore[arg-type]
        xy = rng.uniform([0.50, -0.55], [0.82, -0.10])
        scene.append(SceneObject(cls="assembled_piece", position=np.array([*xy, -0.10]), size=np.full(3, 0.04),
                                 pixels=50, support=-0.18, blob=None))  # type: ignore[arg-type]
        membership(scene)
        objs = [PerceivedObject(track_id=i, cls=o.cls, position=o.position.tolist(), size=o.size.tolist(),
                                distance={}, angle={}, pixels=o.pixels) for i, o in enumerate(scene)]
        obs = Observation(tick=0, percept=Percept(tick=0, stamp=0.0, scalars={}, objects=objs, humans=[]),
                          q=np.zeros(7), tool=np.zeros(3), tool_speed=0.0)
        assert scene[-1].inside == in_area(obs, objs[-1])
        s = counts(scene, False, "")
        assert s["assembled"] == float(scene[-1].inside not in ("storage_area", "basket"))
        if abs(xy[0] - 0.62) <= 0.05 and abs(xy[1] + 0.45) <= 0.05:
            assert scene[-1].inside == "basket"  # the basket wins over the area under it
