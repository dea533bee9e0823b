"""Pinhole cameras rendered with pybullet's TinyRenderer: RGB (rgb8) and metric depth.

A camera is an eye, a forward axis and an up axis in base frame. Its optical frame
(z forward, x right, y down) gives ``CameraInfo.pose``; intrinsics follow from the
vertical field of view: ``fy = fx = (H/2) / tan(fov/2)``, ``cx = W/2 - 0.5``,
``cy = H/2 - 0.5`` (OpenCV convention, pixel centres at integers). Depth is the OpenGL
z-buffer linearised to metres along the optical axis.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pybullet as p


def quat_from_matrix(r: np.ndarray) -> list[float]:
    """Quaternion [x, y, z, w] of a 3x3 rotation matrix."""
    t = np.trace(r)
    if t > 0:
        s = math.sqrt(t + 1.0) * 2
        w, x, y, z = 0.25 * s, (r[2, 1] - r[1, 2]) / s, (r[0, 2] - r[2, 0]) / s, (r[1, 0] - r[0, 1]) / s
    elif r[0, 0] > r[1, 1] and r[0, 0] > r[2, 2]:
        s = math.sqrt(1.0 + r[0, 0] - r[1, 1] - r[2, 2]) * 2
        w, x, y, z = (r[2, 1] - r[1, 2]) / s, 0.25 * s, (r[0, 1] + r[1, 0]) / s, (r[0, 2] + r[2, 0]) / s
    elif r[1, 1] > r[2, 2]:
        s = math.sqrt(1.0 + r[1, 1] - r[0, 0] - r[2, 2]) * 2
        w, x, y, z = (r[0, 2] - r[2, 0]) / s, (r[0, 1] + r[1, 0]) / s, 0.25 * s, (r[1, 2] + r[2, 1]) / s
    else:
        s = math.sqrt(1.0 + r[2, 2] - r[0, 0] - r[1, 1]) * 2
        w, x, y, z = (r[1, 0] - r[0, 1]) / s, (r[0, 2] + r[2, 0]) / s, (r[1, 2] + r[2, 1]) / s, 0.25 * s
    q = np.array([x, y, z, w])
    return (q / np.linalg.norm(q)).tolist()


@dataclass
class Frame:
    rgb: np.ndarray  # H x W x 3 uint8
    depth: np.ndarray | None  # H x W float32 m


class Camera:
    def __init__(self, name: str, width: int, height: int, fov_deg: float, near: float, far: float,
                 depth: bool) -> None:
        self.name, self.width, self.height = name, width, height
        self.fov, self.near, self.far, self.has_depth = fov_deg, near, far, depth
        self.fy = (height / 2) / math.tan(math.radians(fov_deg) / 2)
        self.fx = self.fy
        self.cx, self.cy = width / 2 - 0.5, height / 2 - 0.5
        self.proj = p.computeProjectionMatrixFOV(fov_deg, width / height, near, far)
        self.eye = np.zeros(3)
        self.rot = np.eye(3)  # columns: optical x (right), y (down), z (forward)

    def set_pose(self, eye: np.ndarray, forward: np.ndarray, up: np.ndarray) -> None:
        z = forward / np.linalg.norm(forward)
        x = np.cross(z, up)
        x /= np.linalg.norm(x)
        y = np.cross(z, x)
        self.eye = np.asarray(eye, float)
        self.rot = np.stack([x, y, z], axis=1)

    def pose(self) -> tuple[list[float], list[float]]:
        return self.eye.tolist(), quat_from_matrix(self.rot)

    def view(self) -> tuple[float, ...]:
        z, y = self.rot[:, 2], self.rot[:, 1]
        return tuple(p.computeViewMatrix(self.eye.tolist(), (self.eye + z).tolist(), (-y).tolist()))

    @staticmethod
    def light(ambient: float, diffuse: float, specular: float = 0.05) -> dict[str, object]:
        """getCameraImage's light arguments (no shadows, light from (0.3, 0.2, 1.0))."""
        return {"shadow": 0, "lightDirection": [0.3, 0.2, 1.0], "lightAmbientCoeff": ambient,
                "lightDiffuseCoeff": diffuse, "lightSpecularCoeff": specular}

    def render(self, cid: int, ambient: float, diffuse: float, specular: float = 0.05,
               fill=None) -> Frame:  # noqa: ANN001 - fill: a callable (rgb, zbuffer) -> None
        """The frame; ``fill(rgb, zbuffer)`` may paint into the raw buffers before the depth is
        linearised (backdrop.py)."""
        w, h, rgba, zbuf, _ = p.getCameraImage(
            self.width, self.height, self.view(), self.proj, renderer=p.ER_TINY_RENDERER,
            flags=p.ER_NO_SEGMENTATION_MASK, physicsClientId=cid, **self.light(ambient, diffuse, specular),
        )
        rgb = np.asarray(rgba, np.uint8).reshape(h, w, 4)[:, :, :3].copy()
        zb = np.asarray(zbuf, np.float32).reshape(h, w)
        if fill is not None:
            fill(rgb, zb)
        depth = None
        if self.has_depth:
            n, f = self.near, self.far
            depth = (f * n / (f - (f - n) * zb)).astype(np.float32)
        return Frame(rgb, depth)
