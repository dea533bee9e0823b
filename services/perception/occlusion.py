"""What the arm hides from the ceiling camera: objects kept while occluded.

An object seen before and not detected now is kept (``pixels`` = 0, last known position)
when something nearer to the camera covers where it was: the measured depth at its
projection is more than ``occlusion_margin`` shorter than the object's own depth. If the
table shows there instead, it is gone and its track ages out as usual. The object held by
the primary gripper is carried with the gripper tip (so a piece released over the storage
area is in storage at once, even while the hand still hides it). A single-instance region
(storage area, assembly area, basket) keeps its remembered extent while part of its
remembered hull is covered (by something higher over the table than a piece: the arm) and
what shows of it lies within that extent (or shows less than ``region_keep`` of its
remembered area).

A frame too dark to tell colours apart (the light estimate below ``keep_in_dark_below``) is
no evidence that a remembered object is gone: it is kept as long as the depth image still
shows something at its height where it was (depth does not need visible light). Objects
that first appear in the dark are not seen: their colour is unknown.

Pieces lying in the storage area or the basket (``keep_placed_in``) do not move by
themselves: one seen there and not detected now is kept until its place is seen empty, i.e.
depth over at least ``place_empty`` (3/4) of the middle of its top face shows something lower
than its top (the table, the area, the green brick of a piece that came apart), at the place
where it was last seen whole (a view of a part of it, or of the one blob it makes with a
neighbour, is centred elsewhere). A finger or the arm hiding part of it, or its neighbour's
view taking its track, no longer drop it; a piece taken away (by the robot, or with the basket
by the collector) or knocked over is gone as soon as its place shows. (Dropped, it came back
as a new track, and the stored count rose for a piece that had been there all along: Fig. 9
session 6, case a.)

Parts are not pieces (``same_piece_xy``: two pieces stand at least a brick's side apart). A
piece seen for the first time (a new track) that near one already known, or the held one, is
a part of that one: the hand lowering a piece into the storage area shows its top in bits
between the fingers; each bit was a new track, a piece stored, then kept where the hand had
been. A brick that near an assembled piece's centre and lower than its top is the piece's
green seen past its orange (perspective), not a brick beside it. A remembered piece, hidden
or not, where a piece of its class is seen whole (one piece's size) is that one under another
track: a piece released beside a stored one showed as one blob with it, which took the stored
one's track; the released one, kept under the hand, and that track's next view of it counted
it twice.

A remembered brick whose place an assembled piece now covers (its centre within
``absorbed_xy`` of the piece's, below its top) is not kept: it is part of that piece (an
orange put on a green one; the orange released there), and its track ends. Kept, such a
ghost read as a brick on the table (and a green one in the assembly area) for as long as
the piece stood there, and as the thing under the open gripper when the piece was grasped.
"""

from __future__ import annotations

import copy

import cv2
import numpy as np

from motive.regions import AREAS, area_containing
from services.perception.detectors import BRICKS, PIECES, SceneObject
from services.perception.objects import CameraModel
from services.perception.tracking import Tracker


def depth_at(cam: CameraModel, depth: np.ndarray, pos: np.ndarray) -> tuple[float, float] | None:
    """(median measured depth around the projection of ``pos``, the depth of ``pos`` itself);
    None if ``pos`` is outside the image or no valid depth is there."""
    u, v, d = cam.project(pos)
    if d <= 0 or not (0 <= u < cam.width and 0 <= v < cam.height):
        return None
    x, y = int(u), int(v)
    win = depth[max(0, y - 1) : y + 2, max(0, x - 1) : x + 2]
    win = win[np.isfinite(win) & (win > 0)]
    return (float(np.median(win)), d) if win.size else None


def covered(cam: CameraModel, depth: np.ndarray, pos: np.ndarray, margin: float) -> bool:
    """True if something is more than ``margin`` in front of ``pos``."""
    m = depth_at(cam, depth, pos)
    return m is not None and m[0] < m[1] - margin


def _extent_within(a: SceneObject, b: SceneObject, tol: float) -> bool:
    """True if the xy extent of ``a`` (centre +- half its size) lies within that of ``b`` + ``tol``."""
    lo_a, hi_a = a.position[:2] - a.size[:2] / 2, a.position[:2] + a.size[:2] / 2
    lo_b, hi_b = b.position[:2] - b.size[:2] / 2 - tol, b.position[:2] + b.size[:2] / 2 + tol
    return bool(np.all(lo_a >= lo_b) and np.all(hi_a <= hi_b))


def still_there(cam: CameraModel, depth: np.ndarray, pos: np.ndarray, margin: float) -> bool:
    """True if the depth at ``pos`` is at its height or nearer (the object or a cover), not the table."""
    m = depth_at(cam, depth, pos)
    return m is not None and m[0] < m[1] + 0.5 * margin


