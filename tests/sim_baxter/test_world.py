"""The world's rules in-process (the Sim without the bus): scenario validation, assembly,
storage, basket, the operators' conditions, supply and timeline."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pybullet as p
import pytest
import yaml

from services.sim_baxter.config import SimConfig
from services.sim_baxter.scenario import ScenarioError, load_scenario, scenario_path
from services.sim_baxter.sim import Sim
from services.sim_baxter.world import TABLE_TOP
from tests.sim_baxter.helpers import in_process_sim as _sim
from tests.sim_baxter.helpers import tick_sim as _tick

SCENARIOS = Path(__file__).resolve().parents[2] / "experiments" / "scenarios"


@pytest.mark.parametrize("name", ["bootstrap", "operational"])
def test_shipped_scenarios_validate(name: str) -> None:
    sc = load_scenario(scenario_path(name))
    assert sc.name == name and sc.objects


@pytest.mark.parametrize(("patch", "field"), [
    (lambda d: d["objects"][0].update(size=[0.04, 0.04]), "$.objects[0].size"),
    (lambda d: d["objects"][1].update(cls="teapot"), "$.objects[1].cls"),
    (lambda d: d["objects"][1].update(name=d["objects"][0]["name"]), "$.objects[1].name"),
    (lambda d: d["objects"][2].update(colour="red"), "$.objects[2]"),
    (lambda d: d.update(light={"initial": 2.0}), "$.light.initial"),
    (lambda d: d.update(operators=[{"role": "verifier", "arrive": {"min": 5, "max": 1}}]), "$.operators[0].arrive"),
])
def test_scenario_errors_name_the_field(tmp_path: Path, patch, field: str) -> None:  # noqa: ANN001
    data = yaml.safe_load((SCENARIOS / "bootstrap.yaml").read_text())
    patch(data)
    path = tmp_path / "bad.yaml"
    path.write_text(yaml.safe_dump(data))
    with pytest.raises(ScenarioError) as exc:
        load_scenario(path)
    assert exc.value.field.startswith(field), str(exc.value)
    assert "bad.yaml" in str(exc.value)


def _place(sim: Sim, name: str, x: float, y: float, z: float | None = None) -> None:
    o = sim.world.objects[name]
    z = TABLE_TOP + o.size[2] / 2 + 0.001 if z is None else z
    p.resetBasePositionAndOrientation(o.body, [x, y, z], [0, 0, 0, 1], physicsClientId=sim.cid)
    p.resetBaseVelocity(o.body, [0, 0, 0], [0, 0, 0], physicsClientId=sim.cid)


def _stack(sim: Sim, green: str, orange: str, x: float, y: float) -> None:
    _place(sim, green, x, y)
    _place(sim, orange, x, y, TABLE_TOP + 0.04 + 0.02 + 0.002)


def test_assembly_storage_and_supply(tmp_path: Path) -> None:
    sim = _sim(tmp_path)
    try:
        t = sim.truth(0)
        assert t.bricks_on_table == 2 and t.assembled == 0 and t.button_present
        _stack(sim, "green_brick_1", "orange_brick_1", 0.62, -0.40)  # in the storage area
        _tick(sim)
        t = sim.truth(sim.tick)
        assert t.assembled == 1 and t.stored == 1 and t.bricks_on_table == 0
        assert any(e.kind == "assembled" for e in sim.take_events())
        # the supply puts new bricks on the table after refill_delay_ticks
        _tick(sim, 3)
        t = sim.truth(sim.tick)
        assert t.bricks_on_table == 2, t
        names = {o.name for o in t.objects}
        assert {"green_brick_s1", "orange_brick_s1"} <= names
        # an assembled piece is one body for the gripper: lifting the orange carries the green
        sim.grasper._attach("right", "orange_brick_1", sim.world.objects["orange_brick_1"].body)
        assert sim.held_piece("right") == "green_brick_1"
        assert sim.held_names() == {"green_brick_1", "orange_brick_1"}
        sim.robot.gripper("right", 0.0)
        sim.sample()
        assert sim.truth(sim.tick).stored == 0  # a held piece is not in storage
        sim.grasper.release("right")
    finally:
        sim.close()


def test_verifier_counts_each_piece_shown_once_then_thumbs_up(tmp_path: Path) -> None:
    sim = _sim(tmp_path, operators=[{"role": "verifier", "arrive": {"min": 2, "max": 2}, "leave_after_thumbs": 2}],
               supply={"enabled": False})
    try:
        _stack(sim, "green_brick_1", "orange_brick_1", 0.62, -0.40)
        _tick(sim, 2)
        t = sim.truth(sim.tick)
        assert t.humans_present == ["verifier"] and t.stored == 1 and t.thumbs_up == []
        # hold the piece up towards the humans: 0.3 m above the table, x 0.7
        tip, _ = sim.robot.link_pose("right_gripper")
        _place(sim, "orange_brick_1", *tip[:2], tip[2])
        _place(sim, "green_brick_1", *tip[:2], tip[2] - 0.04)
        sim.robot.gripper("right", 0.0)  # closed: the grasp is kept
        sim.grasper._attach("right", "orange_brick_1", sim.world.objects["orange_brick_1"].body)
        assert tip[0] >= sim.cfg.show_min_x and tip[2] >= TABLE_TOP + sim.cfg.show_min_height
        _tick(sim)  # held up for 1 s: shorter than show_dwell, a glance is not an inspection
        assert sim.cfg.show_dwell > 1.0
        assert [e.kind for e in sim.take_events()].count("piece_shown") == 0
        _tick(sim)
        kinds = [e.kind for e in sim.take_events()]
        assert kinds.count("piece_shown") == 1, kinds
        t = sim.truth(sim.tick)
        assert t.verified == 1
        _tick(sim)
        t = sim.truth(sim.tick)
        assert t.thumbs_up == ["verifier"], t
        _tick(sim, 2)
        assert sim.truth(sim.tick).humans_present == []
        assert [e.kind for e in sim.take_events()].count("piece_shown") == 0  # once per piece
    finally:
        sim.close()


def test_collector_brings_basket_waits_for_n_pieces_and_takes_them(tmp_path: Path) -> None:
    sim = _sim(tmp_path, operators=[{"role": "collector", "arrive": {"min": 1, "max": 1}, "basket_target": 1,
                                     "leave_after_thumbs": 1}], supply={"enabled": False})
    try:
        _tick(sim)
        t = sim.truth(sim.tick)
        basket = next(o for o in t.objects if o.cls == "basket")
        assert t.humans_present == ["collector"] and t.in_basket == 0
        bx, by = basket.position[:2]
        _stack(sim, "green_brick_1", "orange_brick_1", bx, by)
        p.resetBasePositionAndOrientation(sim.world.objects["green_brick_1"].body, [bx, by, TABLE_TOP + 0.01 + 0.021],
                                          [0, 0, 0, 1], physicsClientId=sim.cid)
        _place(sim, "orange_brick_1", bx, by, TABLE_TOP + 0.01 + 0.04 + 0.02 + 0.002)
        _tick(sim)
        t = sim.truth(sim.tick)
        assert t.assembled == 1 and t.in_basket == 1, t
        assert t.thumbs_up == ["collector"]  # satisfied as soon as the basket holds its N
        _tick(sim)
        t = sim.truth(sim.tick)
        assert t.humans_present == [] and not any(o.cls == "basket" for o in t.objects)
        assert sim.collected == 1 and t.assembled == 0
    finally:
        sim.close()


def test_timeline_button_removed_bricks_run_out_and_helper_refills(tmp_path: Path) -> None:
    sim = _sim(tmp_path, events=[{"at": {"min": 2, "max": 2}, "kind": "remove_button"},
                                 {"at": {"min": 2, "max": 2}, "kind": "bricks_run_out"}],
               light={"decay_per_tick": 0.0}, helper={"delay_ticks": 1, "stay_ticks": 2})
    try:
        _tick(sim, 2)
        t = sim.truth(sim.tick)
        assert not t.button_present
        kinds = [e.kind for e in sim.take_events()]
        assert "button_removed" in kinds and "bricks_ran_out" in kinds
        for name in ("green_brick_1", "orange_brick_1"):  # take the bricks away: none left
            sim.world.remove(name)
        _tick(sim, 4)
        assert sim.truth(sim.tick).bricks_on_table == 0  # no refill after the run-out
        sim.say("help", "help")
        _tick(sim, 2)
        t = sim.truth(sim.tick)
        assert "helper" in t.humans_present
        assert t.bricks_on_table == 2 * sim.sc.supply.helper_refill
        assert "helper_brings_bricks" in [e.kind for e in sim.take_events()]
    finally:
        sim.close()


def test_same_seed_same_world_other_seed_other_world(tmp_path: Path) -> None:
    def positions(seed: int) -> list[list[float]]:
        sim = Sim(SimConfig(cameras=False, seed=seed), load_scenario(scenario_path("operational")))
        try:
            _tick(sim, 2)
            return [o.position for o in sim.truth(sim.tick).objects]
        finally:
            sim.close()

    a, b, c = positions(3), positions(3), positions(4)
    assert a == b and a != c
    assert np.allclose(np.array(a)[:, 2], np.array(c)[:, 2], atol=1e-3)


def test_full_render_loads_meshes() -> None:
    sim = Sim(SimConfig(cameras=True, render="full"), load_scenario(scenario_path("bootstrap")))
    try:
        frames = sim.render(0)
        assert len(frames) == 2 and frames[0][1].width == 320
    finally:
        sim.close()


def test_operators_config_keeps_only_the_named_roles() -> None:
    """The Fig. 9 sweep's scenarios: operators=[] / [verifier] / [collector] / both."""
    sc = load_scenario(scenario_path("operational"))
    arrivals = {}
    for roles in (None, [], ["verifier"], ["collector"]):
        sim = Sim(SimConfig(cameras=False, seed=5, operators=roles), sc)
        try:
            arrivals[str(roles)] = {o.role: o.arrive_tick for o in sim.ops}
        finally:
            sim.close()
    assert set(arrivals["None"]) == {"verifier", "collector"}
    assert arrivals["[]"] == {}
    assert arrivals["['verifier']"] == {"verifier": arrivals["None"]["verifier"]}
    assert arrivals["['collector']"] == {"collector": arrivals["None"]["collector"]}


