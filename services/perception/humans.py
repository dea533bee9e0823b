"""Humans from the head camera: ArUco identity badges and the thumbs-up marker.

Every human wears a DICT_4X4_50 badge; its id maps to an operator role by config
(``humans.roles``: 1 verifier, 2 collector, 3 helper). A thumbs-up is shown as marker
``thumbs_up_id`` (10) held next to the badge; it is given to the badge nearest to it
(within ``thumbs_max_dx`` badge widths). A thumbs-up with no badge in view is a human of
unknown identity. Presence = at least one badge or thumbs-up marker in view.
"""

from __future__ import annotations

from dataclasses import dataclass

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

    def detect(self, rgb: np.ndarray) -> list[Human]:
        gray = cv2.cvtColor(rgb, cv2.COLOR_RGB2GRAY)
        corners, ids, _ = self.detector.detectMarkers(gray)
        if ids is None:
            return []
        badges: list[Human] = []
        thumbs: list[tuple[float, float, float]] = []
        for c, i in zip(corners, ids.ravel(), strict=True):
            pts = c.reshape(-1, 2)
            u, v = pts.mean(axis=0)
            w = float(np.linalg.norm(pts[0] - pts[1]) + np.linalg.norm(pts[1] - pts[2])) / 2
            if int(i) == self.cfg.thumbs_up_id:
                thumbs.append((float(u), float(v), w))
            else:
                badges.append(Human(int(i), self.roles.get(int(i), "unknown"), False, float(u), float(v), w))
        for u, v, w in thumbs:
            best, bd = None, float("inf")
            for b in badges:
                d = np.hypot(b.u - u, b.v - v)
                if d < bd and d <= self.cfg.thumbs_max_dx * max(b.width, w):
                    best, bd = b, d
            if best is not None:
                best.thumbs_up = True
            else:
                badges.append(Human(-1, "unknown", True, u, v, w))
        badges.sort(key=lambda h: h.u)
        return badges
