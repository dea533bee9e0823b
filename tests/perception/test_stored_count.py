"""The stored count rises for a piece that arrives, not for one that was there and hidden.

``delta(pieces_in_storage) > 0.5`` is the task drive's satisfaction and G7's predicate: a
stored piece the arm hid long enough to be forgotten came back as a new track, the count rose
2 -> 3, and the robot took that for a piece stored (Fig. 9, session 6, case a). The opposite
error matters as much: a piece taken away, or come apart, must stop counting.
"""

from __future__ import annotations

from pathlib import Path

from services.perception.config import Config
from services.perception.percept import PerceptionCore
from tests.perception.helpers import gripper, joints, perceive
from tests.perception.scenes import CEILING, TABLE_Z, World
from tests.perception.test_detectors import _reach
from tests.perception.test_occlusion import ARM_RGB

PIECE_TOP = TABLE_Z + 0.08
XA, XB, Y = 0.55, 0.594, -0.35  # two stored pieces 4.4 cm apart (their tops 4 mm apart)


def _hide(w: World, x: float, y: float, half: tuple[float, float], h: float,
          z: float = PIECE_TOP) -> None:
    """A dark arm link ``h`` m over the table that hides the rectangle ``half`` around (x, y)
    at height ``z`` from the ceiling camera."""
    ex, ey, ez = CEILING.eye
    f = (ez - h) / (ez - z)
    w.box("box", (half[0] * f, half[1] * f, 0.01), (ex + (x - ex) * f, ey + (y - ey) * f, h),
          rgb=ARM_RGB, truth=False)


def _storage(w: World, b: str = "piece", arm: bool = False) -> None:
    """The storage area with a piece at XA and, at XB, a piece (``b`` = "piece"), nothing
    ("gone") or its two bricks come apart ("apart"). ``arm``: two arm links 15 cm up hide
    two bands across both tops, 6-22 mm either side of their centres: what shows of the two
    is one blob, the middle strip (the neighbour's view takes the track of one, and the
    other's centre shows: nothing covers it)."""
    w.area("storage_area", 0.60, Y)
    w.assembled(XA, Y)
    if b == "piece":
        w.assembled(XB, Y)
    elif b == "apart":
        w.brick("green_brick", XB, Y)
        w.brick("orange_brick", XB + 0.04, Y + 0.06)
    if arm:
        for s in (-1, 1):
            _hide(w, (XA + XB) / 2, Y + s * 0.014, (0.05, 0.008), TABLE_Z + 0.15)


def _run(tmp: Path, frames: list[dict]) -> list:
    core = PerceptionCore(Config())
    out = []
    for k, kw in enumerate(frames):
        with World(tmp) as w:
            _storage(w, **kw)
            pc, _ = perceive(w, core=core, k=k, head=False)
        out.append(pc)
    return out


def _pieces(pc) -> set[int]:  # noqa: ANN001
    return {o.track_id for o in pc.objects if o.cls == "assembled_piece"}


def test_a_stored_piece_hidden_in_part_for_long_is_no_new_arrival(tmp_path: Path) -> None:
    """Six frames of the arm over both pieces (longer than a track survives unseen and than
    the count's hold): both stay stored, under the same track ids, and the count never rises.
    Before, the piece whose track the neighbour's view took was dropped (its centre showed,
    so nothing 'covered' it), the count fell to 1 and rose again as it came back as a new
    track."""
    frames = [{}] * 2 + [{"arm": True}] * 6 + [{}] * 3
    pcs = _run(tmp_path, frames)
    stored = [pc.scalars["pieces_in_storage"] for pc in pcs]
    assert stored == [2.0] * len(frames), stored
    assert _pieces(pcs[-1]) == _pieces(pcs[0]) and len(_pieces(pcs[0])) == 2


