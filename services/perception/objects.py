"""Objects from the ceiling RGB-D camera: colour segmentation, blobs, 3D position and size.

Pipeline (all vectorized; per frame, one HSV conversion and one table lookup):

1. ``Segmenter``: HSV of every pixel; a (hue, saturation) lookup table compiled from the
   palette's windows gives a class label; pixels darker than the class's ``v_min`` are
   unlabelled. Brightness scales with the light but hue and saturation stay, so the same
   table works from a bright to a dim room. Low-saturation bright-enough pixels are
   ``background`` (the table).
2. Connected components per class (flat classes and the basket are closed first, so pieces
   lying on them do not cut them apart).
3. ``CameraModel`` back-projects depth (metres along the optical axis) through the pinhole
   intrinsics and the optical-frame pose into the base frame. A blob's position is the mean of
   its points within ``top_band`` of its top (the visible top face, not the side faces);
   its height is its top minus the support height measured on background/area pixels in a
   ring around it; its size is the extent of the top points (x, y) and the height (z).
4. Size tests: footprint area (m^2, from pixel count and range) within the class's bounds,
   height within the class's ``max_height`` (a flat area must be flat: red or blue robot
   parts above the table are not areas).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import cv2
import numpy as np

from services.perception.config import ColourClass, ObjectsConfig

BACKGROUND = 255


def _quat_matrix(q: list[float]) -> np.ndarray:
    x, y, z, w = q
    n = x * x + y * y + z * z + w * w
    s = 2.0 / n if n else 0.0
    return np.array(
        [
            [1 - s * (y * y + z * z), s * (x * y - z * w), s * (x * z + y * w)],
            [s * (x * y + z * w), 1 - s * (x * x + z * z), s * (y * z - x * w)],
            [s * (x * z - y * w), s * (y * z + x * w), 1 - s * (x * x + y * y)],
        ]
    )


class CameraModel:
    """Pinhole camera with its optical-frame pose in the base frame; per-pixel rays cached."""

    def __init__(
        self, width: int, height: int, fx: float, fy: float, cx: float, cy: float,
        position: list[float], orientation: list[float],
    ) -> None:
        self.width, self.height = width, height
        self.fx, self.fy, self.cx, self.cy = fx, fy, cx, cy
        self.R = _quat_matrix(orientation)
        self.t = np.asarray(position, dtype=np.float64)
        u = (np.arange(width, dtype=np.float32) - cx) / fx
        v = (np.arange(height, dtype=np.float32) - cy) / fy
        # ray of pixel (v, u) in base frame for unit optical depth: R @ [u, v, 1]
        R = self.R.astype(np.float32)
        self.rays = (
            u[None, :, None] * R[:, 0][None, None, :]
            + v[:, None, None] * R[:, 1][None, None, :]
            + R[:, 2][None, None, :]
        )
        self.key = (width, height, fx, fy, cx, cy, tuple(position), tuple(orientation))

    @classmethod
    def from_info(cls, info) -> CameraModel:  # info: motive.messages.CameraInfo
        return cls(
            info.width, info.height, info.fx, info.fy, info.cx, info.cy,
            list(info.pose.position), list(info.pose.orientation),
        )

    def points(self, depth: np.ndarray) -> np.ndarray:
        """(H, W, 3) float32 base-frame points of a depth image (m along the optical axis)."""
        return self.rays * depth[:, :, None] + self.t.astype(np.float32)

    def ray(self, u: float, v: float) -> np.ndarray:
        """Base-frame direction of the ray through pixel (u, v)."""
        d = self.R @ np.array([(u - self.cx) / self.fx, (v - self.cy) / self.fy, 1.0])
        return d / np.linalg.norm(d)

    def project(self, p: np.ndarray) -> tuple[float, float, float]:
        """Pixel (u, v) and optical depth of a base-frame point."""
        c = self.R.T @ (np.asarray(p, dtype=np.float64) - self.t)
        return self.fx * c[0] / c[2] + self.cx, self.fy * c[1] / c[2] + self.cy, c[2]


def rgb_hue_sat(rgb: list[int]) -> tuple[int, int]:
    """OpenCV hue (0..179) and saturation (0..255) of one colour."""
    px = np.array([[rgb]], dtype=np.uint8)
    h, s, _ = cv2.cvtColor(px, cv2.COLOR_RGB2HSV)[0, 0]
    return int(h), int(s)


@dataclass
class Blob:
    """One connected component of one colour class, described in the base frame."""

    cls: str
    pixels: int
    centroid_px: tuple[float, float]  # (u, v)
    bbox: tuple[int, int, int, int]  # x, y, w, h in pixels
    position: np.ndarray  # m, base frame, centre of the visible top
    size: np.ndarray  # m, [x, y, z]
    top: float  # m, base-frame z of the visible top
    support: float  # m, base-frame z of the surface around it
    height: float  # m, top - support
    area: float  # m^2, footprint estimated from pixels and range
    hull: np.ndarray | None = None  # image-space convex hull (flat classes / basket)
    extra: dict = field(default_factory=dict)


class Segmenter:
    """Per-pixel class labels from HSV windows, through one (hue, saturation) lookup table."""

    def __init__(self, cfg: ObjectsConfig) -> None:
        self.cfg = cfg
        self.names: list[str] = list(cfg.classes)
        if len(self.names) > 250:
            raise ValueError("too many colour classes")
        lut = np.zeros((180, 256), dtype=np.uint8)
        vmin = np.zeros(256, dtype=np.uint8)
        hue = np.arange(180)
        sat = np.arange(256)
        # background: low saturation (grey table); classes may override it where they overlap
        lut[:, : cfg.table_s_max] = BACKGROUND
        vmin[BACKGROUND] = 20
        for i, name in enumerate(self.names, start=1):
            c: ColourClass = cfg.classes[name]
            h0, _ = rgb_hue_sat(c.rgb)
            dh = np.abs(((hue - h0 + 90) % 180) - 90)
            hm = dh <= c.hue_tol
            sm = (sat >= c.s_min) & (sat <= c.s_max)
            lut[np.ix_(hm, sm)] = i
            vmin[i] = c.v_min
        self.lut = lut
        self.vmin = vmin

    def labels(self, rgb: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(labels, value) for an (H, W, 3) uint8 RGB image."""
        hsv = cv2.cvtColor(rgb, cv2.COLOR_RGB2HSV)
        h, s, v = hsv[:, :, 0], hsv[:, :, 1], hsv[:, :, 2]
        lab = self.lut[h, s]
        lab[v < self.vmin[lab]] = 0
        return lab, v


