"""Objects hidden by the arm are kept; the held piece travels with the gripper tip."""

from __future__ import annotations

from pathlib import Path

from services.perception.config import Config
from services.perception.detectors import PIECES
from services.perception.percept import PerceptionCore
from tests.perception.helpers import gripper, joints, perceive
from tests.perception.scenes import CEILING, TABLE_Z, World
from tests.perception.test_detectors import _reach

ARM_RGB = (64, 64, 69)  # Baxter's dark grey links


def _table(w: World, arm: bool, gone: bool = False) -> None:
    w.area("storage_area", 0.55, -0.35)
    w.assembled(0.55, -0.35)
    if not gone:
        w.brick("green_brick", 0.9, 0.1)
    w.brick("orange_brick", 1.0, -0.1)
    if arm:  # arm links 25 cm over the table, hiding the green brick and the stored piece
        for x, y, half in ((0.9, 0.1, (0.06, 0.06)), (0.55, -0.35, (0.06, 0.06))):
            cx, cy = _over(x, y, 0.25)
            w.box("box", (*half, 0.02), (cx, cy, TABLE_Z + 0.25), rgb=ARM_RGB, truth=False)


def _over(x: float, y: float, h: float) -> tuple[float, float]:
    """Where a body h m over the table hides the table point (x, y) from the ceiling camera."""
    ex, ey, ez = CEILING.eye
    f = 1 - h / (ez - TABLE_Z)
    return ex + (x - ex) * f, ey + (y - ey) * f


def test_hidden_objects_are_kept_visible_ones_that_left_are_not(tmp_path: Path) -> None:
    core = PerceptionCore(Config())
    with World(tmp_path) as w:
        _table(w, arm=False)
        pc0, _ = perceive(w, core=core, k=0, head=False)
    with World(tmp_path) as w:
        _table(w, arm=True)
        pc1, _ = perceive(w, core=core, k=1, head=False)
    ids0 = {o.track_id: o.cls for o in pc0.objects}
    ids1 = {o.track_id: o.cls for o in pc1.objects}
    assert ids1 == ids0
    hidden = [o for o in pc1.objects if o.pixels == 0]
    assert {o.cls for o in hidden} >= {"green_brick", "assembled_piece"}
    for k in ("bricks_on_table", "pieces_in_storage", "in_storage"):
        assert pc1.scalars[k] == pc0.scalars[k], k
    # the same arm, but the green brick was taken away where the table now shows: gone
    with World(tmp_path) as w:
        _table(w, arm=False, gone=True)
        pc2, _ = perceive(w, core=core, k=2, head=False)
    assert "green_brick" not in {o.cls for o in pc2.objects}
    assert pc2.scalars["bricks_on_table"] == pc0.scalars["bricks_on_table"] - 1


def test_fresh_perception_cannot_see_what_is_hidden(tmp_path: Path) -> None:
    with World(tmp_path) as w:
        _table(w, arm=True)
        pc, _ = perceive(w, head=False)
    assert "green_brick" not in {o.cls for o in pc.objects}


def test_piece_released_over_storage_is_stored_while_the_hand_hides_it(tmp_path: Path) -> None:
    q, tip = _reach()
    core = PerceptionCore(Config())
    js = joints(q)
    kw = {"core": core, "head": False, "joints": js}
    with World(tmp_path) as w:  # the piece under the open gripper, the storage area beside
        w.area("storage_area", tip[0] - 0.2, tip[1])
        w.assembled(tip[0], tip[1])
        pc0, _ = perceive(w, k=0, grippers={"right": gripper(False)}, **kw)
    assert pc0.scalars["assembled"] == 1.0 and pc0.scalars["in_storage"] == 0.0
    with World(tmp_path) as w:  # grasped and lifted: hidden under the hand
        w.area("storage_area", tip[0] - 0.2, tip[1])
        pc1, _ = perceive(w, k=1, grippers={"right": gripper(True, 1)}, **kw)
    assert pc1.scalars["assembled_in_gripper"] == 1.0 and pc1.scalars["assembled"] == 0.0
    # the arm moved over the storage area (same joints here, the area moves under it) and opened
    with World(tmp_path) as w:
        w.area("storage_area", tip[0], tip[1])
        w.box("box", (0.05, 0.05, 0.02), (tip[0], tip[1], tip[2] + 0.08), rgb=ARM_RGB, truth=False)
        pc2, _ = perceive(w, k=2, grippers={"right": gripper(False, 2)}, **kw)
    assert pc2.scalars["holding"] == 0.0
    assert pc2.scalars["in_storage"] == 1.0 and pc2.scalars["pieces_in_storage"] == 1.0
    assert pc2.scalars["assembled"] == 0.0


def test_an_area_covered_bit_by_bit_keeps_its_extent_and_its_pieces(tmp_path: Path) -> None:
    """The arm sliding over the storage area a few cm a frame: the area keeps its whole
    extent (it was re-learned at each small shrink, down to half its size) and the piece
    near its edge stays in it."""
    core = PerceptionCore(Config())
    sizes, stored = [], []
    for k, cover in enumerate((0.0, 0.01, 0.02, 0.03, 0.04, 0.05, 0.06)):
        with World(tmp_path) as w:
            w.area("storage_area", 0.55, -0.35)
            w.assembled(0.62, -0.35)  # 3 cm inside the area's +x edge
            if cover:  # an arm link 20 cm up hiding the strip x < 0.45 + cover of the area
                cx, cy = _over(0.45 + cover / 2, -0.35, 0.20)
                w.box("box", (cover / 2 + 0.01, 0.12, 0.02), (cx, cy, TABLE_Z + 0.20), rgb=ARM_RGB, truth=False)
            pc, _ = perceive(w, core=core, k=k, head=False)
        area = next(o for o in pc.objects if o.cls == "storage_area")
        sizes.append(area.size[0])
        stored.append(pc.scalars["pieces_in_storage"])
    assert min(sizes) > 0.9 * sizes[0], sizes
    assert stored == [1.0] * len(stored), stored


