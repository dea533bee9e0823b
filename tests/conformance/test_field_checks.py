"""The conformance check's per-message field checks and its report."""

from __future__ import annotations

from motive.conformance import REQUIRED_JOINTS, Report, field_issues
from motive.messages import CameraInfo, GripperState, Image, JointState, Pose, RangeState


def _joints(**over) -> JointState:
    n = len(REQUIRED_JOINTS)
    data = dict(tick=1, stamp=0.5, names=list(REQUIRED_JOINTS), position=[0.0] * n,
                velocity=[0.0] * n, effort=[0.0] * n)
    data.update(over)
    return JointState(**data)


def test_joint_state_issues() -> None:
    assert field_issues(_joints(), {}) == []
    assert any("lengths differ" in i for i in field_issues(_joints(velocity=[0.0]), {}))
    assert any("missing" in i and "right_w2" in i for i in field_issues(
        _joints(names=[n for n in REQUIRED_JOINTS if n != "right_w2"] + ["x"]), {}))
    assert any("non-finite" in i for i in field_issues(_joints(position=[float("nan")] * 15), {}))
    assert any("stamp" in i for i in field_issues(_joints(stamp=-1.0), {}))


def test_sensor_and_camera_issues() -> None:
    g = GripperState(tick=0, stamp=0.0, side="left", holding=False, opening=1.5, force=0.0)
    issues = field_issues(g, {"side": "right"})
    assert any("side 'left'" in i for i in issues) and any("opening" in i for i in issues)
    r = RangeState(tick=0, stamp=0.0, side="right", distance=0.5, max_range=0.4, object_between_pads=False)
    assert any("distance" in i for i in field_issues(r, {"side": "right"}))
    info = CameraInfo(tick=0, stamp=0.0, camera="head", width=4, height=2, fx=0.0, fy=1.0, cx=2, cy=1,
                      pose=Pose(position=[0, 0, 0], orientation=[0, 0, 0, 2.0]), has_depth=False)
    issues = field_issues(info, {"camera": "head"})
    assert any("intrinsics" in i for i in issues) and any("not unit" in i for i in issues)
    img = Image(tick=0, stamp=0.0, camera="head", width=4, height=2, encoding="rgb8", data=b"\0" * 24)
    assert field_issues(img, {"camera": "head"}) == []
    short = Image(tick=0, stamp=0.0, camera="head", width=4, height=2, encoding="rgb8", data=b"\0" * 23,
                  depth_encoding="32FC1", depth=b"\0" * 8)
    issues = field_issues(short, {"camera": "ceiling"})
    assert len(issues) == 3  # camera name, rgb8 size, depth size
    assert any("JPEG" in i for i in field_issues(
        Image(tick=0, stamp=0.0, camera="head", width=4, height=2, encoding="jpeg", data=b"xx"),
        {"camera": "head"}))


def test_report_fails_when_any_check_fails_or_none_ran() -> None:
    r = Report(prefix="m/b")
    assert not r.ok  # no checks: not conformant
    r.add("a", True, "fine")
    assert r.ok
    r.add("b", False, "broken")
    assert not r.ok and "FAIL  b" in r.text() and "1 failed" in r.text()
