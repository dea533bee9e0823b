"""Ambient light from the ceiling image brightness, calibrated to [0, 1].

Measure: the median HSV value of the background (low-saturation table) pixels, which does
not depend on where the coloured objects are; ``light.source: image`` uses the whole-image
mean instead. Map: piecewise-linear through the calibration points (``light.brightness`` ->
``light.level``), clipped to [0, 1].

Calibration procedure (``python bench/calibrate_light.py``): with the robot side running,
step the room light through known levels (the simulator's true level, or a lux meter
reading normalised to [0, 1] on a real robot), collect the measured brightness at each
level, and fit with :func:`calibrate`; it writes the points as a config snippet. The fit
is isotonic (monotone non-decreasing), so the estimate is monotonic in the true level.
"""

from __future__ import annotations

import numpy as np

from services.perception.config import LightConfig


def brightness(stats: dict[str, float], source: str = "background") -> float:
    """The brightness measure of a frame from the detector's frame statistics."""
    return stats["background_v"] if source == "background" else stats["mean_v"]


def estimate(b: float, cfg: LightConfig) -> float:
    """Light level in [0, 1] for brightness ``b`` (0..255)."""
    return float(np.clip(np.interp(b, cfg.brightness, cfg.level), 0.0, 1.0))


def calibrate(samples: list[tuple[float, float]], bins: int = 12) -> tuple[list[float], list[float]]:
    """Fit calibration points from (brightness, true level) samples.

    Samples are averaged per level bin, made monotone (pool-adjacent-violators), and the
    result is returned as (brightness points, level points) for ``LightConfig``.
    """
    if len(samples) < 2:
        raise ValueError("light calibration needs at least two samples")
    a = np.asarray(sorted(samples, key=lambda s: s[1]), dtype=float)
    levels = np.unique(np.round(a[:, 1], 3))
    if len(levels) <= bins:  # a few known levels: one point each
        groups = [np.round(a[:, 1], 3) == lv for lv in levels]
    else:
        edges = np.linspace(a[:, 1].min(), a[:, 1].max() + 1e-9, bins + 1)
        groups = [(a[:, 1] >= lo) & (a[:, 1] < hi) for lo, hi in zip(edges[:-1], edges[1:], strict=True)]
    pts = [[a[m, 0].mean(), a[m, 1].mean(), m.sum()] for m in groups if m.any()]
    # pool adjacent violators on brightness (must increase with level)
    blocks = [[p[0] * p[2], p[1] * p[2], p[2]] for p in pts]
    i = 0
    while i < len(blocks) - 1:
        if blocks[i][0] / blocks[i][2] >= blocks[i + 1][0] / blocks[i + 1][2]:
            b = blocks.pop(i + 1)
            blocks[i] = [blocks[i][0] + b[0], blocks[i][1] + b[1], blocks[i][2] + b[2]]
            i = max(0, i - 1)
        else:
            i += 1
    br = [round(float(b[0] / b[2]), 3) for b in blocks]
    lv = [round(float(b[1] / b[2]), 4) for b in blocks]
    return br, lv
