"""ROS <-> Motive conversions, command validation and config checks of the bridge."""

from __future__ import annotations

import base64
import json
from pathlib import Path

import cv2
import numpy as np
import pytest

from motive import config as cfgmod
from motive.messages import JointCommand
from services.baxter_bridge import convert
from services.baxter_bridge.config import BridgeConfig, CameraSource
from services.baxter_bridge.limits import CommandRejected, validate


def test_joint_state_merge_and_missing_velocity():
    into: dict[str, tuple[float, float, float]] = {}
    n = convert.merge_joint_state(into, {"name": ["right_s0", "head_pan"], "position": [0.1, -0.2],
                                         "velocity": [], "effort": []})
    assert n == 2 and into["right_s0"] == (0.1, 0.0, 0.0) and into["head_pan"][0] == -0.2
    with pytest.raises(convert.RosMessageError, match="lengths differ"):
        convert.merge_joint_state(into, {"name": ["a", "b"], "position": [0.1], "velocity": [], "effort": []})
    with pytest.raises(convert.RosMessageError, match=r"position\[0\]"):
        convert.merge_joint_state(into, {"name": ["a"], "position": ["x"]})


def test_gripper_and_range():
    st = {"position": 40.0, "force": 50.0, "gripping": 1, "missed": 0, "calibrated": 1, "id": 65538}
    g = convert.gripper_state(st, "right", 3, 2.5, max_force=30.0)
    assert (g.opening, g.force, g.holding, g.side, g.tick) == (0.4, 15.0, True, "right", 3)
    with pytest.raises(convert.RosMessageError, match="position"):
        convert.gripper_state({"force": 0, "gripping": 0}, "left", 0, 0.0, 30.0)
    r = convert.range_state({"range": 0.05, "max_range": 0.4, "min_range": 0.004}, "right", 1, 0.1, 0.07)
    assert r.distance == 0.05 and r.object_between_pads
    far = convert.range_state({"range": 65.535, "max_range": 0.4, "min_range": 0.004}, "left", 1, 0.1, 0.07)
    assert far.distance == 0.4 and not far.object_between_pads


def _ros_image(arr: np.ndarray, enc: str, pad: int = 0) -> dict:
    h, w = arr.shape[:2]
    rows = arr.reshape(h, -1)
    if pad:
        rows = np.hstack([rows, np.zeros((h, pad), np.uint8)])
    return {"height": h, "width": w, "encoding": enc, "step": rows.shape[1],
            "data": base64.b64encode(rows.tobytes()).decode()}


def test_images_bgra_padding_compressed_and_depth():
    rgb = np.zeros((4, 6, 3), np.uint8)
    rgb[..., 0], rgb[..., 1], rgb[..., 2] = 10, 20, 30
    bgra = np.dstack([rgb[..., ::-1], np.full((4, 6), 255, np.uint8)])
    out = convert.image_array(_ros_image(bgra, "bgra8", pad=8), "sensor_msgs/Image")
    assert out.shape == (4, 6, 3) and tuple(out[0, 0]) == (10, 20, 30)
    ok, buf = cv2.imencode(".png", rgb[..., ::-1])
    assert ok
    comp = {"format": "png", "data": base64.b64encode(buf.tobytes()).decode()}
    assert tuple(convert.image_array(comp, "sensor_msgs/CompressedImage")[2, 3]) == (10, 20, 30)
    with pytest.raises(convert.RosMessageError, match="encoding"):
        convert.image_array({**_ros_image(rgb, "rgb8"), "encoding": "yuv422"}, "sensor_msgs/Image")
    mm = np.array([[1000, 0], [250, 2000]], "<u2")
    d = convert.depth_array({"height": 2, "width": 2, "encoding": "16UC1", "step": 4,
                             "data": base64.b64encode(mm.tobytes()).decode()})
    assert d[0, 0] == 1.0 and np.isnan(d[0, 1]) and d[1, 0] == 0.25


