"""The simulator's speed settings change nothing a camera sees: culling what a camera cannot
see (the floor from the ceiling camera, the collision floor from every camera, the floor behind
the far wall) and filling the table and the wall in as backdrops (backdrop.py) give the same
frames as session 1's world (one floor body, everything drawn); the physics rate is checked
against the sensor rate."""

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
    cfgs = {cull: SimConfig(scenario="operational", cull_unseen=cull, fill_backdrops=cull,
                            camera_noise=SensorNoiseConfig(enabled=False)) for cull in (True, False)}
    sims = {cull: Sim(cfg, sc) for cull, cfg in cfgs.items()}
    try:
        assert sims[True].unseen and not sims[False].unseen
        assert sims[True].backdrops and not sims[False].backdrops
        # the split floor: its collision body is not drawn (TinyRenderer would draw its box)
        sim = sims[True]
        assert sim.world.floor != sim.world.floor_visual
        assert not _drawn(sim, sim.world.floor)
        assert _drawn(sim, sim.world.floor_visual)  # the head camera sees the floor near the wall
        rng = np.random.default_rng(3)
        for trial in range(12):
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
        # most of these frames had their backdrop filled in (the head at large pans did not)
        assert sims[True].timing["backdrop_frames"] >= 12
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


def _set_pose(sim: Sim, pan: float, arm: dict[str, float]) -> None:
    r = sim.robot
    p.resetJointState(r.body, r.joints["head_pan"].index, pan, physicsClientId=sim.cid)
    for n, q in arm.items():
        p.resetJointState(r.body, r.joints[n].index, q, physicsClientId=sim.cid)


def test_backdrops_give_the_same_frames_with_the_arm_over_the_table_and_pieces_held_up() -> None:
    """The cases a backdrop could get wrong: the arm low over the table (its links below the
    table top are hidden by the table) and high in the head camera's view (in front of the wall),
    a piece held up to the verifier, the head panned across its range (the wall stops covering
    the frame: drawn as before), every light level; with the camera noise, as published."""
    sc = load_scenario(scenario_path("operational"))
    sims = {fill: Sim(SimConfig(scenario="operational", fill_backdrops=fill), sc) for fill in (True, False)}
    try:
        rng = np.random.default_rng(11)
        names = sims[True].robot.limb_joints["right"]
        lo = np.array([sims[True].robot.joints[n].lower for n in names])
        hi = np.array([sims[True].robot.joints[n].upper for n in names])
        filled = {"head": 0, "ceiling": 0}
        for trial in range(16):
            pan = float(np.linspace(-1.39, 1.39, 16)[trial])
            q = lo + (hi - lo) * rng.uniform(0.15, 0.85, len(names))
            arm = dict(zip(names, q.tolist(), strict=True))
            level = float(rng.uniform(0.0, 1.0))
            people = trial % 3 != 0
            frames = {}
            for fill, sim in sims.items():
                sim.light.level = level
                for body in sim.bodies.values():
                    humans.place(sim.cid, body, people, people)
                _set_pose(sim, pan, arm)
                before = dict(sim.timing)
                frames[fill] = {img.camera: (img.data, img.depth) for _info, img in sim.render(trial)}
                if fill:
                    filled["head"] += abs(pan) < 0.3 and sim.timing["backdrop_frames"] > before["backdrop_frames"]
            for cam in ("ceiling", "head"):
                assert frames[True][cam] == frames[False][cam], (trial, cam, pan)
        assert filled["head"] >= 2  # the head frames near pan 0 had the wall filled in
    finally:
        for sim in sims.values():
            sim.close()


def test_a_backdrop_covers_the_frame_only_when_its_face_fills_it() -> None:
    sc = load_scenario(scenario_path("operational"))
    sim = Sim(SimConfig(scenario="operational"), sc)
    try:
        ceiling, head = sim.cams["ceiling"], sim.cams["head"]
        sim.place_cameras()
        args = lambda cam: (cam.eye, cam.rot, cam.fx, cam.fy, cam.width, cam.height)  # noqa: E731
        assert sim.backdrops["ceiling"].covers(*args(ceiling))
        assert sim.backdrops["head"].covers(*args(head), floor_z=-0.926)
        # without the floor below it, the wall's lower edge is in the head frame
        assert not sim.backdrops["head"].covers(*args(head))
        # the ceiling camera raised 1 m: the frame sees past the table's edges
        eye = ceiling.eye.copy()
        ceiling.eye = eye + np.array([0.0, 0.0, 1.0])
        assert not sim.backdrops["ceiling"].covers(*args(ceiling))
        ceiling.eye = eye
        # the head turned far to the side: the wall ends in the frame
        _set_pose(sim, 1.3, {})
        sim.place_cameras()
        assert not sim.backdrops["head"].covers(*args(head), floor_z=-0.926)
    finally:
        sim.close()
