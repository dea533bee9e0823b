"""Scene detectors on rendered frames: assembled pieces, regions, gripper contents, counts."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
import pytest

from services.perception.config import Config
from services.perception.kinematics import Kinematics
from services.perception.percept import PerceptionCore
from tests.perception.helpers import gripper, joints, perceive
from tests.perception.scenes import BRICK, TABLE_Z, World


def test_orange_on_green_is_one_assembled_piece(tmp_path: Path) -> None:
    with World(tmp_path) as w:
        w.assembled(0.9, 0.1, yaw=0.3)
        w.brick("green_brick", 0.8, -0.1)
        w.brick("orange_brick", 0.86, -0.1)  # beside, not on top: two loose bricks
        pc, _ = perceive(w, head=False)
    classes = sorted(o.cls for o in pc.objects)
    assert classes == ["assembled_piece", "green_brick", "orange_brick"]
    asm = next(o for o in pc.objects if o.cls == "assembled_piece")
    assert asm.size[2] == pytest.approx(0.08, abs=0.01)
    assert pc.scalars["assembled"] == 1.0 and pc.scalars["bricks_on_table"] == 2.0


def test_orange_on_a_larger_green_shows_both_and_is_assembled(tmp_path: Path) -> None:
    with World(tmp_path) as w:
        w.box("green_brick", (0.03, 0.03, 0.02), (0.9, 0.1, TABLE_Z + 0.02))
        w.brick("orange_brick", 0.9, 0.1, level=1)
        pc, _ = perceive(w, head=False)
    assert [o.cls for o in pc.objects] == ["assembled_piece"]


def test_regions_storage_basket_assembly_area(tmp_path: Path) -> None:
    with World(tmp_path) as w:
        w.area("storage_area", 0.55, -0.35)
        w.area("assembly_area", 0.55, 0.1, half=(0.07, 0.07))
        floor = w.basket(1.05, -0.4)
        w.assembled(0.5, -0.3)
        w.assembled(0.6, -0.4)
        w.assembled(1.05, -0.4, support=floor)
        w.brick("green_brick", 0.56, 0.09)
        w.assembled(0.9, 0.2)  # on the table, outside storage
        pc, _ = perceive(w, head=False)
    s = pc.scalars
    assert s["pieces_in_storage"] == 2.0 and s["in_storage"] == 1.0
    assert s["pieces_in_basket"] == 1.0 and s["basket_present"] == 1.0
    assert s["piece_in_assembly_area"] == 1.0
    assert s["assembled"] == 1.0
    assert s["bricks_on_table"] == 1.0  # the green brick in the assembly area is loose


def test_nothing_assembled_outside_storage_and_no_basket(tmp_path: Path) -> None:
    with World(tmp_path) as w:
        w.area("storage_area", 0.55, -0.35)
        w.assembled(0.55, -0.35)
        w.brick("orange_brick", 0.55, 0.1)  # an orange brick in the assembly area does not count
        w.area("assembly_area", 0.55, 0.1, half=(0.07, 0.07))
        pc, _ = perceive(w, head=False)
    s = pc.scalars
    assert s["assembled"] == 0.0 and s["in_storage"] == 1.0
    assert s["basket_present"] == 0.0 and s["pieces_in_basket"] == 0.0
    assert s["piece_in_assembly_area"] == 0.0


@pytest.mark.parametrize("present", [True, False])
def test_button_present(tmp_path: Path, present: bool) -> None:
    with World(tmp_path) as w:
        w.brick("green_brick", 0.9, 0.0)
        if present:
            w.box("button", (0.025, 0.025, 0.015), (0.8, 0.35, TABLE_Z + 0.015))
        pc, _ = perceive(w, 0.3, head=False)
    assert pc.scalars["button_present"] == float(present)


def _reach() -> tuple[dict[str, float], np.ndarray]:
    """A right-arm configuration whose gripper tip is over the table in the ceiling's view."""
    kin = Kinematics()
    rng = np.random.default_rng(7)
    for _ in range(20000):
        q = {f"right_{j}": float(rng.uniform(kin.joints[f"right_{j}"].lower, kin.joints[f"right_{j}"].upper))
             for j in ("s0", "s1", "e0", "e1", "w0", "w1", "w2")}
        tip = kin.pose("right_gripper", q)[:3, 3]
        if 0.75 < tip[0] < 0.95 and -0.3 < tip[1] < 0.0 and -0.08 < tip[2] < -0.02:
            return q, tip
    raise AssertionError("no reach found")


