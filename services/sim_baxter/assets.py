"""Files the world loads: the Baxter URDF (mesh paths made absolute) and ArUco textures.

Everything is written once into a cache directory (``$MOTIVE_CACHE`` or
``~/.cache/motive/sim_baxter``) and reused; the paths depend only on the inputs.
"""

from __future__ import annotations

import hashlib
import os
import sysconfig
import xml.etree.ElementTree as ET
from pathlib import Path

import cv2
import numpy as np

_BAXTER_REL = "share/example-robot-data/robots/baxter_description"


def cache_dir() -> Path:
    d = Path(os.environ.get("MOTIVE_CACHE", Path.home() / ".cache" / "motive" / "sim_baxter"))
    d.mkdir(parents=True, exist_ok=True)
    return d


def baxter_description() -> Path:
    """The baxter_description folder shipped by the PyPI package example-robot-data."""
    for base in (sysconfig.get_paths()["purelib"], sysconfig.get_paths()["platlib"]):
        p = Path(base) / "cmeel.prefix" / _BAXTER_REL
        if p.exists():
            return p
    raise FileNotFoundError(f"example-robot-data's {_BAXTER_REL} not found (pip install example-robot-data)")


def _rewrite(text: str, root: Path) -> str:
    return text.replace("package://example-robot-data/robots/baxter_description", str(root))


# Colours of the collision-shape visuals in "fast" rendering (Baxter red and dark grey).
_FAST_RGBA = {"default": "0.25 0.25 0.27 1", "red": "0.62 0.10 0.10 1"}
_RED_LINKS = ("upper_shoulder", "lower_shoulder", "upper_elbow", "lower_elbow", "upper_forearm", "head", "screen")


URDF_VERSION = "v2"  # bump when the rewrite changes (cache key)
# The electric gripper's fingers sit in a wider slot than the URDF's (the real gripper's
# fingers can be mounted in several slots): each finger's joint origin moves outwards by
# FINGER_SLOT_SHIFT, so the open tip gap is 0.060 m instead of 0.048 m (robot.py sets the
# closed stop so that the closed tip gap stays 0.024 m).
FINGER_SLOT_SHIFT = 0.006


def _widen_fingers(robot: ET.Element) -> None:
    for joint in robot.findall("joint"):  # not the <joint> refs inside <transmission>
        name = joint.get("name", "")
        if not name.endswith(("_gripper_l_finger_joint", "_gripper_r_finger_joint")):
            continue
        origin = joint.find("origin")
        xyz = [float(v) for v in origin.get("xyz", "0 0 0").split()]
        xyz[1] += FINGER_SLOT_SHIFT if name.endswith("_l_finger_joint") else -FINGER_SLOT_SHIFT
        origin.set("xyz", " ".join(f"{v:.6g}" for v in xyz))


def baxter_urdf(render: str) -> Path:
    """Path of the rewritten Baxter URDF; ``render`` "full" keeps the DAE visuals,
    "fast" replaces each link's visuals by its collision shapes (5x cheaper to render)."""
    if render not in ("fast", "full"):
        raise ValueError(f"render must be 'fast' or 'full', not {render!r}")
    root = baxter_description()
    # the mesh paths are absolute: key the cache by the package's location too (two checkouts
    # with their own venvs share one cache directory)
    where = hashlib.sha1(str(root).encode()).hexdigest()[:10]
    out = cache_dir() / f"baxter_{render}_{URDF_VERSION}_{where}.urdf"
    src = root / "urdf" / "baxter.urdf"
    if out.exists() and out.stat().st_mtime >= src.stat().st_mtime:
        return out
    tree = ET.ElementTree(ET.fromstring(_rewrite(src.read_text(), root)))
    _widen_fingers(tree.getroot())
    if render == "fast":
        for link in tree.getroot().iter("link"):
            for vis in link.findall("visual"):
                link.remove(vis)
            name = link.get("name", "")
            rgba = _FAST_RGBA["red" if any(k in name for k in _RED_LINKS) else "default"]
            for i, col in enumerate(link.findall("collision")):
                vis = ET.SubElement(link, "visual")
                for child in col:
                    if child.tag in ("origin", "geometry"):
                        vis.append(child)
                mat = ET.SubElement(vis, "material", name=f"fast_{name}_{i}")
                ET.SubElement(mat, "color", rgba=rgba)
    text = ET.tostring(tree.getroot(), encoding="unicode")
    tmp = out.with_suffix(f".tmp{os.getpid()}")
    tmp.write_text(text)
    tmp.replace(out)
    return out


def aruco_texture(marker_id: int, px: int = 256, border_frac: float = 0.2) -> Path:
    """A PNG of ArUco DICT_4X4_50 marker ``marker_id`` with a white quiet zone."""
    out = cache_dir() / f"aruco_4x4_50_{marker_id}_{px}.png"
    if out.exists():
        return out
    inner = int(px * (1 - 2 * border_frac))
    d = cv2.aruco.getPredefinedDictionary(cv2.aruco.DICT_4X4_50)
    marker = cv2.aruco.generateImageMarker(d, marker_id, inner)
    img = np.full((px, px), 255, np.uint8)
    o = (px - inner) // 2
    img[o : o + inner, o : o + inner] = marker
    tmp = out.with_suffix(f".tmp{os.getpid()}.png")
    cv2.imwrite(str(tmp), cv2.cvtColor(img, cv2.COLOR_GRAY2BGR))
    tmp.replace(out)
    return out