def test_finger_gaps_by_ray_casts() -> None:
    """The gripper geometry documented in contract "The experiment world", measured."""
    sim = Sim(SimConfig(cameras=False), load_scenario(scenario_path("bootstrap")))
    r = sim.robot

    def gap(depth: float) -> float:
        base, ax, cl = r.gripper_axis("right")
        c = base + ax * depth
        total = 0.0
        for sgn in (1, -1):
            hit = p.rayTest(c.tolist(), (c + sgn * cl * 0.1).tolist(), physicsClientId=sim.cid)[0]
            assert hit[0] == r.body
            total += hit[2] * 0.1
        return total

    try:
        got = {}
        for opening in (0.0, 1.0):
            r.gripper("right", opening)
            for _ in range(10):
                sim.sample()
            assert abs(r.opening("right") - opening) < 0.02
            got[opening] = (gap(0.08), gap(0.12))  # (pads, tips)
        assert abs(got[0.0][1] - 0.026) < 0.001 and abs(got[1.0][1] - 0.058) < 0.001, got
        assert abs(got[0.0][0] - 0.040) < 0.001 and abs(got[1.0][0] - 0.072) < 0.001, got
    finally:
        sim.close()


def test_the_task_chain_physically(tmp_path: Path) -> None:
    """Pick green -> assembly area; orange onto it (snaps); the piece -> storage; supply refills.
    Joint targets from the test's own IK, the arm driven by the sim's joint control."""
    from motive.messages import GripperCommand, JointCommand
    from tests.sim_baxter.helpers import IK

    sim = _sim(tmp_path, light={"decay_per_tick": 0.0})
    ik = IK()

    def pos(name: str) -> np.ndarray:
        return np.array(p.getBasePositionAndOrientation(sim.world.objects[name].body, physicsClientId=sim.cid)[0])

    def go(target, ticks: float = 2.0, n: int = 2) -> None:  # noqa: ANN001
        start = sim.robot.link_pose("right_gripper")[0]
        for a in np.linspace(0, 1, n + 1)[1:]:
            names, q, _, _ = sim.robot.joint_states()
            jn, jv = ik.solve((start + (np.asarray(target) - start) * a).tolist(), dict(zip(names, q, strict=True)))
            sim.joint_command(JointCommand(tick=0, limb="right", mode="position", names=jn, values=jv, speed=0.8), "right")
            _tick(sim, max(1, int(ticks / n)))

    def grip(action: str) -> None:
        sim.gripper_command(GripperCommand(tick=0, side="right", action=action), "right")
        _tick(sim)

    def pick(name: str) -> None:
        g = pos(name)
        grip("open")
        go(g + [0, 0, 0.12], 1, 1)
        go(g, 2, 2)
        grip("close")
        go(g + [0, 0, 0.15], 1, 1)
        assert sim.grasper.holding("right") == name

    def place(xy, z: float) -> None:  # noqa: ANN001
        go([xy[0], xy[1], z + 0.12], 1, 1)
        go([xy[0], xy[1], z], 2, 2)
        grip("open")
        go([xy[0], xy[1], z + 0.12], 1, 1)

    try:
        pick("green_brick_1")
        place([0.72, -0.20], -0.157)  # the assembly area
        assert sim.pieces.in_area("assembly_area", set()) == ["green_brick_1"]
        pick("orange_brick_1")
        g = pos("green_brick_1")
        place(g[:2], -0.116)  # on top of the green brick
        t = sim.truth(sim.tick)
        assert t.assembled == 1 and t.stored == 0
        pick("orange_brick_1")  # the piece, by its top brick
        assert pos("green_brick_1")[2] > -0.10  # the green one comes along
        place([0.62, -0.40], -0.115)  # the storage area
        t = sim.truth(sim.tick)
        assert t.stored == 1 and t.assembled == 1, t
        kinds = [e.kind for e in sim.take_events()]
        assert "assembled" in kinds and kinds.count("brick_supplied") == 2, kinds
        assert t.bricks_on_table == 2
    finally:
        sim.close()


