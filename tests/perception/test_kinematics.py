"""Numpy forward kinematics against pybullet's, on the same Baxter URDF."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pybullet as p
import pytest

from services.perception.kinematics import ARM_JOINTS, Kinematics, default_urdf


@pytest.fixture(scope="module")
def bullet_baxter(tmp_path_factory):
    src = default_urdf()
    root = src.parent.parent
    text = src.read_text().replace("package://example-robot-data/robots/baxter_description", str(root))
    path = Path(tmp_path_factory.mktemp("urdf")) / "baxter.urdf"
    path.write_text(text)
    cid = p.connect(p.DIRECT)
    robot = p.loadURDF(str(path), useFixedBase=True, physicsClientId=cid)
    joints = {p.getJointInfo(robot, i, physicsClientId=cid)[1].decode(): i
              for i in range(p.getNumJoints(robot, physicsClientId=cid))}
    links = {p.getJointInfo(robot, i, physicsClientId=cid)[12].decode(): i
             for i in range(p.getNumJoints(robot, physicsClientId=cid))}
    yield cid, robot, joints, links
    p.disconnect(cid)


def test_fk_matches_pybullet(bullet_baxter) -> None:
    cid, robot, joints, links = bullet_baxter
    kin = Kinematics()
    rng = np.random.default_rng(3)
    base_pos, base_orn = p.getBasePositionAndOrientation(robot, physicsClientId=cid)
    assert np.allclose(base_pos, 0) and np.allclose(base_orn, [0, 0, 0, 1])  # root link = base frame
    for _ in range(5):
        q = {}
        for side in ("left", "right"):
            for j in ARM_JOINTS:
                name = f"{side}_{j}"
                info = kin.joints[name]
                q[name] = float(rng.uniform(info.lower, info.upper))
                p.resetJointState(robot, joints[name], q[name], physicsClientId=cid)
        for side in ("left", "right"):
            ls = p.getLinkState(robot, links[f"{side}_gripper"], computeForwardKinematics=True,
                                physicsClientId=cid)
            T = kin.pose(f"{side}_gripper", q)
            assert np.linalg.norm(T[:3, 3] - np.array(ls[4])) < 1e-4
            R = np.array(p.getMatrixFromQuaternion(ls[5])).reshape(3, 3)
            assert np.allclose(T[:3, :3], R, atol=1e-4)


def test_tip_velocity_is_the_derivative_of_fk() -> None:
    kin = Kinematics()
    q = {"right_s0": 0.2, "right_s1": -0.6, "right_e0": 0.3, "right_e1": 1.2, "right_w0": -0.2,
         "right_w1": 0.9, "right_w2": 0.1}
    qd = {"right_s0": 0.3, "right_s1": -0.2, "right_e1": 0.5, "right_w1": -0.4, "right_w2": 1.0}
    h = 1e-6
    q2 = {k: v + h * qd.get(k, 0.0) for k, v in q.items()}
    fd = (kin.pose("right_gripper", q2)[:3, 3] - kin.pose("right_gripper", q)[:3, 3]) / h
    v = kin.velocity("right_gripper", q, qd)
    assert np.allclose(v, fd, atol=1e-4)
    assert np.linalg.norm(v) > 0.1
    assert np.allclose(kin.velocity("right_gripper", q, {}), 0)
    # the left arm does not move the right tip
    assert np.allclose(kin.velocity("right_gripper", q, {"left_s0": 1.0}), 0)


def test_effort_limits_from_urdf() -> None:
    kin = Kinematics()
    assert kin.effort_limit("right_s0") == 50.0
    assert kin.effort_limit("right_w2") == 15.0
    with pytest.raises(KeyError):
        kin.chain("no_such_link")
