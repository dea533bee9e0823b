"""Track ids that stay stable across frames.

Greedy nearest-neighbour association per class: all (track, detection) pairs of the same
class closer than ``gate`` (m, base-frame 3D) are matched shortest first; unmatched
detections start new tracks (ids never reused); a track missing for more than
``max_missed`` frames is dropped. Deterministic for the same input sequence.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from services.perception.config import TrackingConfig


@dataclass
class Track:
    track_id: int
    cls: str
    position: np.ndarray
    age: int = 1  # frames seen
    missed: int = 0  # consecutive frames not seen
    moved: float = 0.0  # m, displacement at the last update


class Tracker:
    def __init__(self, cfg: TrackingConfig) -> None:
        self.cfg = cfg
        self.tracks: dict[int, Track] = {}
        self._next = 1

    def reset(self) -> None:
        self.tracks.clear()

    def touch(self, track_id: int, position: np.ndarray | None = None) -> None:
        """Keep a track alive this frame (seen otherwise: occluded or held), maybe moved."""
        t = self.tracks.get(track_id)
        if t is not None:
            t.missed = 0
            if position is not None:
                t.moved = float(np.linalg.norm(position - t.position))
                t.position = np.asarray(position, dtype=float)

    def update(self, classes: list[str], positions: list[np.ndarray]) -> list[int]:
        """Track id for each detection (same order)."""
        ids = [-1] * len(classes)
        live = list(self.tracks.values())
        pairs = []
        for ti, t in enumerate(live):
            for di, (c, p) in enumerate(zip(classes, positions, strict=True)):
                if c != t.cls:
                    continue
                d = float(np.linalg.norm(p - t.position))
                if d <= self.cfg.gate:
                    pairs.append((d, ti, di))
        pairs.sort()
        used_t: set[int] = set()
        for d, ti, di in pairs:
            if ti in used_t or ids[di] != -1:
                continue
            used_t.add(ti)
            t = live[ti]
            t.moved = d
            t.position = np.asarray(positions[di], dtype=float)
            t.age += 1
            t.missed = 0
            ids[di] = t.track_id
        for ti, t in enumerate(live):
            if ti not in used_t:
                t.missed += 1
                if t.missed > self.cfg.max_missed:
                    del self.tracks[t.track_id]
        for di, (c, p) in enumerate(zip(classes, positions, strict=True)):
            if ids[di] == -1:
                t = Track(self._next, c, np.asarray(p, dtype=float))
                self._next += 1
                self.tracks[t.track_id] = t
                ids[di] = t.track_id
        return ids
