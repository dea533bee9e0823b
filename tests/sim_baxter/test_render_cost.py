"""The simulator's speed settings change nothing a camera sees: culling what a camera cannot
see (the floor from the ceiling camera, the collision floor from every camera, the floor behind
the far wall) gives the same frames as session 1's world (one floor body); the physics rate is
checked against the sensor rate."""

from __future__ import annotations

import numpy as np
import pybullet as p
import pytest

from services.sim_baxter import humans
from services.sim_baxter.config import SensorNoiseConfig, SimConfig
from services.sim_baxter.scenario import load_scenario, scenario_path
from services.sim_baxter.sim import Sim


def _frames(sim: Sim) -> dict[str, tuple[bytes, bytes]]:
    return {img.camera: (img.data, img.depth) for _info, img in sim.render(0)}


def _drawn(sim: Sim, body: int) -> bool:
    """Whether hiding ``body`` changes a (noise-free) frame of either camera."""
    def frames() -> list[bytes]:
        sim.place_cameras()
        return [sim.cams[c].render(sim.cid, *sim.light.coefficients()).rgb.tobytes() for c in sim.cams]

    before = frames()
    data = [(v[1], v[7]) for v in p.getVisualShapeData(body, physicsClientId=sim.cid)]
    for link, _ in data:
        p.changeVisualShape(body, link, rgbaColor=[0, 0, 0, 0], physicsClientId=sim.cid)
    after = frames()
    for link, rgba in data:
        p.changeVisualShape(body, link, rgbaColor=rgba, physicsClientId=sim.cid)
    return before != after


def test_culling_the_unseen_floor_gives_the_same_frames() -> None:
    sc = load_scenario(scenario_path("operational"))
    cfgs = {cull: SimConfig(scenario="operational", cull_unseen=cull,
                            camera_noise=SensorNoiseConfig(enabled=False)) for cull in (True, False)}
    sims = {cull: Sim(cfg, sc) for cull, cfg in cfgs.items()}
    try:
        assert sims[True].unseen and not sims[False].unseen
        # the split floor: its collision body is not drawn (TinyRenderer would draw its box)
        sim = sims[True]
        assert sim.world.floor != sim.world.floor_visual
        assert not _drawn(sim, sim.world.floor)
        assert _drawn(sim, sim.world.floor_visual)  # the head camera sees the floor near the wall
        rng = np.random.default_rng(3)
        for trial in range(8):
            # the head panned and the right arm somewhere over the table (same state in both)
            pan = float(rng.uniform(-1.3, 1.3)) if trial else 0.0
            arm = {n: float(rng.uniform(-0.4, 0.4)) for n in ("right_s0", "right_s1", "right_e1")}
            shown = {}
            level = float(rng.uniform(0.0, 1.0)) if trial else 1.0
            people = trial % 2 == 1  # every human in view, with the thumbs-up card
            for cull, sim in sims.items():
                sim.light.level = level
                for body in sim.bodies.values():
                    humans.place(sim.cid, body, people, people)
                r = sim.robot
                p.resetJointState(r.body, r.joints["head_pan"].index, pan, physicsClientId=sim.cid)
                for n, dq in arm.items():
                    q = min(r.joints[n].upper, max(r.joints[n].lower, p.getJointState(
                        r.body, r.joints[n].index, physicsClientId=sim.cid)[0] + dq))
                    p.resetJointState(r.body, r.joints[n].index, q, physicsClientId=sim.cid)
                shown[cull] = _frames(sim)
            for cam in ("ceiling", "head"):
                assert shown[True][cam] == shown[False][cam], (trial, cam)
        # the floor is drawn again after the ceiling frame (the head camera sees it)
        sim = sims[True]
        body, rgba = sim.unseen["ceiling"][0]
        assert list(p.getVisualShapeData(body, physicsClientId=sim.cid)[0][7]) == pytest.approx(rgba)
    finally:
        for sim in sims.values():
            sim.close()


def test_physics_rate_must_be_a_multiple_of_the_sensor_rate() -> None:
    sc = load_scenario(scenario_path("operational"))
    with pytest.raises(ValueError, match="physics_hz"):
        Sim(SimConfig(physics_hz=125, sensor_hz=10), sc)


def test_frames_do_not_depend_on_the_render_order() -> None:
    """The service renders (and publishes) the head frame first: the same frames, noise included."""
    sc = load_scenario(scenario_path("operational"))
    sim = Sim(SimConfig(scenario="operational"), sc)
    try:
        for tick in (3, 4):
            a = {img.camera: (img.data, img.depth, info.pose) for info, img in sim.render(tick)}
            b = {img.camera: (img.data, img.depth, info.pose)
                 for info, img in sim.render_each(tick, ("head", "ceiling"))}
            assert a == b
        assert [img.camera for _, img in sim.render_each(5, ("head", "ceiling"))] == ["head", "ceiling"]
    finally:
        sim.close()
