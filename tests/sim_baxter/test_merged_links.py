"""The Baxter's fixed links are merged into the links that carry them (robot.py): every URDF
link keeps its frame, by name, at any joint configuration."""

from __future__ import annotations

import numpy as np
import pybullet as p

from services.sim_baxter.assets import baxter_urdf
from services.sim_baxter.robot import Robot


def test_every_urdf_link_keeps_its_frame_when_the_fixed_links_are_merged() -> None:
    merged, plain = p.connect(p.DIRECT), p.connect(p.DIRECT)
    try:
        r = Robot(merged)
        body = p.loadURDF(str(baxter_urdf("fast")), useFixedBase=True, flags=p.URDF_USE_INERTIA_FROM_FILE,
                          physicsClientId=plain)
        infos = [p.getJointInfo(body, j, physicsClientId=plain) for j in range(p.getNumJoints(body, physicsClientId=plain))]
        assert p.getNumJoints(r.body, physicsClientId=merged) == sum(i[2] != p.JOINT_FIXED for i in infos) < len(infos)
        links = {i[12].decode(): j for j, i in enumerate(infos)}
        assert set(links) <= set(r.link)  # every URDF link is known by name
        joint_of = {i[1].decode(): j for j, i in enumerate(infos)}
        rng = np.random.default_rng(3)
        for _ in range(8):
            for name, jt in r.joints.items():
                q = float(rng.uniform(jt.lower, jt.upper))
                p.resetJointState(r.body, jt.index, q, physicsClientId=merged)
                p.resetJointState(body, joint_of[name], q, physicsClientId=plain)
            for name, j in links.items():
                ls = p.getLinkState(body, j, computeForwardKinematics=True, physicsClientId=plain)
                pos, rot = r.link_pose(name)
                assert np.allclose(pos, ls[4], atol=1e-5), name
                assert np.allclose(rot, np.reshape(p.getMatrixFromQuaternion(ls[5]), (3, 3)), atol=1e-5), name
        # a merged link as an IK target: its carrier's pose that puts it where asked
        link, (pos, orn) = r.carrier_target("right_gripper", (0.7, -0.2, 0.1), (1.0, 0.0, 0.0, 0.0))
        assert link == r.link["right_wrist"]
        back = p.multiplyTransforms(pos, orn, *r._folded["right_gripper"])
        assert np.allclose(back[0], (0.7, -0.2, 0.1), atol=1e-9)
    finally:
        p.disconnect(merged)
        p.disconnect(plain)
