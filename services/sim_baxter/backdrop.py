"""Backdrops: the big flat body behind everything else in a camera's frame, filled in instead of
rasterised. Same frames, byte for byte (tests/sim_baxter/test_render_cost.py).

TinyRenderer's cost in ``fast`` is ~150 ns per fragment drawn: the table fills the ceiling
frame and the far wall the head frame, ~11 ms of each frame. Both are one flat face in view,
lit by a directional light without shadows, so every pixel of that face has the same colour
(and, for the table seen straight from above, the same z-buffer value). The frame is rendered
with the backdrop left out (alpha 0); every pixel where nothing nearer than the backdrop was
drawn then gets the backdrop's colour (and z). The colour for the frame's light and view is
taken from a tiny render of the backdrop alone in a private pybullet client (a few pixels).

A backdrop is used only while its face covers the whole frame (with a margin), checked from
the four corner rays; otherwise the frame is rendered as before.

- ``depth`` backdrops (the table under the ceiling camera): a plane square to the optical axis;
  pixels whose z-buffer value is behind the table's (or empty) become table. Things under the
  table top stay hidden, as when the table is drawn.
- ``cleared`` backdrops (the far wall behind the head camera's view): the farthest surface; a
  pixel nothing was drawn on becomes wall. Nothing drawn lies behind the wall (the floor's
  look ends at its front face; off-stage humans stand behind the robot), and a ray that
  meets the wall's plane below the floor has met the floor first (drawn).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pybullet as p

MARGIN = 0.02  # m of the face kept clear of the frame's corner rays


@dataclass
class Backdrop:
    """A box body's face that may fill a camera's frame."""

    body: int  # the body in the simulator's client
    half_extents: tuple[float, float, float]
    position: tuple[float, float, float]
    rgba: list[float]
    mode: str  # "depth" or "cleared"
    axis: int  # the face's normal axis (0 x, 2 z)
    sign: float  # the face's side: -1 the low face (towards the camera), +1 the high one

    def __post_init__(self) -> None:
        self._cid = -1
        self._colours: dict[tuple, tuple[np.ndarray, float]] = {}

    # --- geometry ---------------------------------------------------------------
    def face(self) -> tuple[float, np.ndarray, np.ndarray]:
        """(plane coordinate along ``axis``, lower and upper bounds of the face's other two axes)."""
        c, h = np.asarray(self.position, float), np.asarray(self.half_extents, float)
        other = [i for i in range(3) if i != self.axis]
        return float(c[self.axis] + self.sign * h[self.axis]), c[other] - h[other], c[other] + h[other]

    def covers(self, eye: np.ndarray, rot: np.ndarray, fx: float, fy: float, w: int, h: int,
               floor_z: float | None = None) -> bool:
        """Whether every ray of the frame (two pixels beyond its edges) meets the face within its
        bounds (less ``MARGIN``), from the side the camera is on. ``floor_z``: a ray meeting the
        plane below it has met the floor first (a drawn body): the face need not go lower."""
        plane, lo, hi = self.face()
        other = [i for i in range(3) if i != self.axis]
        side = eye[self.axis] - plane
        if side * self.sign <= 0:  # the camera is not on the face's side
            return False
        tx, ty = (w / 2 + 2) / fx, (h / 2 + 2) / fy
        for sx in (-tx, tx):
            for sy in (-ty, ty):
                d = rot @ np.array([sx, sy, 1.0])
                if d[self.axis] * side >= 0:  # away from the plane
                    return False
                t = (plane - eye[self.axis]) / d[self.axis]
                hit = eye + t * d
                for k, i in enumerate(other):
                    below_floor = floor_z is not None and i == 2 and hit[i] < floor_z
                    if hit[i] > hi[k] - MARGIN or (hit[i] < lo[k] + MARGIN and not below_floor):
                        return False
        return True

    # --- colour -------------------------------------------------------------------
    def _client(self) -> int:
        if self._cid < 0:
            self._cid = p.connect(p.DIRECT)
            vis = p.createVisualShape(p.GEOM_BOX, halfExtents=list(self.half_extents), rgbaColor=self.rgba,
                                      physicsClientId=self._cid)
            p.createMultiBody(0, -1, vis, list(self.position), physicsClientId=self._cid)
        return self._cid

    def look(self, view: tuple, proj: tuple, light: dict) -> tuple[np.ndarray, float]:
        """The face's RGB and z-buffer value in a frame of this view, projection and light: the
        middle pixel of the backdrop alone rendered at 4x3 (flat face: resolution-independent)."""
        key = (view, proj, repr(sorted(light.items())))
        got = self._colours.get(key)
        if got is None:
            _, _, rgba, zb, _ = p.getCameraImage(4, 3, view, proj, renderer=p.ER_TINY_RENDERER,
                                                 flags=p.ER_NO_SEGMENTATION_MASK, physicsClientId=self._client(),
                                                 **light)
            rgb = np.asarray(rgba, np.uint8).reshape(3, 4, 4)[1, 2, :3].copy()
            got = (rgb, float(np.asarray(zb, np.float32).reshape(3, 4)[1, 2]))
            if len(self._colours) > 512:
                self._colours.clear()
            self._colours[key] = got
        return got

    def close(self) -> None:
        if self._cid >= 0:
            try:
                p.disconnect(self._cid)
            except p.error:
                pass
            self._cid = -1
