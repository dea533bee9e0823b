"""IK/FK of the executive's own Baxter model on a grid over the table."""

from __future__ import annotations

import numpy as np
import pytest

from services.policies.kinematics import IKError, down_quat, interpolate


def test_ik_grid_over_the_table(kin):
    ok, errs = 0, []
    grid = [(x, y, z) for x in np.linspace(0.5, 0.8, 4) for y in np.linspace(-0.5, 0.1, 4) for z in (-0.15, -0.05, 0.05)]
    for p in grid:
        r = kin.ik(p, seed=kin.ready)
        pos, quat = kin.fk(r.q)
        assert kin.within_limits(r.q)
        errs.append(float(np.linalg.norm(pos - np.array(p))))
        z_axis = np.array(__import__("pybullet").getMatrixFromQuaternion(quat)).reshape(3, 3)[:, 2]
        assert z_axis[2] < -0.98  # pointing down
        ok += 1
    assert ok == len(grid)
    assert max(errs) < kin.tol and float(np.median(errs)) < 0.002


def test_unreachable_target_is_reported():
    from services.policies.kinematics import ArmKinematics

    k = ArmKinematics("right")
    try:
        with pytest.raises(IKError, match="no IK solution"):
            k.ik((1.5, -0.2, 0.0))
    finally:
        k.close()


def test_named_motions_and_limits(kin):
    obj = (0.7, -0.2, -0.13)
    a = kin.approach(obj, 0.12)
    d = kin.descend(obj, seed=a.q)
    up = kin.lift(obj, 0.15, seed=d.q)
    pl = kin.place((0.65, -0.05, -0.15), 0.03, seed=up.q)
    for r, z in ((a, -0.01), (d, -0.13), (up, 0.02), (pl, -0.12)):
        assert abs(kin.fk(r.q)[0][2] - z) < 0.01
        assert kin.within_limits(r.q)
    # clipping keeps commands inside the URDF limits
    q = kin.clip(np.full(7, 10.0))
    assert kin.within_limits(q) and np.allclose(q, kin.upper)


def test_interpolate_bounds_steps():
    wps = interpolate(np.zeros(7), np.full(7, 1.0), 0.3)
    assert len(wps) == 4 and np.allclose(wps[-1], 1.0)


def test_down_quat_yaw():
    import pybullet as pb

    m = np.array(pb.getMatrixFromQuaternion(down_quat(0.5))).reshape(3, 3)
    assert m[2, 2] < -0.999


def test_the_arm_chain_model_answers_as_the_whole_robot_bit_for_bit(kin):
    """The default model holds only the arm's chain (arm_chain_urdf_path): FK and IK (solutions,
    residuals, failures) are those of the whole Baxter's model, bit for bit."""
    from services.policies.kinematics import ArmKinematics

    whole = ArmKinematics("right", chain_only=False)
    chain = ArmKinematics("right")
    try:
        assert len(whole._movable) > len(chain._movable) == 7
        rng = np.random.default_rng(5)
        failures = 0
        for i in range(40):
            target = (rng.uniform(0.4, 0.9), rng.uniform(-0.6, 0.2), rng.uniform(-0.18, 0.15))
            yaw = float(rng.uniform(-1.5, 1.5))
            seed = whole.ready + rng.uniform(-0.3, 0.3, 7) if i % 2 else None
            answers = []
            for k in (whole, chain):
                try:
                    r = k.ik(target, yaw, seed=seed)
                    answers.append((r.q.tobytes(), r.pos_error, r.rot_error))
                except IKError as exc:
                    answers.append(("no IK", exc.error))
            assert answers[0] == answers[1], (i, target)
            failures += answers[0][0] == "no IK"
            q = whole.ready + rng.uniform(-0.5, 0.5, 7)
            pw, ow = whole.fk(q)
            pc, oc = chain.fk(q)
            assert pw.tobytes() == pc.tobytes() and ow.tobytes() == oc.tobytes()
        assert 0 < failures < 40  # both kinds of answer were compared
    finally:
        whole.close()
        chain.close()
