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