class ObjectDetector:
    """Blobs of every palette class in one RGB-D frame."""

    def __init__(self, cfg: ObjectsConfig) -> None:
        self.cfg = cfg
        self.seg = Segmenter(cfg)
        self._close = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (9, 9))
        self._open = (
            cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (cfg.open_kernel, cfg.open_kernel))
            if cfg.open_kernel > 1 else None
        )
        flat_ids = [
            i for i, n in enumerate(self.seg.names, 1)
            if cfg.classes[n].flat or n == "basket"
        ]
        # labels that count as a support surface around a blob
        self._support = np.zeros(256, dtype=bool)
        self._support[[BACKGROUND, *flat_ids]] = True

    def detect(
        self, rgb: np.ndarray, depth: np.ndarray, cam: CameraModel
    ) -> tuple[list[Blob], dict[str, float]]:
        """Blobs and frame statistics (``table_z``, ``background_v``, ``mean_v``)."""
        cfg = self.cfg
        lab, val = self.seg.labels(rgb)
        pts = cam.points(depth)
        z = pts[:, :, 2]
        valid = np.isfinite(z) & (depth > 0)
        bg = (lab == BACKGROUND) & valid
        stats = {"mean_v": float(val.mean())}
        if bg.any():
            # the table: background pixels at the dominant height (not the floor, not walls)
            bz = z[bg]
            z0 = float(np.median(bz[np.abs(bz - cfg.table_z) < 0.1])) if (
                np.abs(bz - cfg.table_z) < 0.1
            ).any() else float(np.median(bz))
            bg &= np.abs(z - z0) < 0.03
            stats["table_z"] = z0
            stats["background_v"] = float(np.median(val[bg])) if bg.any() else stats["mean_v"]
        else:
            stats["table_z"] = cfg.table_z
            stats["background_v"] = stats["mean_v"]
        table_z = stats["table_z"]
        support_mask = self._support[lab] & valid
        blobs: list[Blob] = []
        H, W = lab.shape
        for i, name in enumerate(self.seg.names, start=1):
            c = cfg.classes[name]
            own = lab == i
            if c.flat:  # a flat area lies on the table: red/blue robot parts above it are not it
                own &= np.abs(z - table_z) <= c.max_height + cfg.height_tol
            mask = own.view(np.uint8)
            if int(mask.sum()) < c.min_pixels:
                continue
            region = name == "basket" or c.flat
            if region:
                mask = cv2.morphologyEx(mask, cv2.MORPH_CLOSE, self._close)
            elif self._open is not None:
                mask = cv2.morphologyEx(mask, cv2.MORPH_OPEN, self._open)
            n, cc, st, cen = cv2.connectedComponentsWithStats(mask, connectivity=8)
            if c.single and n > 2:
                keep = np.zeros(n, dtype=np.int32)
                big = np.nonzero(st[1:, cv2.CC_STAT_AREA] >= c.min_pixels)[0] + 1
                if len(big) > 1:
                    keep[big] = 1
                    cc = keep[cc]
                    ys, xs = np.nonzero(cc)
                    x0, y0 = int(xs.min()), int(ys.min())
                    st = np.array([[0, 0, 0, 0, 0], [x0, y0, int(xs.max()) - x0 + 1,
                                                     int(ys.max()) - y0 + 1, len(xs)]])
                    cen = np.array([[0.0, 0.0], [xs.mean(), ys.mean()]])
                    n = 2
            for k in range(1, n):
                x, y, w, h, area_px = (int(v) for v in st[k])
                if area_px < c.min_pixels:
                    continue
                sub = cc[y : y + h, x : x + w] == k
                if region:  # closing may cover pixels of other classes: use the class's own
                    sub &= own[y : y + h, x : x + w]
                sub &= valid[y : y + h, x : x + w]
                if not sub.any():
                    continue
                P = pts[y : y + h, x : x + w][sub]
                zs = P[:, 2]
                top = float(np.percentile(zs, 90))
                band = P[zs >= top - cfg.top_band]
                pos = band.mean(axis=0).astype(np.float64)
                if region:  # occluded in places: the centre of its extent, not of what shows
                    lo, hi = band[:, :2].min(axis=0), band[:, :2].max(axis=0)
                    pos[:2] = (lo + hi) / 2
                # support: background / area pixels in a ring around the blob
                m = cfg.ground_margin
                y0, y1, x0, x1 = max(0, y - m), min(H, y + h + m), max(0, x - m), min(W, x + w + m)
                ring = support_mask[y0:y1, x0:x1].copy()
                ring[y - y0 : y - y0 + h, x - x0 : x - x0 + w] &= ~sub
                if region:
                    support = table_z
                else:
                    rz = z[y0:y1, x0:x1][ring]
                    support = float(np.median(rz)) if rz.size >= 4 else table_z
                height = max(0.0, top - support)
                rng = float(np.median(depth[y : y + h, x : x + w][sub]))
                area = int(sub.sum()) * (rng * rng) / (cam.fx * cam.fy)
                if not (c.min_area <= area <= c.max_area):
                    continue
                if height > c.max_height + (cfg.height_tol if c.flat else 0.0):
                    continue
                ext = band[:, :2].max(axis=0) - band[:, :2].min(axis=0) if len(band) > 1 else np.zeros(2)
                px_m = rng / cam.fx  # one pixel on the top face
                size = np.array([ext[0] + px_m, ext[1] + px_m, 0.0 if c.flat else height])
                hull = None
                if region:
                    ys, xs = np.nonzero(cc[y : y + h, x : x + w] == k)
                    hull = cv2.convexHull(np.stack([xs + x, ys + y], axis=1).astype(np.int32))
                blobs.append(
                    Blob(
                        cls=name, pixels=int(area_px), centroid_px=(float(cen[k][0]), float(cen[k][1])),
                        bbox=(x, y, w, h), position=pos, size=size, top=top, support=support,
                        height=height, area=area, hull=hull,
                    )
                )
        return blobs, stats