def place_shows(cam: CameraModel, depth: np.ndarray, obj: SceneObject, margin: float,
                half: float = 0.012, n: int = 5) -> tuple[int, int, int]:
    """(points nearer, at its top, lower) of an ``n`` x ``n`` grid over the middle of an
    object's top face (+- ``half`` m around its centre): what the depth shows where it lies."""
    near = at = low = 0
    for dx in np.linspace(-half, half, n):
        for dy in np.linspace(-half, half, n):
            m = depth_at(cam, depth, obj.position + np.array([dx, dy, 0.0]))
            if m is None:
                continue
            if m[0] < m[1] - margin:
                near += 1
            elif m[0] < m[1] + 0.5 * margin:
                at += 1
            else:
                low += 1
    return near, at, low


class SceneMemory:
    def __init__(self, margin: float = 0.03, region_keep: float = 0.8, cover_above: float = 0.10,
                 absorbed_xy: float = 0.025, keep_placed_in: tuple[str, ...] = (),
                 place_empty: float = 0.75, same_piece_xy: float = 0.0,
                 piece_side: float = 0.04) -> None:
        self.margin = margin
        self.keep_placed_in = tuple(keep_placed_in)  # regions whose pieces stay until seen gone
        self.place_empty = place_empty  # this fraction of the top face lower: the place is empty
        self.same_piece_xy = same_piece_xy  # m: a new piece this near a known one is part of it
        self.piece_side = piece_side  # m, side of a brick's top face
        self.whole_frac = 0.75  # a view narrower than this of a piece's side shows a part of it
        self.full: dict[int, np.ndarray] = {}  # track id -> where it was last seen whole
        self.absorbed_xy = absorbed_xy  # m: a brick this near a piece's centre, under it, is part of it
        self.region_keep = region_keep
        self.cover_above = cover_above  # a region is covered by what is this high over the table
        self.objects: dict[int, SceneObject] = {}
        self.regions: dict[str, SceneObject] = {}

    def regions_fix(self, scene: list[SceneObject], cam: CameraModel, z: np.ndarray, table_z: float,
                    singles: set[str]) -> list[SceneObject]:
        """Replace partly hidden single-instance regions by their remembered extent.

        A region is furniture: while part of its remembered hull is covered (the arm, pieces
        on it) and what shows of it lies within its remembered extent, the remembered extent
        is used and kept. It is re-learned when it shows uncovered, or larger than remembered,
        or somewhere else. (Session 3 re-learned it whenever it had shrunk by less than
        ``region_keep`` in one frame: an arm covering it bit by bit ratcheted it down to half
        its size, and pieces on it fell out of it.)
        """
        out = []
        present = {o.cls: o for o in scene if o.cls in singles}
        for o in scene:
            if o.cls not in singles:
                out.append(o)
        for cls in singles:
            cur, old = present.get(cls), self.regions.get(cls)
            use = cur
            if old is not None and self._hull_covered(old, z, table_z):
                shrunk = cur is None or cur.blob.area < self.region_keep * old.blob.area
                part = cur is not None and _extent_within(cur, old, 0.015) and not _extent_within(old, cur, 0.005)
                if shrunk or part:
                    use = copy.copy(old)
                    use.pixels = 0 if cur is None else cur.pixels
            if use is not None:
                out.append(use)
                if use is cur:
                    self.regions[cls] = cur
        return out

    def _hull_covered(self, region: SceneObject, z: np.ndarray, table_z: float) -> bool:
        hull = region.blob.hull
        if hull is None:
            return False
        x, y, w, h = cv2.boundingRect(hull)
        H, W = z.shape
        x0, y0, x1, y1 = max(0, x), max(0, y), min(W, x + w), min(H, y + h)
        if x1 <= x0 or y1 <= y0:
            return False
        mask = np.zeros((y1 - y0, x1 - x0), np.uint8)
        cv2.fillConvexPoly(mask, hull.reshape(-1, 2) - [x0, y0], 1)
        above = (z[y0:y1, x0:x1] > table_z + self.cover_above) & (mask > 0)
        return bool(above.sum() > 0.05 * max(1, mask.sum()))

    def carry(self, scene: list[SceneObject], tracker: Tracker, cam: CameraModel, depth: np.ndarray,
              held_id: int, holding: bool, tip: np.ndarray | None, table_z: float,
              dark: bool = False) -> list[SceneObject]:
        """Add the remembered objects that are hidden (or held) to ``scene``; remember the result.

        ``dark``: the frame is too dark to see colours; remembered objects that depth still
        shows in place are kept.
        """
        seen = {o.track_id for o in scene}
        out = list(scene)
        areas = [(o.cls, o.position, o.size) for o in scene if o.cls in AREAS]
        for tid in list(tracker.tracks):
            if tid in seen or tid not in self.objects:
                continue
            old = self.objects[tid]
            if old.cls not in PIECES and old.cls not in ("button", "box"):
                continue
            if holding and tid == held_id and tip is not None:
                o = copy.copy(old)
                o.position = np.asarray(tip, dtype=float).copy()
                o.support = table_z
                o.pixels = 0
                o.held = True
                tracker.touch(tid, o.position)
                out.append(o)
            elif (covered(cam, depth, old.position, self.margin) or (
                dark and still_there(cam, depth, old.position, self.margin)
            )) and not (old.cls in PIECES and self._seen_there(old, scene)):
                o = copy.copy(old)
                o.pixels = 0
                o.held = False
                tracker.touch(tid)
                out.append(o)
            else:
                placed = copy.copy(old)
                if tid in self.full:  # where it was last seen whole
                    placed.position = self.full[tid].copy()
                if self._placed_and_there(cam, depth, placed, areas) and not self._seen_there(
                    placed, scene
                ):
                    placed.pixels = 0
                    placed.held = False
                    tracker.touch(tid)
                    out.append(placed)
        out = self._drop_parts(out, seen, tracker)
        out = self._drop_absorbed(out, seen, tracker)
        self.objects = {o.track_id: o for o in out if o.track_id >= 0}
        self._remember_whole(out, seen)
        return out

    def _seen_there(self, placed: SceneObject, scene: list[SceneObject]) -> bool:
        """A piece of its class seen whole (one piece's size) where ``placed`` was remembered:
        that is it, under another track (the neighbour's view took its track)."""
        return any(
            o.cls in (placed.cls, "assembled_piece") and not o.held
            and self._whole(o) and bool(np.all(o.size[:2] <= 1.4 * self.piece_side))
            and float(np.linalg.norm(o.position[:2] - placed.position[:2])) < self.same_piece_xy
            for o in scene
        )

    def _whole(self, o: SceneObject) -> bool:
        """Seen whole: no side narrower than ``whole_frac`` of a piece's (else a part of it)."""
        return bool(np.all(o.size[:2] >= self.whole_frac * self.piece_side))

    def _remember_whole(self, objs: list[SceneObject], seen: set[int]) -> None:
        """Where each piece was last seen whole: a view of a part of it (narrower than
        ``whole_frac`` of a piece's side: the rest hidden, or the one blob it makes with a
        neighbour) is centred elsewhere. Kept at such a centre, a piece taken away under the
        arm stayed, its place overlapping the neighbour's."""
        full = {}
        for o in objs:
            if o.cls not in PIECES or o.held:
                continue
            if o.track_id in seen and self._whole(o):
                full[o.track_id] = o.position.copy()
            elif o.track_id in self.full:
                full[o.track_id] = self.full[o.track_id]
        self.full = full

    def _placed_and_there(self, cam: CameraModel, depth: np.ndarray, old: SceneObject,
                          areas: list) -> bool:
        """A piece (not held now: one just released too) that lies in one of ``keep_placed_in``
        as the regions are now, and whose place is not seen empty."""
        if old.cls not in PIECES or area_containing(old.position, areas) not in self.keep_placed_in:
            return False
        near, at, low = place_shows(cam, depth, old, self.margin)
        total = near + at + low
        return total > 0 and low < self.place_empty * total

    def _drop_parts(self, objs: list[SceneObject], seen: set[int],
                    tracker: Tracker) -> list[SceneObject]:
        """``objs`` less the parts of other objects (see module doc): pieces seen for the first
        time this frame within ``same_piece_xy`` of a piece known before, and bricks that near
        an assembled piece's centre, below its top; their tracks end."""
        if self.same_piece_xy <= 0:
            return objs

        def new(o: SceneObject) -> bool:
            t = tracker.tracks.get(o.track_id)
            return o.track_id in seen and t is not None and t.age == 1

        def near(a: SceneObject, b: SceneObject) -> bool:
            """``b`` within ``same_piece_xy`` of ``a``, as seen now or where last seen whole."""
            places = [a.position] + ([self.full[a.track_id]] if a.track_id in self.full else [])
            return any(
                float(np.linalg.norm(p[:2] - b.position[:2])) < self.same_piece_xy for p in places
            )

        known = [o for o in objs if o.cls in PIECES and not new(o)]
        pieces = [o for o in objs if o.cls == "assembled_piece" and not o.held]
        out = []
        for o in objs:
            part = o.cls in PIECES and new(o) and any(
                (k.held or k.cls in (o.cls, "assembled_piece")) and near(k, o) for k in known
            )
            # a brick lower than a piece's top within a brick's side of its centre: the piece's
            # green seen past its orange (perspective), not a brick beside it
            part = part or (o.cls in BRICKS and not o.held and any(
                p is not o and near(p, o)
                and float(p.position[2]) > float(o.position[2]) + 0.5 * self.margin for p in pieces
            ))
            if part:
                tracker.tracks.pop(o.track_id, None)
                continue
            out.append(o)
        return out

    def _drop_absorbed(self, objs: list[SceneObject], seen: set[int], tracker: Tracker) -> list[SceneObject]:
        """``objs`` less the kept (not seen, not held) bricks that lie under an assembled piece
        (see module doc); their tracks end."""
        pieces = [o for o in objs if o.cls == "assembled_piece" and not o.held]
        out = []
        for o in objs:
            if o.track_id not in seen and not o.held and o.cls in BRICKS and any(
                float(np.linalg.norm(p.position[:2] - o.position[:2])) <= self.absorbed_xy
                and float(p.position[2]) > float(o.position[2]) + 0.5 * self.margin
                for p in pieces
            ):
                tracker.tracks.pop(o.track_id, None)
                continue
            out.append(o)
        return out