def test_a_stored_piece_taken_while_hidden_is_gone_once_its_place_shows(tmp_path: Path) -> None:
    """The same arm, and the piece at XB taken away under it: once the arm has gone and its
    place shows the area, it no longer counts (within the count's hold of 3 frames)."""
    frames = [{}] * 2 + [{"arm": True}] * 2 + [{"arm": True, "b": "gone"}] * 4 + [{"b": "gone"}] * 4
    stored = [pc.scalars["pieces_in_storage"] for pc in _run(tmp_path, frames)]
    assert max(stored) == 2.0 and stored[-2:] == [1.0, 1.0], stored
    assert stored[8 + Config().count_hold_frames - 1] == 1.0, stored


def test_a_stored_piece_that_came_apart_is_two_bricks(tmp_path: Path) -> None:
    """The piece at XB came apart under the arm (its green where it stood, its orange beside):
    it stops counting once its place shows, and its two bricks are seen as bricks (the green
    is not taken for a part of the kept piece)."""
    frames = [{}] * 2 + [{"arm": True, "b": "apart"}] * 4 + [{"b": "apart"}] * 4
    pcs = _run(tmp_path, frames)
    stored = [pc.scalars["pieces_in_storage"] for pc in pcs]
    assert stored[-2:] == [1.0, 1.0] and max(stored) == 2.0, stored
    assert {"green_brick", "orange_brick"} <= {o.cls for o in pcs[-1].objects}, pcs[-1].objects


def test_a_piece_taken_out_of_storage_counts_out_at_once(tmp_path: Path) -> None:
    """The hand grasps a stored piece and lifts it: the count falls on that tick (the hold of
    the last 3 frames is for pieces missed, not for the one in the hand; it showed 2 ticks
    late, a stored count one too high at every grasp there)."""
    q, tip = _reach()
    core = PerceptionCore(Config())
    kw = {"core": core, "head": False, "joints": joints(q)}
    with World(tmp_path) as w:  # two stored pieces, the open gripper over one of them
        w.area("storage_area", tip[0] - 0.03, tip[1])
        w.assembled(tip[0], tip[1])
        w.assembled(tip[0] - 0.08, tip[1])
        pc0, _ = perceive(w, k=0, grippers={"right": gripper(False)}, **kw)
    assert pc0.scalars["pieces_in_storage"] == 2.0
    for k in (1, 2):
        with World(tmp_path) as w:  # grasped and lifted (hidden under the hand)
            w.area("storage_area", tip[0] - 0.03, tip[1])
            w.assembled(tip[0] - 0.08, tip[1])
            pc, _ = perceive(w, k=k, grippers={"right": gripper(True, k)}, **kw)
        assert pc.scalars["assembled_in_gripper"] == 1.0, k
        assert pc.scalars["pieces_in_storage"] == 1.0, (k, pc.scalars["pieces_in_storage"])


def test_a_held_piece_seen_in_bits_is_one_held_piece(tmp_path: Path) -> None:
    """Carried, the held piece shows its top in two bits either side of the hand: both are
    the held piece. Each bit was a new track, the one farther from the tip an orange brick
    on the table (and, lowered into the storage area, a piece stored)."""
    q, tip = _reach()
    core = PerceptionCore(Config())
    kw = {"core": core, "head": False, "joints": joints(q)}
    with World(tmp_path) as w:
        w.assembled(tip[0], tip[1])
        perceive(w, k=0, grippers={"right": gripper(False)}, **kw)
    for k in (1, 2, 3, 4):
        with World(tmp_path) as w:  # lifted, its top at the tip, the hand across its middle
            w.assembled(tip[0], tip[1], support=tip[2] - 0.08)
            _hide(w, tip[0], tip[1], (0.008, 0.04), tip[2] + 0.05, z=tip[2])
            pc, _ = perceive(w, k=k, grippers={"right": gripper(True, k)}, **kw)
        s = pc.scalars
        assert s["assembled_in_gripper"] == 1.0, k
        assert s["bricks_on_table"] == 0.0 and s["assembled"] == 0.0, (k, pc.objects)
