"""Benchmark of the Baxter bridge against the rosbridge protocol test server.

Prints, measured side by side in one run:
1. command latency, bus -> robot: a ``cmd/joints/right`` published on Zenoh until the
   server (rosbridge protocol, websocket JSON) receives the Baxter JointCommand carrying it,
   with ``send_on_receive`` on (forwarded at once) and off (at the next 20 Hz re-send);
2. sensor cadence on the bus: intervals between ``sensors/joints`` samples (10 Hz nominal)
   while the server streams joint states at 50 Hz;
3. the image path per frame, in-process: rosbridge JSON size and bridge conversion time
   (base64 + decode + resize to 320x240 + Motive Image) for a Baxter head frame 640x400
   ``bgra8`` raw and the same frame as ``CompressedImage`` (jpeg).

Run: ``python bench/bench_bridge.py`` (about 40 s).
"""

from __future__ import annotations

import base64
import json
import statistics
import sys
import time
from pathlib import Path

import cv2
import numpy as np

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO))

from motive.keys import CMD_JOINTS, JOINTS  # noqa: E402
from motive.messages import JointCommand  # noqa: E402
from motive.testing import running_stack  # noqa: E402
from services.baxter_bridge import convert  # noqa: E402
from services.baxter_bridge.config import CameraSource  # noqa: E402
from tests.baxter_bridge.rosbridge_server import RosbridgeServer  # noqa: E402

CONFIG = str(REPO / "tests" / "baxter_bridge" / "bridge_test.yaml")
TOPIC = "/robot/limb/right/joint_command"


def pct(xs: list[float], q: float) -> float:
    xs = sorted(xs)
    return xs[min(len(xs) - 1, int(q * len(xs)))]


def command_latency(send_on_receive: bool, n: int = 40) -> tuple[list[float], list[float]]:
    """(command latencies ms, joint-state intervals ms)."""
    with RosbridgeServer() as srv, running_stack(Path(f"/tmp/bench_bridge_{send_on_receive}")) as st:
        st.start_service("baxter_bridge", "--config", CONFIG, "--set", f"rosbridge_url={srv.url}",
                         "--set", f"send_on_receive={str(send_on_receive).lower()}",
                         "--set", "watchdog_timeout=600")
        st.wait_alive(["baxter_bridge"], 30)
        lat: list[float] = []
        gaps: list[float] = []
        with st.bus("bench") as bus:
            arrivals: list[float] = []
            bus.subscribe(JOINTS, lambda r: arrivals.append(r.received_at))
            time.sleep(1.0)
            for i in range(n):
                value = 0.30 + 0.001 * i  # unique per command, within the limits
                seen = len(srv.received.get(TOPIC, []))
                t0 = time.monotonic()
                bus.publish(CMD_JOINTS, JointCommand(tick=i, limb="right", mode="position",
                                                     names=["right_w2"], values=[value]), limb="right")
                deadline = t0 + 2.0
                while time.monotonic() < deadline:
                    got = srv.received.get(TOPIC, [])
                    hit = next((j for j in range(seen, len(got)) if abs(got[j]["command"][0] - value) < 1e-9), None)
                    if hit is not None:
                        lat.append((srv.received_at[TOPIC][hit] - t0) * 1e3)
                        break
                    time.sleep(0.0005)
                time.sleep(0.2 + 0.011 * (i % 7))  # decorrelate from the 20 Hz re-send schedule
            gaps = [(b - a) * 1e3 for a, b in zip(arrivals, arrivals[1:], strict=False)]
    return lat, gaps


def image_path(reps: int = 20) -> list[tuple[str, int, float]]:
    rng = np.random.default_rng(0)
    h, w = 400, 640
    base = cv2.GaussianBlur(rng.integers(0, 255, (h, w, 3), dtype=np.uint8), (0, 0), 3)
    bgra = np.dstack([base, np.full((h, w), 255, np.uint8)])
    raw = {"header": {}, "height": h, "width": w, "encoding": "bgra8", "is_bigendian": 0, "step": w * 4,
           "data": base64.b64encode(bgra.tobytes()).decode()}
    ok, buf = cv2.imencode(".jpg", base, [cv2.IMWRITE_JPEG_QUALITY, 90])
    assert ok
    comp = {"header": {}, "format": "jpeg", "data": base64.b64encode(buf.tobytes()).decode()}
    src = CameraSource(name="head", image_topic="/x", resize=[320, 240])
    out = []
    for name, msg, ros_type in (("raw bgra8 640x400", raw, "sensor_msgs/Image"),
                                ("jpeg 640x400", comp, "sensor_msgs/CompressedImage")):
        text = json.dumps({"op": "publish", "topic": "/cameras/head_camera/image", "msg": msg})
        times = []
        for _ in range(reps):
            t0 = time.perf_counter()
            parsed = json.loads(text)["msg"]
            rgb = convert.image_array(parsed, ros_type)
            convert.camera_messages(src, rgb, None, None, 1, 1.0)
            times.append((time.perf_counter() - t0) * 1e3)
        out.append((name, len(text), statistics.median(times)))
    return out


def main() -> None:
    print("bench_bridge: Baxter bridge <-> rosbridge protocol test server (same machine)")
    results = {flag: command_latency(flag) for flag in (True, False)}
    print("\n1. command latency cmd/joints (Zenoh) -> JointCommand at the rosbridge server, ms")
    print(f"{'send_on_receive':<18}{'n':>4}{'p50':>8}{'p90':>8}{'max':>8}")
    for flag, (lat, _) in results.items():
        print(f"{str(flag):<18}{len(lat):>4}{pct(lat, 0.5):>8.1f}{pct(lat, 0.9):>8.1f}{max(lat):>8.1f}")
    gaps = results[True][1]
    print("\n2. sensors/joints on the bus (nominal 100 ms apart)")
    print(f"   n {len(gaps)}, median {statistics.median(gaps):.1f} ms, p10 {pct(gaps, 0.1):.1f}, "
          f"p90 {pct(gaps, 0.9):.1f}, max {max(gaps):.1f} ms, "
          f"rate {1e3 / statistics.mean(gaps):.2f} Hz")
    print("\n3. image path per frame (rosbridge JSON -> Motive Image 320x240 rgb8), in-process")
    print(f"{'frame':<20}{'JSON kB':>10}{'ms':>8}")
    for name, size, ms in image_path():
        print(f"{name:<20}{size / 1e3:>10.0f}{ms:>8.1f}")


if __name__ == "__main__":
    main()
