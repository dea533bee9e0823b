"""Calibrate perception's ambient-light estimate: brightness of the ceiling image -> [0, 1].

Procedure (documented in docs/perception.md):

1. Step the room light through known levels. Here the simulator is driven in-process (the
   calibration tool is an observer: it may read the simulator's true level; perception
   never does). On a real robot, dim the room in steps and read a lux meter, normalised
   to [0, 1] between "dark" and "full light".
2. At each level, run perception's own brightness measure on the ceiling frame as the
   camera delivers it (with the simulator's default camera noise, ``camera_noise``)
   (``services.perception.light.brightness`` over the detector's frame statistics).
3. Fit ``services.perception.light.calibrate`` (isotonic piecewise-linear) and paste the
   printed ``light:`` block into the perception config (or the defaults in config.py).

Run: ``python bench/calibrate_light.py [--levels 11] [--scenario operational]``.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from services.perception import light as lightmod  # noqa: E402
from services.perception.config import Config  # noqa: E402
from services.perception.objects import CameraModel, ObjectDetector  # noqa: E402


def measure_sim(levels: list[float], scenario: str, seeds: list[int]) -> list[tuple[float, float]]:
    from services.sim_baxter.config import SimConfig
    from services.sim_baxter.scenario import load_scenario, scenario_path
    from services.sim_baxter.sim import Sim

    cfg = Config()
    det = ObjectDetector(cfg.objects)
    sim = Sim(SimConfig(scenario=scenario, ack_from=[]), load_scenario(scenario_path(scenario)))
    out = []
    try:
        for seed in seeds:
            sim.reset(seed)
            for lv in levels:
                sim.light.level = lv
                sim.world.set_lamp(lv)
                frames = {img.camera: (img, info) for info, img in sim.render(0)}
                img, info = frames[cfg.ceiling]
                rgb = np.frombuffer(img.data, np.uint8).reshape(img.height, img.width, 3)
                depth = np.frombuffer(img.depth, "<f4").reshape(img.height, img.width)
                _, stats = det.detect(rgb, depth, CameraModel.from_info(info))
                out.append((lightmod.brightness(stats, cfg.light.source), lv))
    finally:
        sim.close()
    return out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--levels", type=int, default=11)
    ap.add_argument("--scenario", default="operational")
    ap.add_argument("--seeds", type=int, default=2)
    args = ap.parse_args()
    levels = [float(v) for v in np.linspace(0.0, 1.0, args.levels)]
    samples = measure_sim(levels, args.scenario, list(range(args.seeds)))
    br, lv = lightmod.calibrate(samples, bins=args.levels)
    for b, lev in samples:
        print(f"level {lev:.3f}  brightness {b:7.2f}")
    print("light:")
    print(f"  brightness: {br}")
    print(f"  level: {lv}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
