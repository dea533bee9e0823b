"""The test double speaks rosbridge v2 as rosbridge_server does (plain websocket JSON client)."""

from __future__ import annotations

import json
import time

from websockets.sync.client import connect

from tests.baxter_bridge.rosbridge_server import RosbridgeServer


def _recv_until(ws, pred, timeout: float = 5.0) -> dict:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        msg = json.loads(ws.recv(timeout=max(0.01, deadline - time.monotonic())))
        if pred(msg):
            return msg
    raise TimeoutError("no matching message")


def test_protocol_ops_and_errors() -> None:
    with RosbridgeServer() as srv, connect(srv.url, max_size=2**24) as ws:
        # subscribe with a throttle: joint states arrive (at most every 200 ms), Baxter-shaped
        ws.send(json.dumps({"op": "subscribe", "id": "s1", "topic": "/robot/joint_states",
                            "type": "sensor_msgs/JointState", "throttle_rate": 200}))
        first = _recv_until(ws, lambda m: m.get("topic") == "/robot/joint_states")
        t0 = time.monotonic()
        _recv_until(ws, lambda m: m.get("topic") == "/robot/joint_states")
        assert time.monotonic() - t0 > 0.15
        names = first["msg"]["name"]
        assert len(names) == 17 and "right_w2" in names and "torso_t0" in names
        assert set(first["msg"]["header"]["stamp"]) == {"secs", "nsecs"}
        ws.send(json.dumps({"op": "unsubscribe", "id": "s1", "topic": "/robot/joint_states"}))
        # a wrong field name is refused with a status error, as rosbridge's message conversion does
        ws.send(json.dumps({"op": "advertise", "id": "a1", "topic": "/robot/set_super_enable",
                            "type": "std_msgs/Bool"}))
        ws.send(json.dumps({"op": "publish", "topic": "/robot/set_super_enable", "msg": {"value": True}}))
        err = _recv_until(ws, lambda m: m.get("op") == "status")
        assert err["level"] == "error" and "does not have a field value" in err["msg"]
        # a wrong type on an established topic, an unknown op
        ws.send(json.dumps({"op": "advertise", "topic": "/robot/joint_states", "type": "std_msgs/String"}))
        assert "already established" in _recv_until(ws, lambda m: m.get("op") == "status")["msg"]
        ws.send(json.dumps({"op": "dance"}))
        assert "Unknown operation" in _recv_until(ws, lambda m: m.get("op") == "status")["msg"]
        # services: rosapi answers, an unknown service fails with result false
        ws.send(json.dumps({"op": "call_service", "id": "c1", "service": "/rosapi/topics", "args": {}}))
        rep = _recv_until(ws, lambda m: m.get("op") == "service_response")
        assert rep["id"] == "c1" and rep["result"] is True and "/robot/joint_states" in rep["values"]["topics"]
        ws.send(json.dumps({"op": "call_service", "id": "c2", "service": "/nope", "args": {}}))
        rep = _recv_until(ws, lambda m: m.get("op") == "service_response")
        assert rep["id"] == "c2" and rep["result"] is False
        # a valid command reaches the robot; a disabled robot ignores joint commands
        ws.send(json.dumps({"op": "advertise", "topic": "/robot/limb/right/joint_command",
                            "type": "baxter_core_msgs/JointCommand"}))
        cmd = {"mode": 1, "command": [0.0], "names": ["right_w2"]}
        ws.send(json.dumps({"op": "publish", "topic": "/robot/limb/right/joint_command", "msg": cmd}))
        ws.send(json.dumps({"op": "publish", "topic": "/robot/set_super_enable", "msg": {"data": True}}))
        deadline = time.monotonic() + 5
        while time.monotonic() < deadline and not srv.baxter.enabled:
            time.sleep(0.02)
        assert srv.baxter.enabled and srv.baxter.rejected == ["right joint command while disabled"]
        for _ in range(30):  # Baxter needs a command stream (0.2 s timeout)
            ws.send(json.dumps({"op": "publish", "topic": "/robot/limb/right/joint_command", "msg": cmd}))
            time.sleep(0.02)
        assert abs(srv.baxter.arms["right"].q["w2"] - 0.5) > 0.1  # moved from 0.5 toward 0.0