def test_camera_messages_resize_scales_intrinsics():
    src = CameraSource(name="head", image_topic="/x", resize=[320, 240])
    rgb = np.zeros((480, 640, 3), np.uint8)
    info, img = convert.camera_messages(src, rgb, None, (640, 480, 500.0, 500.0, 320.0, 240.0), 7, 7.0)
    assert (info.width, info.height, info.fx, info.cx) == (320, 240, 250.0, 160.0)
    assert img.encoding == "rgb8" and len(img.data) == 320 * 240 * 3 and not info.has_depth
    depth = np.ones((480, 640), np.float32)
    info, img = convert.camera_messages(src, rgb, depth, None, 1, 1.0)
    assert info.has_depth and img.depth_encoding == "32FC1" and len(img.depth) == 320 * 240 * 4
    assert info.fx > 0 and info.cx == 160.0


def test_commands_to_ros():
    cmd = JointCommand(tick=1, limb="right", mode="velocity", names=["right_w2"], values=[0.1])
    assert convert.joint_command(cmd) == {"mode": 2, "command": [0.1], "names": ["right_w2"]}
    go = convert.gripper_command("position", 0.25, 65538, 4, "go")
    assert go["command"] == "go" and json.loads(go["args"]) == {"position": 25.0} and go["id"] == 65538
    assert convert.gripper_command("close", 1.0, 1, 1, "grip_release")["command"] == "grip"
    assert json.loads(convert.gripper_command("open", 0.0, 1, 1, "go")["args"])["position"] == 100.0


def test_validation_matches_the_simulator_rules():
    validate("right", "position", ["right_w2"], [0.5], 1.0)
    for args, text in [
        (("right", "position", ["right_e1"], [-0.2], 1.0), "outside limits"),
        (("right", "velocity", ["right_s0"], [2.0], 1.0), "velocity limit"),
        (("right", "position", ["left_s0"], [0.0], 1.0), "unknown joint"),
        (("head", "velocity", ["head_pan"], [0.1], 1.0), "position commands only"),
        (("right", "position", ["right_s0"], [float("nan")], 1.0), "not finite"),
        (("right", "position", ["right_s0"], [0.0], 0.0), "speed"),
        (("torso", "position", ["x"], [0.0], 1.0), "unknown limb"),
    ]:
        with pytest.raises(CommandRejected, match=text):
            validate(*args)


def test_config_errors_name_the_field():
    with pytest.raises(cfgmod.ConfigError, match="rosbridge_url"):
        cfgmod.convert({"rosbridge_url": "http://x"}, BridgeConfig, "bridge.yaml")
    with pytest.raises(cfgmod.ConfigError, match="topics"):
        cfgmod.convert({"topics": {"joint_state": "/x"}}, BridgeConfig, "bridge.yaml")
    with pytest.raises(cfgmod.ConfigError, match="unknown joints"):
        cfgmod.convert({"joints": ["torso_t0"]}, BridgeConfig, "bridge.yaml")
    cfg = cfgmod.load(Path(__file__).with_name("bridge_test.yaml"), BridgeConfig)
    assert [c.name for c in cfg.cameras] == ["head", "ceiling"]


def _rot(q):
    x, y, z, w = q
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
    ])


def test_head_camera_pose_follows_head_pan():
    src = BridgeConfig().cameras[0]
    assert src.name == "head" and src.follow_head_pan
    r0 = _rot(src.pose.orientation)
    assert r0[:, 2] @ [1, 0, 0] > 0.98 and r0[:, 2][2] < 0  # looks forward, a little down
    assert r0[:, 0] @ [0, -1, 0] > 0.999  # image x to the robot's right
    pan = 0.5
    p = convert.panned_pose(src, pan)
    r = _rot(p.orientation)
    # the optical axis turned by +0.5 rad about z (to the robot's left), the position about the pivot
    assert np.degrees(np.arctan2(r[1, 2], r[0, 2])) == pytest.approx(np.degrees(pan), abs=1e-3)
    radius = np.hypot(src.pose.position[0] - 0.06, src.pose.position[1])
    assert np.hypot(p.position[0] - 0.06, p.position[1]) == pytest.approx(radius)
    assert p.position[1] > 0 and p.position[2] == src.pose.position[2]
    rgb = np.zeros((240, 320, 3), np.uint8)
    info, _ = convert.camera_messages(src, rgb, None, None, 1, 1.0, head_pan=pan)
    assert info.pose.position == pytest.approx(p.position)
