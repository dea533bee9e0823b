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


def _kth(a: np.ndarray, q: float) -> float:
    """The q-quantile (0..1) of a 1-D array by partition (cheaper than np.percentile)."""
    k = min(len(a) - 1, max(0, int(q * (len(a) - 1) + 0.5)))
    return float(np.partition(a, k)[k])


def _near_largest(ys: np.ndarray, xs: np.ndarray, lab: np.ndarray, n: int, min_pixels: int) -> np.ndarray:
    """Per component label: True if it has ``min_pixels`` and its centroid lies within the
    largest component's bounding box grown by that box's larger side on every side (the
    parts of one region cut apart by the arm lie there; a patch of the same colour across
    the table, e.g. the shaded side of an orange brick for the brown basket, does not)."""
    sizes = np.bincount(lab, minlength=n)
    sizes[0] = 0
    ok = sizes >= min_pixels
    if not ok.any():
        return ok
    main = int(np.argmax(sizes))
    m = lab == main
    y0, y1, x0, x1 = ys[m].min(), ys[m].max(), xs[m].min(), xs[m].max()
    grow = max(y1 - y0, x1 - x0) + 1
    cy = np.bincount(lab, weights=ys, minlength=n) / np.maximum(sizes, 1)
    cx = np.bincount(lab, weights=xs, minlength=n) / np.maximum(sizes, 1)
    near = (cy >= y0 - grow) & (cy <= y1 + grow) & (cx >= x0 - grow) & (cx <= x1 + grow)
    return ok & near


class Segmenter:
    """One binary mask per palette class from its HSV window (``cv2.inRange``, vectorized)."""

    def __init__(self, cfg: ObjectsConfig) -> None:
        self.cfg = cfg
        self.names: list[str] = list(cfg.classes)
        self.ranges: dict[str, list[tuple[np.ndarray, np.ndarray]]] = {}
        for name in self.names:
            c: ColourClass = cfg.classes[name]
            h0, _ = rgb_hue_sat(c.rgb)
            lo_h, hi_h = h0 - c.hue_tol, h0 + c.hue_tol
            spans = [(lo_h, hi_h)]
            if lo_h < 0:  # red wraps around hue 0
                spans = [(0, hi_h), (180 + lo_h, 179)]
            elif hi_h > 179:
                spans = [(lo_h, 179), (0, hi_h - 180)]
            self.ranges[name] = [
                (np.array([a, c.s_min, c.v_min], np.uint8), np.array([b, c.s_max, 255], np.uint8))
                for a, b in spans
            ]
        self.bg_range = (np.array([0, 0, 20], np.uint8), np.array([179, cfg.table_s_max - 1, 255], np.uint8))

    def masks(self, rgb: np.ndarray) -> tuple[dict[str, np.ndarray], np.ndarray, np.ndarray]:
        """(class -> uint8 mask 0/255, background mask, HSV value channel of the background)."""
        hsv = cv2.cvtColor(rgb, cv2.COLOR_RGB2HSV)
        k = self.cfg.region_smooth
        # large flat surfaces (table, areas, basket) are segmented on a box-filtered image:
        # averaging k x k pixels divides the camera noise by k in dim light
        hsv_s = cv2.cvtColor(cv2.blur(rgb, (k, k)), cv2.COLOR_RGB2HSV) if k > 1 else hsv
        out = {}
        for name, spans in self.ranges.items():
            c = self.cfg.classes[name]
            src = hsv_s if (c.flat or c.single) else hsv
            m = cv2.inRange(src, *spans[0])
            for lo, hi in spans[1:]:
                m |= cv2.inRange(src, lo, hi)
            out[name] = m
        bg = cv2.inRange(hsv_s, *self.bg_range)
        if k > 1:  # the filter mixes an object's rim with the table: no background there
            bg = cv2.erode(bg, np.ones((k, k), np.uint8))
        return out, bg, hsv_s[:, :, 2]


