"""Scene detectors over the blobs of one frame.

- ``compose``: an orange blob whose top is about two brick heights above its support
  (``2 * brick_height`` +- ``height_tol``), or about one brick height above a green blob
  at the same xy (within ``assembled_xy_tol``), is an **assembled piece**; the green blob
  under it (if visible) is absorbed into it.
- ``membership``: an object is *in* a region (storage area, assembly area, basket) when its
  xy lies in the region's footprint (centre +- half its extent, :mod:`motive.regions`, the
  test the executive's skills use too; a region's extent is that of its whole blob, so
  pieces occluding it do not cut it apart).
- ``GraspMemory``: what the primary gripper holds. While the gripper is open, the piece
  under it (the track, visible or recently seen since the arm occludes it from the ceiling,
  nearest the tip in xy within ``held_radius``) is remembered; when holding begins, that is
  the held object and its class is kept while holding lasts (from above, a lifted assembled
  piece shows only its orange top). A piece seen at the tip while holding is the held one
  (excluded from the table counts): the nearest within ``part_xy`` of the tip in xy, unless it
  is a track known before, other than the held one, off the tip's centre (a neighbour the
  hand passes: marked held, a stored piece beside the one grasped fell out of the stored
  count); every new track within ``part_xy`` (the held piece in bits between the fingers) is
  held too. Seen as an assembled piece when holding begins (the
  object still where it lay), or with the green brick seen under its orange, it upgrades the
  class; later, lifted, it does not: a single brick lifted by a brick's height shows what
  a piece shows from above (its top two brick heights over the table).
  Holding with nothing remembered or seen: class ``unknown`` (neither piece scalar set).
- ``counts``: the scene scalars of docs/contract.md section 4.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from motive.regions import AREAS, area_containing
from services.perception.config import ObjectsConfig
from services.perception.objects import Blob

BRICKS = ("green_brick", "orange_brick")
PIECES = (*BRICKS, "assembled_piece")


@dataclass
class SceneObject:
    cls: str
    position: np.ndarray
    size: np.ndarray
    pixels: int
    support: float
    blob: Blob
    parts: list[Blob] = field(default_factory=list)
    track_id: int = -1
    inside: str = ""  # region the object lies in ("" none)
    held: bool = False


def compose(blobs: list[Blob], cfg: ObjectsConfig) -> list[SceneObject]:
    """Scene objects: blobs, with orange-on-green pairs merged into assembled pieces."""
    greens = [b for b in blobs if b.cls == "green_brick"]
    absorbed: set[int] = set()
    out: list[SceneObject] = []
    bh, tol = cfg.brick_height, cfg.height_tol
    for b in blobs:
        if b.cls != "orange_brick":
            continue
        under = None
        for g in greens:
            if id(g) in absorbed:
                continue
            if np.linalg.norm(g.position[:2] - b.position[:2]) <= cfg.assembled_xy_tol and (
                abs((b.top - g.top) - bh) <= tol or g.top < b.top
            ):
                under = g
                break
        stacked = abs(b.height - 2 * bh) <= tol
        on_green = under is not None and abs((b.top - under.top) - bh) <= tol
        if stacked or on_green:
            parts = [b]
            if under is not None:
                absorbed.add(id(under))
                parts.append(under)
            size = b.size.copy()
            size[2] = b.height if stacked else b.top - under.support
            support = b.support if stacked else under.support
            out.append(SceneObject("assembled_piece", b.position, size, b.pixels, support, b, parts))
        else:
            out.append(SceneObject("orange_brick", b.position, b.size, b.pixels, b.support, b, [b]))
    for b in blobs:
        if b.cls == "orange_brick" or id(b) in absorbed:
            continue
        out.append(SceneObject(b.cls, b.position, b.size, b.pixels, b.support, b, [b]))
    return out


def membership(objs: list[SceneObject]) -> None:
    """Set ``inside`` of every piece on the table to the region whose footprint holds it."""
    regions = [(o.cls, o.position, o.size) for o in objs if o.cls in AREAS]
    for o in objs:
        if o.cls in AREAS or o.held:
            continue
        o.inside = area_containing(o.position, regions)


class GraspMemory:
    """Which object the primary gripper holds (see module doc)."""

    def __init__(self, radius: float, part_xy: float = 0.0) -> None:
        self.radius = radius
        # m (xy, 0: any): while holding, a piece seen this near the tip may be (a part of) the
        # held one; farther, it is a neighbour the hand passes
        self.part_xy = part_xy
        self.held_cls = ""
        self.held_id = -1
        self._holding = False
        self._cand: tuple[int, str] | None = None  # what is under the open gripper

    def update(
        self, holding: bool, tip: np.ndarray | None, objs: list[SceneObject],
        tracks: list[tuple[int, str, np.ndarray]], new: set[int] | frozenset[int] = frozenset(),
    ) -> None:
        """``tracks``: (id, class, last position) of live tracks, including recently missed;
        ``new``: the ids of the tracks that began this frame."""
        if tip is None:
            self._holding, self._cand = holding, None
            self.held_cls, self.held_id = ("unknown" if holding else ""), -1
            return
        if not holding:
            # remember the piece under the open gripper: it is what a grasp would close on
            cand = [
                (float(np.linalg.norm((p - tip)[:2])), tid, c) for tid, c, p in tracks if c in PIECES
            ]
            cand = [x for x in cand if x[0] <= self.radius]
            self._cand = min(cand)[1:] if cand else None
            self._holding = False
            self.held_cls, self.held_id = "", -1
            return

        def xy(o: SceneObject) -> float:
            return float(np.linalg.norm((o.position - tip)[:2]))

        near = [
            (float(np.linalg.norm(o.position - tip)), o) for o in objs
            if o.cls in PIECES and np.linalg.norm(o.position - tip) <= self.radius
            and (self.part_xy <= 0 or xy(o) < self.part_xy)
        ]
        seen = min(near, key=lambda x: x[0])[1] if near else None
        began = not self._holding
        if began:  # holding just began
            if self._cand is not None:
                self.held_id, self.held_cls = self._cand
            elif seen is not None:
                self.held_id, self.held_cls = seen.track_id, seen.cls
            else:
                self.held_id, self.held_cls = -1, "unknown"
        # the seen one is the held piece unless it is a piece known before, other than the held
        # one, not right at the tip: a neighbour the hand passes (or touches, grasping beside it)
        neighbour = seen is not None and self.part_xy > 0 and self.held_id not in (-1, seen.track_id)
        if neighbour and seen.track_id not in new and xy(seen) >= self.part_xy / 2:
            seen = None
        if seen is not None:
            seen.held = True
            # seen assembled in the hand where it lay, or on its green brick: more than memory
            assembled = seen.cls == "assembled_piece" and (began or len(seen.parts) > 1)
            if assembled or self.held_cls == "unknown":
                self.held_cls = seen.cls
            if self.held_id == -1:
                self.held_id = seen.track_id
        for _, o in near:  # the held piece in bits between the fingers: each bit is held
            if o.track_id in new:
                o.held = True
        for o in objs:
            if o.track_id == self.held_id:
                o.held = True
        self._holding = True


def counts(objs: list[SceneObject], holding: bool, held_cls: str) -> dict[str, float]:
    """Scene scalars of the contract from the composed, tracked objects."""
    loose = [o for o in objs if not o.held]
    asm = [o for o in loose if o.cls == "assembled_piece"]
    bricks = [o for o in loose if o.cls in BRICKS]
    s = {
        "holding": float(holding),
        "gripper_free": float(not holding),
        "piece_in_gripper": float(holding and held_cls in BRICKS),
        "assembled_in_gripper": float(holding and held_cls == "assembled_piece"),
        "assembled": float(any(o.inside not in ("storage_area", "basket") for o in asm)),
        "pieces_in_storage": float(sum(o.inside == "storage_area" for o in asm)),
        "pieces_in_basket": float(sum(o.inside == "basket" for o in asm)),
        "piece_in_assembly_area": float(
            any(o.cls == "green_brick" and o.inside == "assembly_area" for o in bricks)
        ),
        "basket_present": float(any(o.cls == "basket" for o in objs)),
        "bricks_on_table": float(sum(o.inside not in ("storage_area", "basket") for o in bricks)),
        "button_present": float(any(o.cls == "button" for o in objs)),
    }
    s["in_storage"] = float(s["pieces_in_storage"] > 0)
    # the brick the next assembly step needs lies free on the table: an orange one when a
    # green one waits in the assembly area, else a green one (bricks inside an area don't count)
    free = {o.cls for o in bricks if o.inside not in ("storage_area", "basket", "assembly_area")}
    s["brick_to_assemble"] = float(
        ("orange_brick" if s["piece_in_assembly_area"] else "green_brick") in free
    )
    return s