@pytest.mark.parametrize("what", ["green_brick", "assembled_piece"])
def test_piece_in_gripper_remembered_through_occlusion(tmp_path: Path, what: str) -> None:
    q, tip = _reach()
    core = PerceptionCore(Config())
    js = joints(q)
    with World(tmp_path) as w:  # before the grasp: the piece lies under the open gripper
        w.brick("orange_brick", 0.7, 0.3)
        if what == "assembled_piece":
            w.assembled(tip[0], tip[1])
        else:
            w.brick(what, tip[0], tip[1])
        pc0, _ = perceive(w, core=core, k=0, head=False, joints=js, grippers={"right": gripper(False)})
    assert pc0.scalars["holding"] == 0.0 and pc0.scalars["piece_in_gripper"] == 0.0
    assert pc0.scalars["assembled_in_gripper"] == 0.0
    with World(tmp_path) as w:  # closed and lifted: the arm hides the piece from the ceiling
        w.brick("orange_brick", 0.7, 0.3)
        pc1, _ = perceive(w, core=core, k=1, head=False, joints=js, grippers={"right": gripper(True, 1)})
    with World(tmp_path) as w:  # later the piece shows at the tip (only its top is seen)
        w.brick("orange_brick", 0.7, 0.3)
        w.box("orange_brick", BRICK, (tip[0], tip[1], tip[2]))
        pc2, _ = perceive(w, core=core, k=2, head=False, joints=js, grippers={"right": gripper(True, 2)})
    for pc in (pc1, pc2):
        s = pc.scalars
        assert s["holding"] == 1.0 and s["gripper_free"] == 0.0
        assert s["piece_in_gripper"] == float(what == "green_brick")
        assert s["assembled_in_gripper"] == float(what == "assembled_piece")
        assert s["bricks_on_table"] == 1.0  # the held piece is not on the table
        assert s["assembled"] == 0.0
    held = [o for o in pc2.objects if o.distance["right"] < 0.05]
    assert held and pc2.focus != held[0].track_id  # the held piece is not the focus


def test_a_single_region_joins_its_split_parts_but_not_a_far_patch_of_its_colour() -> None:
    """The basket is one region: the parts the arm cuts apart join it, a same-coloured patch
    across the table (the shaded side of an orange brick) does not stretch it to 70 cm."""
    from services.perception.objects import _near_largest

    mask = np.zeros((240, 320), np.uint8)
    mask[120:170, 70:100] = 1  # the basket, cut by the arm at x = 100..105
    mask[120:170, 105:125] = 1
    mask[175:185, 240:250] = 1  # a 100-pixel patch of basket brown far to the right
    n, cc = cv2.connectedComponents(mask, connectivity=8)
    ys, xs = np.nonzero(mask)
    lab = cc[ys, xs]
    keep = _near_largest(ys, xs, lab, n, min_pixels=40)
    kept = {int(cc[y, x]) for y, x in ((130, 80), (130, 110), (180, 245)) if keep[cc[y, x]]}
    assert kept == {int(cc[130, 80]), int(cc[130, 110])}


def test_a_lifted_brick_is_no_assembled_piece(tmp_path: Path) -> None:
    """A single orange brick grasped and lifted by a brick's height shows from above as an
    orange top two brick heights over the table: what an assembled piece shows. What lay
    under the open gripper was a brick, so the hand holds a brick (Fig. 10 seed 1, session
    6: read as a piece, a lone orange brick was put in the storage area)."""
    q, tip = _reach()
    core = PerceptionCore(Config())
    js = joints(q)
    kw = {"core": core, "head": False, "joints": js}
    with World(tmp_path) as w:  # the orange brick under the open gripper
        w.brick("green_brick", 0.7, 0.3)
        w.brick("orange_brick", tip[0], tip[1])
        pc0, _ = perceive(w, k=0, grippers={"right": gripper(False)}, **kw)
    assert pc0.scalars["bricks_on_table"] == 2.0
    with World(tmp_path) as w:  # closed on it: the hand hides it
        w.brick("green_brick", 0.7, 0.3)
        pc1, _ = perceive(w, k=1, grippers={"right": gripper(True, 1)}, **kw)
    assert pc1.scalars["piece_in_gripper"] == 1.0
    for k in (2, 3):  # lifted 4 cm, seen at the tip: its top 8 cm over the table
        with World(tmp_path) as w:
            w.brick("green_brick", 0.7, 0.3)
            w.box("orange_brick", BRICK, (tip[0], tip[1], TABLE_Z + 0.04 + BRICK[2]))
            pc, _ = perceive(w, k=k, grippers={"right": gripper(True, k)}, **kw)
        s = pc.scalars
        assert s["piece_in_gripper"] == 1.0 and s["assembled_in_gripper"] == 0.0, (k, pc.objects)
        assert s["bricks_on_table"] == 1.0 and s["assembled"] == 0.0, k
