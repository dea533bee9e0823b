"""Humans from the head camera: ArUco identity badges and the thumbs-up marker.

Every human wears a DICT_4X4_50 badge; its id maps to an operator role by config
(``humans.roles``: 1 verifier, 2 collector, 3 helper). A thumbs-up is shown as marker
``thumbs_up_id`` (10) held next to the badge. Which badge a card belongs to: the card is
expected at ``thumbs_offset`` from its owner's badge (in badge widths: lateral towards the
image centre, and up; the default is the operators' raised hand of the experiment world,
0.30 m beside and 0.30 m above a 0.12 m marker); cards and badges are paired greedily by
the distance between the card and each badge's expected card position, up to
``thumbs_max_dx`` badge widths. A card with no badge is a human of unknown identity.
Presence = at least one badge or card in view.

Dark frames: when the first pass finds nothing or the image is dim, the detection is
repeated on the histogram-equalised image and the markers are merged by id.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import cv2
import numpy as np

from services.perception.config import HumansConfig


@dataclass
class Human:
    badge_id: int
    role: str
    thumbs_up: bool
    u: float  # pixel column of the badge centre
    v: float
    width: float  # px


class HumanDetector:
    def __init__(self, cfg: HumansConfig) -> None:
        self.cfg = cfg
        name = cfg.dictionary
        if not hasattr(cv2.aruco, name):
            raise ValueError(f"humans.dictionary {name!r} is not a cv2.aruco dictionary")
        self.dictionary = cv2.aruco.getPredefinedDictionary(getattr(cv2.aruco, name))
        self.detector = cv2.aruco.ArucoDetector(self.dictionary, cv2.aruco.DetectorParameters())
        self.roles = {int(k): v for k, v in cfg.roles.items()}

    def _markers(self, gray: np.ndarray) -> list[tuple[int, np.ndarray]]:
        corners, ids, _ = self.detector.detectMarkers(gray)
        if ids is None:
            return []
        return [(int(i), c.reshape(-1, 2)) for c, i in zip(corners, ids.ravel(), strict=True)]

    def detect(self, rgb: np.ndarray) -> list[Human]:
        gray = cv2.cvtColor(rgb, cv2.COLOR_RGB2GRAY)
        found = self._markers(gray)
        sub = gray[::4, ::4]
        dim = float(np.median(sub[sub < 250])) if (sub < 250).any() else 255.0
        if not found or dim < self.cfg.dim_level:
            for i, c in self._markers(cv2.equalizeHist(gray)):
                centre = c.mean(axis=0)
                if not any(j == i and np.linalg.norm(d.mean(axis=0) - centre) < 5 for j, d in found):
                    found.append((i, c))
        badges: list[Human] = []
        thumbs: list[tuple[float, float, float]] = []
        for i, pts in found:
            u, v = pts.mean(axis=0)
            w = float(np.linalg.norm(pts[0] - pts[1]) + np.linalg.norm(pts[1] - pts[2])) / 2
            if i == self.cfg.thumbs_up_id:
                thumbs.append((float(u), float(v), w))
            else:
                badges.append(Human(i, self.roles.get(i, "unknown"), False, float(u), float(v), w))
        cx = gray.shape[1] / 2
        lat, up = self.cfg.thumbs_offset
        pairs = []
        for ti, (u, v, _w) in enumerate(thumbs):
            for bi, b in enumerate(badges):
                side = float(np.sign(cx - b.u))  # towards the image centre
                eu, ev = b.u + side * lat * b.width, b.v - up * b.width
                cost = float(np.hypot(u - eu, v - ev)) / max(b.width, 1.0)
                if cost <= self.cfg.thumbs_max_dx:
                    pairs.append((cost, ti, bi))
        used_t: set[int] = set()
        used_b: set[int] = set()
        for _cost, ti, bi in sorted(pairs):
            if ti in used_t or bi in used_b:
                continue
            used_t.add(ti)
            used_b.add(bi)
            badges[bi].thumbs_up = True
        for ti, (u, v, w) in enumerate(thumbs):
            if ti not in used_t:
                badges.append(Human(-1, "unknown", True, u, v, w))
        badges.sort(key=lambda h: h.u)
        return badges


class PresenceMemory:
    """Humans stay in view for ``keep`` frames after their badge was last seen, as last seen.

    A person does not vanish for a frame: the arm passing in front of the head camera hides a
    badge's corner (Fig. 10 seed 7, session 7: the collector was lost every other tick while
    the arm went to and fro, the human drive and its goal flipped with it, and the basket was
    never filled). A card with no badge (identity unknown) is not remembered.
    """

    def __init__(self, keep: int) -> None:
        if keep < 0:
            raise ValueError(f"humans.keep_frames must be >= 0, got {keep}")
        self.keep = keep
        self._last: dict[int, tuple[int, Human]] = {}  # badge id -> (frame, as last seen)
        self._frame = 0

    def update(self, seen: list[Human]) -> list[Human]:
        """The humans of this frame: those seen, plus those seen within the last ``keep``."""
        self._frame += 1
        for h in seen:
            if h.badge_id >= 0:
                self._last[h.badge_id] = (self._frame, h)
        ids = {h.badge_id for h in seen}
        out = list(seen)
        for bid, (frame, h) in list(self._last.items()):
            if bid in ids:
                continue
            if self._frame - frame <= self.keep:
                out.append(replace(h))
            else:
                del self._last[bid]
        out.sort(key=lambda h: h.u)
        return out