def test_everything_in_the_bootstrap_scene_is_pushable() -> None:
    """The closed gripper sweeping along +x through an object pushes it (section 4.2).

    The closed finger tips are 0.026 m apart: an object narrower than that, centred on the
    gripper, passes between them; so the sweep is offset sideways by 0.02 m to hit it with
    one finger (the contract says so)."""
    from motive.messages import GripperCommand, JointCommand
    from tests.sim_baxter.helpers import IK

    sim = Sim(SimConfig(cameras=False), load_scenario(scenario_path("bootstrap")))
    ik = IK()

    def pos(name: str) -> np.ndarray:
        return np.array(p.getBasePositionAndOrientation(sim.world.objects[name].body, physicsClientId=sim.cid)[0])

    def go(target, ticks: int = 2, n: int = 2) -> None:  # noqa: ANN001
        start = sim.robot.link_pose("right_gripper")[0]
        for a in np.linspace(0, 1, n + 1)[1:]:
            names, q, _, _ = sim.robot.joint_states()
            jn, jv = ik.solve((start + (np.asarray(target) - start) * a).tolist(), dict(zip(names, q, strict=True)))
            sim.joint_command(JointCommand(tick=0, limb="right", mode="position", names=jn, values=jv, speed=0.4), "right")
            _tick(sim, max(1, ticks // n))

    try:
        sim.gripper_command(GripperCommand(tick=0, side="right", action="close"), "right")
        for name in ("orange_block", "box"):  # the narrow ones (the button is like the box)
            before = pos(name)
            dy = 0.02 if sim.world.objects[name].size[1] < 0.03 else 0.0
            go(before + [-0.07, dy, 0.10])
            go(before + [-0.07, dy, -0.005], 2, 2)
            go(before + [0.05, dy, -0.005], 3, 3)  # sweep 12 cm forward through it
            after = pos(name)
            go(after + [0, 0, 0.12], 2, 1)
            assert after[0] - before[0] > 0.015 and np.linalg.norm(after[:2] - before[:2]) > 0.025, (name, before, after)
            assert not sim.grasper.holding("right")
    finally:
        sim.close()


def test_camera_info_projects_known_points_onto_the_images() -> None:
    """CameraInfo (intrinsics + optical-frame pose in base) maps a badge and a brick to where
    cv2.aruco and the colour blob find them; the depth there is the metric z-distance."""
    import cv2

    from services.sim_baxter import humans
    from services.sim_baxter.config import SensorNoiseConfig

    # geometry only: the noise-free frames (the sensor model has its own tests)
    sim = Sim(SimConfig(camera_noise=SensorNoiseConfig(enabled=False)), load_scenario(scenario_path("operational")))
    try:
        humans.place(sim.cid, sim.bodies["verifier"], True, False)
        (cinfo, cimg), (hinfo, himg) = sim.render(0)

        def project(info, x: np.ndarray) -> np.ndarray:  # noqa: ANN001
            rot = np.array(p.getMatrixFromQuaternion(info.pose.orientation)).reshape(3, 3)
            xc = rot.T @ (x - np.array(info.pose.position))
            return np.array([info.fx * xc[0] / xc[2] + info.cx, info.fy * xc[1] / xc[2] + info.cy, xc[2]])

        badge = np.array(p.getBasePositionAndOrientation(sim.bodies["verifier"].parts[3][0], physicsClientId=sim.cid)[0])
        badge_front = badge - [humans.BADGE_SIZE / 2, 0, 0]
        rgb = np.frombuffer(himg.data, np.uint8).reshape(240, 320, 3)
        det = cv2.aruco.ArucoDetector(cv2.aruco.getPredefinedDictionary(cv2.aruco.DICT_4X4_50),
                                      cv2.aruco.DetectorParameters())
        corners, ids, _ = det.detectMarkers(cv2.cvtColor(rgb, cv2.COLOR_RGB2GRAY))
        assert ids is not None and list(ids.ravel()) == [humans.BADGE_ID["verifier"]]
        assert np.linalg.norm(project(hinfo, badge_front)[:2] - corners[0][0].mean(0)) < 1.5

        top = np.array(p.getBasePositionAndOrientation(sim.world.objects["green_brick_1"].body,
                                                       physicsClientId=sim.cid)[0]) + [0, 0, 0.02]
        img = np.frombuffer(cimg.data, np.uint8).reshape(240, 320, 3).astype(int)
        green = (img[:, :, 1] > img[:, :, 0] + 60) & (img[:, :, 1] > img[:, :, 2] + 40)
        ys, xs = np.nonzero(green)
        u, v, z = project(cinfo, top)
        assert abs(xs.mean() - u) < 2.5 and abs(ys.mean() - v) < 2.5, ((u, v), (xs.mean(), ys.mean()))
        depth = np.frombuffer(cimg.depth, "<f4").reshape(240, 320)
        assert abs(depth[int(round(v)), int(round(u))] - z) < 0.003
    finally:
        sim.close()


def test_an_assembled_piece_at_rest_stays_where_it_was_put(tmp_path: Path) -> None:
    """The weld of orange on green does not propel the piece (its bricks do not collide with
    each other as well: that contact fought the constraint and slid pieces out of storage)."""
    sim = _sim(tmp_path)
    try:
        _place(sim, "green_brick_1", 0.62, -0.40)
        _place(sim, "orange_brick_1", 0.624, -0.397, TABLE_TOP + 0.04 + 0.02 + 0.002)
        _tick(sim)
        assert sim.truth(sim.tick).assembled == 1
        body = sim.world.objects["green_brick_1"].body
        x0 = np.array(p.getBasePositionAndOrientation(body, physicsClientId=sim.cid)[0])
        _tick(sim, 60)
        x1 = np.array(p.getBasePositionAndOrientation(body, physicsClientId=sim.cid)[0])
        assert np.linalg.norm(x1[:2] - x0[:2]) < 0.005, x1 - x0
    finally:
        sim.close()


def test_the_helper_counts_only_bricks_the_robot_can_assemble(tmp_path: Path) -> None:
    """A green brick lying in the storage area and an orange one beside the green in the
    assembly area are no pair to assemble: the helper brings bricks (he found "nothing to do"
    and the learned G8 -> G3 was forgotten)."""
    sim = _sim(tmp_path)
    try:
        assert not sim.pieces.no_pair()  # one green, one orange loose on the table
        _place(sim, "green_brick_1", 0.62, -0.40)  # in the storage area
        assert sim.pieces.no_pair()
        _place(sim, "green_brick_1", 0.59, -0.05)
        _place(sim, "orange_brick_1", 0.72, -0.20)  # in the assembly area, on the table
        assert sim.pieces.no_pair()
        _place(sim, "orange_brick_1", 0.66, -0.03)
        assert not sim.pieces.no_pair()
    finally:
        sim.close()
