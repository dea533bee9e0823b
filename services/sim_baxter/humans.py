"""The bodies of the scripted humans as the head camera sees them.

A human is a torso (box), a head (sphere), an identity badge on the chest and, only while
satisfied, a thumbs-up card held beside the badge. Badge and card are pybullet_data's
UV-mapped ``cube.urdf`` carrying an ArUco DICT_4X4_50 texture (verifier 1, collector 2,
helper 3, thumbs-up 10) facing the robot. Out of view, a human waits off stage behind
the robot where no camera looks.
"""

from __future__ import annotations

from dataclasses import dataclass

import pybullet as p
import pybullet_data

from services.sim_baxter.assets import aruco_texture
from services.sim_baxter.world import FLOOR_Z

BADGE_ID = {"verifier": 1, "collector": 2, "helper": 3}
THUMBS_UP_ID = 10
SHIRT = {"verifier": (0.30, 0.35, 0.40), "collector": (0.35, 0.30, 0.28), "helper": (0.28, 0.32, 0.30)}
STAND_X = 1.55  # m: where humans stand, beyond the far edge of the table (x 1.25)
STAND_Y = {"verifier": 0.42, "collector": -0.42, "helper": 0.0}
BADGE_SIZE = 0.20  # m, side of the badge (marker with a white quiet zone)
CARD_SIZE = 0.16  # m, side of the thumbs-up card
CHEST_Z = 0.40  # m (base frame): badge centre height
OFF_STAGE = (-4.0, 0.0)


@dataclass
class HumanBody:
    role: str
    parts: list[tuple[int, tuple[float, float, float]]]  # (body, offset from stand point)
    card: int
    card_offset: tuple[float, float, float]
    in_view: bool = False
    thumbs: bool = False


def _cube(cid: int, size: float, marker: int) -> int:
    body = p.loadURDF(os_path("cube.urdf"), [0, 0, -10], globalScaling=size, useFixedBase=True,
                      physicsClientId=cid)
    tex = p.loadTexture(str(aruco_texture(marker)), physicsClientId=cid)
    p.changeVisualShape(body, -1, textureUniqueId=tex, rgbaColor=[1, 1, 1, 1], physicsClientId=cid)
    p.setCollisionFilterGroupMask(body, -1, 0, 0, physicsClientId=cid)
    return body


def os_path(name: str) -> str:
    return f"{pybullet_data.getDataPath()}/{name}"


def build(cid: int, role: str) -> HumanBody:
    """Create a human's bodies (off stage)."""
    rgba = [*SHIRT[role], 1.0]
    torso_h = 0.70
    torso_z = CHEST_Z + 0.05
    vis = p.createVisualShape(p.GEOM_BOX, halfExtents=[0.10, 0.22, torso_h / 2], rgbaColor=rgba, physicsClientId=cid)
    torso = p.createMultiBody(0, -1, vis, [0, 0, -10], physicsClientId=cid)
    vis = p.createVisualShape(p.GEOM_SPHERE, radius=0.11, rgbaColor=[0.85, 0.70, 0.60, 1], physicsClientId=cid)
    head = p.createMultiBody(0, -1, vis, [0, 0, -10], physicsClientId=cid)
    legs_h = torso_z - torso_h / 2 - FLOOR_Z
    vis = p.createVisualShape(p.GEOM_BOX, halfExtents=[0.08, 0.16, legs_h / 2], rgbaColor=[0.2, 0.2, 0.25, 1], physicsClientId=cid)
    legs = p.createMultiBody(0, -1, vis, [0, 0, -10], physicsClientId=cid)
    badge = _cube(cid, BADGE_SIZE, BADGE_ID[role])
    card = _cube(cid, CARD_SIZE, THUMBS_UP_ID)
    parts = [
        (torso, (0.0, 0.0, torso_z)),
        (head, (0.0, 0.0, torso_z + torso_h / 2 + 0.13)),
        (legs, (0.0, 0.0, FLOOR_Z + legs_h / 2)),
        (badge, (-0.10 - 0.01 + BADGE_SIZE / 2, 0.0, CHEST_Z)),  # embedded: only the front face shows
    ]
    card_offset = (-0.10 - CARD_SIZE / 2 - 0.03, -0.30 if STAND_Y[role] > 0 else 0.30, CHEST_Z + 0.30)  # raised hand
    return HumanBody(role, parts, card, card_offset)


def place(cid: int, h: HumanBody, in_view: bool, thumbs: bool) -> None:
    """Move a human into view (or off stage) and show or hide its thumbs-up card."""
    if in_view == h.in_view and thumbs == h.thumbs:
        return
    x0, y0 = (STAND_X, STAND_Y[h.role]) if in_view else OFF_STAGE
    for body, (dx, dy, dz) in h.parts:
        p.resetBasePositionAndOrientation(body, [x0 + dx, y0 + dy, dz], [0, 0, 0, 1], physicsClientId=cid)
    dx, dy, dz = h.card_offset
    if in_view and thumbs:
        p.resetBasePositionAndOrientation(h.card, [x0 + dx, y0 + dy, dz], [0, 0, 0, 1], physicsClientId=cid)
    else:
        p.resetBasePositionAndOrientation(h.card, [*OFF_STAGE, -10.0], [0, 0, 0, 1], physicsClientId=cid)
    h.in_view, h.thumbs = in_view, thumbs