def test_a_basket_taken_away_is_gone_though_pieces_stand_where_it_was(tmp_path: Path) -> None:
    """Only something higher over the table than a piece (the arm) keeps a region that no
    longer shows: pieces standing in the removed basket's place kept it forever, and every
    brick read as in the basket."""
    core = PerceptionCore(Config())
    with World(tmp_path) as w:
        floor = w.basket(0.68, 0.10)
        w.assembled(0.68, 0.10, support=floor)
        w.brick("green_brick", 0.70, -0.05)
        pc0, _ = perceive(w, core=core, k=0, head=False)
    assert pc0.scalars["basket_present"] == 1.0 and pc0.scalars["pieces_in_basket"] == 1.0
    for k in (1, 2, 3):  # (the basket count holds its largest value over 3 frames)
        with World(tmp_path) as w:  # the collector took the basket; a piece and a brick stand there
            w.assembled(0.66, 0.12)
            w.brick("green_brick", 0.70, 0.08)
            w.brick("green_brick", 0.70, -0.05)
            pc1, _ = perceive(w, core=core, k=k, head=False)
    assert pc1.scalars["basket_present"] == 0.0, [o.cls for o in pc1.objects]
    assert pc1.scalars["bricks_on_table"] == 2.0 and pc1.scalars["pieces_in_basket"] == 0.0


def test_a_stored_piece_missed_for_a_frame_is_no_new_arrival(tmp_path: Path) -> None:
    """The stored count is the largest of the last frames: a piece missed for one frame and
    seen again does not read as a piece arriving (delta(pieces_in_storage) > 0.5 is G7 and
    the task drive's satisfaction); a real arrival shows at once."""
    core = PerceptionCore(Config())
    seen = []
    for k, pieces in enumerate((2, 1, 2, 3)):
        with World(tmp_path) as w:
            w.area("storage_area", 0.55, -0.35)
            for i in range(pieces):
                w.assembled(0.50 + 0.06 * i, -0.35)
            pc, _ = perceive(w, core=core, k=k, head=False)
        seen.append(pc.scalars["pieces_in_storage"])
    assert seen == [2.0, 2.0, 2.0, 3.0], seen


def test_a_brick_that_became_part_of_a_piece_is_not_kept_under_it(tmp_path: Path) -> None:
    """An orange brick put on a green one: the green's track is not detected any more (the
    piece absorbs it) and the piece covers where it was. It is part of the piece, not a
    brick hidden there: kept (Fig. 10 runs, session 6), the ghost green read as a green in
    the assembly area and a brick on the table for as long as the piece stood there, and
    the grasp memory took a stored piece's ghost orange for the thing under the gripper."""
    core = PerceptionCore(Config())
    with World(tmp_path) as w:  # a green brick in the assembly area, a loose orange beside
        w.area("assembly_area", 0.72, -0.2, half=(0.07, 0.07))
        w.brick("green_brick", 0.72, -0.2)
        w.brick("orange_brick", 0.9, 0.1)
        pc0, _ = perceive(w, core=core, k=0, head=False)
    assert pc0.scalars["piece_in_assembly_area"] == 1.0 and pc0.scalars["bricks_on_table"] == 2.0
    for k in (1, 2, 3, 4, 5):  # the orange is on the green now: one assembled piece
        with World(tmp_path) as w:
            w.area("assembly_area", 0.72, -0.2, half=(0.07, 0.07))
            w.assembled(0.72, -0.2)
            pc, _ = perceive(w, core=core, k=k, head=False)
        assert [o.cls for o in pc.objects if o.cls in PIECES] == ["assembled_piece"], (k, pc.objects)
        s = pc.scalars
        assert s["assembled"] == 1.0 and s["piece_in_assembly_area"] == 0.0, k
        assert s["bricks_on_table"] == 0.0 and s["brick_to_assemble"] == 0.0, k


def test_a_brick_hidden_beside_a_piece_is_still_kept(tmp_path: Path) -> None:
    """Only what lies under a piece is part of it: a brick the arm hides next to one stays."""
    core = PerceptionCore(Config())
    with World(tmp_path) as w:
        w.assembled(0.80, -0.10)
        w.brick("green_brick", 0.86, -0.10)
        perceive(w, core=core, k=0, head=False)
    with World(tmp_path) as w:
        w.assembled(0.80, -0.10)
        cx, cy = _over(0.86, -0.10, 0.25)
        w.box("box", (0.03, 0.03, 0.02), (cx, cy, TABLE_Z + 0.25), rgb=ARM_RGB, truth=False)
        pc, _ = perceive(w, core=core, k=1, head=False)
    hidden = [o for o in pc.objects if o.pixels == 0]
    assert [o.cls for o in hidden] == ["green_brick"], pc.objects
    assert pc.scalars["bricks_on_table"] == 1.0
