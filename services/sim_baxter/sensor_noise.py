"""Camera sensor noise: what a real colour camera adds to a rendered frame in dim light.

The renderer gives the noise-free image at the camera's fixed exposure: its values (DN,
0..255) already scale with the room light (``light.py`` scales the shading coefficients),
so they stand for the irradiance integrated over one exposure. The sensor turns that into
photoelectrons and back into 8-bit values:

- signal: ``e = DN / gain`` photoelectrons per pixel and channel (``gain``: DN per
  electron at the camera's fixed ISO; full scale = ``255 / gain`` electrons);
- photon shot noise: Poisson with mean ``e`` (Gaussian with variance ``e``, the usual
  approximation, clipped at zero);
- read noise: Gaussian, ``read_noise`` electrons rms, independent per pixel and channel;
- quantisation: back to DN (``x gain``), rounded and clipped to uint8.

Per-pixel SNR = e / sqrt(e + read_noise^2): high in bright light, where shot noise is a few
DN, and near 1 in the dark, where hue (what perception segments colours on) is lost.
Depth is not touched: an RGB-D depth sensor projects its own infrared pattern and does not
depend on the visible light.

Reproducible: the noise of a frame is drawn from OpenCV's generator (``cv2.randn``, 4x
faster than numpy's), seeded right before the draw from (the sim's seed, the camera, the
tick), so a run with one seed gives the same frames whatever else ran.
Cost: about 1.5 ms per 320x240 frame on this machine (bench: ``python -m
services.sim_baxter.sensor_noise``).
"""

from __future__ import annotations

import zlib

import cv2
import numpy as np

from services.sim_baxter.config import SensorNoiseConfig


class SensorNoise:
    """Applies :class:`SensorNoiseConfig`'s sensor model to uint8 RGB frames."""

    def __init__(self, cfg: SensorNoiseConfig) -> None:
        if cfg.gain <= 0 or cfg.read_noise < 0:
            raise ValueError(
                f"camera_noise: gain must be > 0 and read_noise >= 0 (got {cfg.gain}, {cfg.read_noise})"
            )
        self.cfg = cfg
        g = cfg.gain
        # standard deviation (DN) of a pixel of noise-free value d: shot g*d plus read (g*r)^2
        self._sd = np.sqrt(g * np.arange(256, dtype=np.float64) + (g * cfg.read_noise) ** 2).astype(np.float32)

    @staticmethod
    def frame_seed(seed: int, camera: str, tick: int) -> int:
        """The seed of one frame's noise: a hash of (seed, camera, tick)."""
        return zlib.crc32(f"{int(seed)}/{camera}/{int(tick)}".encode()) & 0x7FFFFFFF

    def sigma(self, value: np.ndarray | int) -> np.ndarray:
        """Noise standard deviation (DN) at noise-free value(s) 0..255."""
        return self._sd[np.asarray(value, dtype=np.uint8)]

    def apply(self, rgb: np.ndarray, seed: int, camera: str, tick: int) -> np.ndarray:
        """The frame as the sensor reads it (a new uint8 array; ``rgb`` is not changed)."""
        if not self.cfg.enabled:
            return rgb
        if rgb.dtype != np.uint8:
            raise ValueError(f"camera_noise: expected a uint8 frame, got {rgb.dtype}")
        h, w = rgb.shape[:2]
        flat = np.ascontiguousarray(rgb).reshape(h, -1)
        z = np.empty(flat.shape, np.float32)
        cv2.setRNGSeed(self.frame_seed(seed, camera, tick))
        cv2.randn(z, 0.0, 1.0)
        z *= cv2.LUT(flat, self._sd)  # each pixel's standard deviation from its noise-free value
        z += flat
        np.clip(z, 0.0, 255.0, out=z)
        return np.rint(z, out=z).astype(np.uint8).reshape(rgb.shape)


def _bench() -> None:
    import time

    n = SensorNoise(SensorNoiseConfig())
    rgb = np.random.default_rng(0).integers(0, 256, (240, 320, 3), dtype=np.uint8)
    n.apply(rgb, 0, "ceiling", 0)
    t0 = time.perf_counter()
    for k in range(100):
        n.apply(rgb, 0, "ceiling", k)
    print(f"sensor noise: {(time.perf_counter() - t0) * 10:.2f} ms per 320x240 RGB frame")


if __name__ == "__main__":
    _bench()