class ObjectDetector:
    """Blobs of every palette class in one RGB-D frame."""

    def __init__(self, cfg: ObjectsConfig) -> None:
        self.cfg = cfg
        self.seg = Segmenter(cfg)
        self._close = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (9, 9))
        self._join = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (5, 5))
        k = cfg.region_smooth
        self._rim = np.ones((k, k), np.uint8) if k > 1 else None
        self._open = (
            cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (cfg.open_kernel, cfg.open_kernel))
            if cfg.open_kernel > 1 else None
        )
        # classes whose pixels count as a support surface around a blob (with the table)
        self._support_classes = [n for n, c in cfg.classes.items() if c.flat or n == "basket"]
        self.last_z: np.ndarray | None = None  # base-frame height per pixel of the last frame

    def detect(
        self, rgb: np.ndarray, depth: np.ndarray, cam: CameraModel
    ) -> tuple[list[Blob], dict[str, float]]:
        """Blobs and frame statistics (``table_z``, ``background_v``, ``mean_v``)."""
        cfg = self.cfg
        masks, bg, val = self.seg.masks(rgb)
        t = cam.t.astype(np.float32)
        z = cam.rays[:, :, 2] * depth + t[2]  # base-frame height of every pixel
        self.last_z = z
        valid = (depth > 0) & np.isfinite(depth)
        # frame statistics on a 1/16 subsample (the medians of 77k pixels cost a millisecond)
        zs_, bs_, vs_ = z[::4, ::4], (bg[::4, ::4] > 0) & valid[::4, ::4], val[::4, ::4]
        stats = {"mean_v": float(vs_.mean())}
        bz = zs_[bs_]
        near = bz[np.abs(bz - cfg.table_z) < 0.1]
        if near.size:  # the table: background at the expected height (not the floor, not walls)
            z0 = float(np.median(near))
            on = bs_ & (np.abs(zs_ - z0) < 0.03)
            stats["table_z"] = z0
            stats["background_v"] = float(np.median(vs_[on])) if on.any() else stats["mean_v"]
        else:
            stats["table_z"] = cfg.table_z
            stats["background_v"] = stats["mean_v"]
        table_z = stats["table_z"]
        support = bg.copy()
        for n in self._support_classes:  # (eroded: the box filter blends their rims with what stands on them)
            support |= masks[n] if self._rim is None else cv2.erode(masks[n], self._rim)
        # (what supports objects is at table height: Baxter's grey joints over the table are not)
        support = (support > 0) & valid & (z < table_z + cfg.support_max)
        blobs: list[Blob] = []
        frame = {"cam": cam, "depth": depth, "z": z, "t": t, "table_z": table_z, "support": support}
        for name in self.seg.names:
            c = cfg.classes[name]
            own = masks[name]
            if cv2.countNonZero(own) < c.min_pixels:
                continue
            # work in the bounding box of the class's pixels only
            bx, by, bw, bh = cv2.boundingRect(own)
            own = own[by : by + bh, bx : bx + bw]
            if c.flat:  # a flat area lies on the table: red/blue robot parts above it are not it
                zr = z[by : by + bh, bx : bx + bw]
                own = own & ((np.abs(zr - table_z) <= c.max_height + cfg.height_tol).view(np.uint8) * 255)
                if cv2.countNonZero(own) < c.min_pixels:
                    continue
            region = name == "basket" or c.flat
            if self._open is not None:  # isolated pixels (sensor noise in dim light) are no object
                own = cv2.morphologyEx(own, cv2.MORPH_OPEN, self._open)
            # components: fragments of one object (split by noise) joined by a closing
            mask = cv2.morphologyEx(own, cv2.MORPH_CLOSE, self._close if region else self._join)
            n, cc = cv2.connectedComponents(mask, connectivity=8)
            if n < 2:
                continue
            ys, xs = np.nonzero(own)
            lab = cc[ys, xs]
            ys += by
            xs += bx
            keep = valid[ys, xs]
            ys, xs, lab = ys[keep], xs[keep], lab[keep]
            if c.single:  # one instance: the big components near the largest one are part of it
                lab = np.where(_near_largest(ys, xs, lab, n, c.min_pixels)[lab], 1, 0)
                ys, xs, lab = ys[lab > 0], xs[lab > 0], lab[lab > 0]
            order = np.argsort(lab, kind="stable")
            ys, xs, lab = ys[order], xs[order], lab[order]
            cuts = np.flatnonzero(np.diff(lab)) + 1
            starts = np.concatenate([[0], cuts])
            ends = np.concatenate([cuts, [len(lab)]])
            for a, b in zip(starts, ends, strict=True):
                if b - a < c.min_pixels:
                    continue
                py, px = ys[a:b], xs[a:b]
                blob = self._blob(name, c, py, px, frame)
                if blob is None or region or c.footprint <= 0:
                    if blob is not None:
                        blobs.append(blob)
                    continue
                k = int(round(blob.extra["top_area"] / c.footprint))
                if k < 2:
                    blobs.append(blob)
                    continue
                # touching bricks of one colour: split the blob by k-means on the top points
                P = blob.extra["points"]
                top = blob.extra["top_points"][:, :2].astype(np.float32)
                cv2.setRNGSeed(0)
                k = min(k, 6, len(top))
                _, _, centres = cv2.kmeans(
                    top, k, None, (cv2.TERM_CRITERIA_EPS + cv2.TERM_CRITERIA_MAX_ITER, 20, 1e-4), 3,
                    cv2.KMEANS_PP_CENTERS,
                )
                dist = np.linalg.norm(P[:, None, :2] - centres[None, :, :], axis=2)
                part = np.argmin(dist, axis=1)
                for j in range(k):
                    sel = part == j
                    if sel.sum() >= c.min_pixels:
                        sub = self._blob(name, c, py[sel], px[sel], frame)
                        if sub is not None:
                            blobs.append(sub)
        return blobs, stats

    def _blob(self, name: str, c: ColourClass, py: np.ndarray, px: np.ndarray, f: dict) -> Blob | None:
        """Describe the pixels (py, px) of one component in the base frame; None if not this class."""
        cfg = self.cfg
        cam, depth, z, t, table_z = f["cam"], f["depth"], f["z"], f["t"], f["table_z"]
        region = name == "basket" or c.flat
        npx = len(py)
        d = depth[py, px]
        P = cam.rays[py, px] * d[:, None] + t
        pz = P[:, 2]
        top = _kth(pz, 0.9)
        band = P[pz >= top - cfg.top_band]
        pos = band.mean(axis=0).astype(np.float64)
        lo, hi = band[:, :2].min(axis=0), band[:, :2].max(axis=0)
        if region:  # occluded in places: the centre of its extent, not of what shows
            pos[:2] = (lo + hi) / 2
        x0, x1, y0, y1 = int(px.min()), int(px.max()) + 1, int(py.min()), int(py.max()) + 1
        if region:
            sup = table_z
        else:  # support: table / area pixels in a ring around the blob
            m = cfg.ground_margin
            H, W = depth.shape
            Y0, Y1, X0, X1 = max(0, y0 - m), min(H, y1 + m), max(0, x0 - m), min(W, x1 + m)
            rz = z[Y0:Y1, X0:X1][f["support"][Y0:Y1, X0:X1]]
            sup = _kth(rz, 0.5) if rz.size >= 4 else table_z
        height = max(0.0, top - sup)
        rng = _kth(d, 0.5)
        px_area = (rng * rng) / (cam.fx * cam.fy)  # m^2 of one pixel at this range
        area = npx * px_area
        if not (c.min_area <= area <= c.max_area):
            return None
        if height > c.max_height + (cfg.height_tol if c.flat else 0.0):
            return None
        if height < c.min_height:  # depth support: a colour patch flat on the table is no brick
            return None
        px_m = rng / cam.fx  # one pixel on the top face
        ext = hi - lo
        size = np.array([ext[0] + px_m, ext[1] + px_m, 0.0 if c.flat else height])
        hull = cv2.convexHull(np.stack([px, py], axis=1).astype(np.int32)) if region else None
        return Blob(
            cls=name, pixels=npx, centroid_px=(float(px.mean()), float(py.mean())),
            bbox=(x0, y0, x1 - x0, y1 - y0), position=pos, size=size, top=top,
            support=sup, height=height, area=area, hull=hull,
            extra={"top_area": len(band) * px_area, "points": P, "top_points": band},
        )
