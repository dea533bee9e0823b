"""The camera sensor model: seeded, noise that grows (relative to the signal) as light falls, off switch."""

from __future__ import annotations

import msgspec
import numpy as np
import pytest

from services.sim_baxter.config import SensorNoiseConfig, SimConfig
from services.sim_baxter.sensor_noise import SensorNoise


def _flat(value: int, shape=(240, 320, 3)) -> np.ndarray:
    return np.full(shape, value, np.uint8)


def test_same_seed_camera_tick_gives_the_same_frame() -> None:
    n = SensorNoise(SensorNoiseConfig())
    img = np.random.default_rng(3).integers(0, 256, (240, 320, 3), dtype=np.uint8)
    a = n.apply(img, 7, "ceiling", 12)
    assert np.array_equal(a, SensorNoise(SensorNoiseConfig()).apply(img, 7, "ceiling", 12))
    assert a.dtype == np.uint8 and a.shape == img.shape
    assert not np.array_equal(a, img)
    # another tick, camera or seed: other noise
    for args in ((7, "ceiling", 13), (7, "head", 12), (8, "ceiling", 12)):
        assert not np.array_equal(a, n.apply(img, *args)), args


def test_noise_matches_shot_plus_read_noise_and_is_unbiased() -> None:
    cfg = SensorNoiseConfig(gain=0.25, read_noise=45.0)
    n = SensorNoise(cfg)
    for d in (40, 120, 200):
        out = n.apply(_flat(d), 0, "ceiling", d).astype(np.float64)
        want = np.sqrt(cfg.gain * d + (cfg.gain * cfg.read_noise) ** 2)
        assert out.std() == pytest.approx(want, rel=0.05), d
        assert out.mean() == pytest.approx(d, abs=0.2), d


def test_relative_noise_grows_as_the_light_falls() -> None:
    n = SensorNoise(SensorNoiseConfig())
    snr = []
    for d in (230, 120, 60, 30, 12):  # the table from full light to dark
        out = n.apply(_flat(d), 1, "ceiling", 0).astype(np.float64)
        snr.append(out.mean() / out.std())
    assert all(a > b for a, b in zip(snr, snr[1:], strict=False)), snr
    assert snr[0] > 10 and snr[-1] < 2, snr


def test_disabled_returns_the_frame_unchanged() -> None:
    img = np.random.default_rng(0).integers(0, 256, (24, 32, 3), dtype=np.uint8)
    out = SensorNoise(SensorNoiseConfig(enabled=False)).apply(img, 0, "ceiling", 0)
    assert np.array_equal(out, img)


def test_bad_config_and_bad_frames_are_rejected() -> None:
    with pytest.raises(msgspec.ValidationError, match="gain"):
        msgspec.convert({"camera_noise": {"gain": 0.0}}, SimConfig)
    with pytest.raises(msgspec.ValidationError, match="read_noise"):
        msgspec.convert({"camera_noise": {"read_noise": -1.0}}, SimConfig)
    with pytest.raises(msgspec.ValidationError):
        msgspec.convert({"camera_noise": {"gian": 1.0}}, SimConfig)
    with pytest.raises(ValueError, match="uint8"):
        SensorNoise(SensorNoiseConfig()).apply(np.zeros((4, 4, 3), np.float32), 0, "ceiling", 0)


def test_sim_frames_carry_the_noise_and_depth_does_not() -> None:
    """In the simulator: noisy RGB (more so in the dark), depth as rendered, same seed same frames."""
    from services.sim_baxter.scenario import load_scenario, scenario_path
    from services.sim_baxter.sim import Sim

    sc = load_scenario(scenario_path("operational"))
    sims = [Sim(SimConfig(scenario="operational", ack_from=[], camera_noise=SensorNoiseConfig(enabled=e)), sc)
            for e in (True, False)]
    try:
        rel = {}
        for lv in (1.0, 0.1):
            frames = []
            for sim in sims:
                sim.light.level = lv
                sim.world.set_lamp(lv)
                frames.append({img.camera: img for _, img in sim.render(5)})
            noisy, clean = frames
            assert noisy["ceiling"].depth == clean["ceiling"].depth
            a = np.frombuffer(noisy["ceiling"].data, np.uint8).astype(np.float64)
            b = np.frombuffer(clean["ceiling"].data, np.uint8).astype(np.float64)
            rel[lv] = (a - b).std() / b.mean()
            assert {i.camera: i.data for _, i in sims[0].render(5)}["ceiling"] == noisy["ceiling"].data
        assert 0 < rel[1.0] < 0.1 < rel[0.1], rel
    finally:
        for sim in sims:
            sim.close()
