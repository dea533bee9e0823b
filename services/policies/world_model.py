"""The executive's world model (for effectance): the next percept variables from the
current ones and the action.

State variables: the primary tool position (from our own FK), ``holding``,
``object_between_pads`` and the table position (x, y) of the nearest object of each
tracked class. Action: the commanded tool displacement and the gripper command. A
kinematic contact cue per object is an input too (:meth:`WorldModel.contact`: how much of
the commanded path lies beyond the point where the tool would touch the object), so that
what a push does becomes predictable from few samples; the cue is an input, not a
prediction (before learning, a contact is still a surprise).
The tool is predicted kinematically (it goes where it was commanded); every other
variable is predicted as "unchanged + a learned delta" by a small torch MLP whose last
layer starts at zero, so before any learning the model predicts that actions have no
effect on the world: the first push or grasp is a surprise.

The error of a transition is normalized per variable, so that 1 means "the whole change
was unpredicted" and ~0 "the change was predicted", whatever the variable's unit::

    e_i = max(0, |pred_i - actual_i| - floor_i) / scale_i        e = min(1, max_i e_i)

over the variables perceived on both sides. ``floor_i`` is the perception noise for
positions (1.2 cm); for the binary sensors (holding, object_between_pads) the prediction is
clipped to [0, 1] and is right when within 0.35 of the value (the right side of 0.5).
``scale_i`` is the typical size of a real change of that variable, learned on-line (a
running mean of the changes larger than ``3 floor_i``; it starts at 3 cm for positions,
0.65 for binaries). e is published as WorldModelError.

Training: SGD on minibatches replayed from the robot's own transitions; a third of each
batch comes from the transitions that were surprising when they happened (e >
``surprise``), because effects are rare among the steps and would otherwise be averaged
away.
"""

from __future__ import annotations

import random
from collections import deque

import numpy as np
import torch
from torch import nn

from services.policies.types import Observation

TRACKED = ("green_brick", "orange_brick", "button", "box")
TOOL_CENTRE = np.array([0.65, -0.20, -0.10])  # m, middle of the workspace (input centring)


class WorldModel:
    def __init__(self, model_id: str = "wm_policies", classes: tuple[str, ...] = TRACKED,
                 pos_scale: float = 0.03, pos_floor: float = 0.012, bin_floor: float = 0.35,
                 lr: float = 0.05, surprise: float = 0.3, seed: int = 0) -> None:
        torch.manual_seed(seed)
        self.id = model_id
        self.classes = classes
        self.variables = ["holding", "object_between_pads"] + [f"{c}_{a}" for c in classes for a in ("x", "y")]
        n = len(self.variables)
        # tool xyz, world variables, action (dx, dy, dz, close), a contact cue per object
        self.n_in = 3 + n + 4 + 2 * len(classes)
        self.net = nn.Sequential(nn.Linear(self.n_in + n, 32), nn.Tanh(), nn.Linear(32, 32), nn.Tanh(),
                                 nn.Linear(32, n))
        nn.init.zeros_(self.net[-1].weight)
        nn.init.zeros_(self.net[-1].bias)
        self.opt = torch.optim.SGD(self.net.parameters(), lr=lr, momentum=0.9)
        self.out_scale = np.array([1.0, 1.0] + [pos_scale] * (n - 2))  # output units
        self.floor = np.array([bin_floor, bin_floor] + [pos_floor] * (n - 2))
        self.scale = np.array([1.0 - bin_floor, 1.0 - bin_floor] + [pos_scale] * (n - 2))  # learned
        self.scale_min = self.floor * 2
        self.scale_rate = 0.1
        self.surprise = surprise
        self.samples: deque[tuple[np.ndarray, np.ndarray, np.ndarray]] = deque(maxlen=1000)
        self.surprising: deque[tuple[np.ndarray, np.ndarray, np.ndarray]] = deque(maxlen=300)
        self.errors: deque[float] = deque(maxlen=200)
        self._rng = random.Random(seed)
        self._last: np.ndarray | None = None  # last known world state (fills occlusions)
        self.tops: dict[str, tuple[float, float]] = {}  # class -> (top z, half width), as last perceived

    def state(self, obs: Observation) -> tuple[np.ndarray, np.ndarray]:
        """World variables and their validity mask (objects not perceived are invalid)."""
        vals = [float(obs.holding), float(obs.between_pads)]
        mask = [True, True]
        for c in self.classes:
            o = obs.nearest(c)
            if o is None:
                vals += [0.0, 0.0]
                mask += [False, False]
            else:
                vals += [float(o.position[0]), float(o.position[1])]
                mask += [True, True]
                self.tops[c] = (float(o.position[2]), 0.5 * float(max(o.size[0], o.size[1])))
        return np.array(vals), np.array(mask)

    def contact(self, tool: np.ndarray, s: np.ndarray, m: np.ndarray, action: np.ndarray,
                finger: float = 0.015) -> np.ndarray:
        """A kinematic cue per object: the part of the commanded tool path (xy) beyond the
        point where the tool would first touch the object (its half width plus ``finger``),
        if the path ends below the object's top; 0 otherwise. An input, not a prediction:
        the model learns what such a contact does (a push moves the object about that far;
        an object between the fingers does not move)."""
        out = np.zeros(2 * len(self.classes))
        a = np.asarray(action[:2], dtype=float)
        aa = float(a @ a)
        if aa < 1e-8:
            return out
        end_z = float(tool[2] + action[2])
        for k, c in enumerate(self.classes):
            i = 2 + 2 * k
            if not m[i] or c not in self.tops:
                continue
            top, half = self.tops[c]
            if end_z > top + 0.01:
                continue
            r = s[i:i + 2] - tool[:2]
            rad = half + finger
            rr = float(r @ r)
            if rr <= rad * rad:
                t0 = 0.0
            else:
                b = float(r @ a)
                disc = b * b - aa * (rr - rad * rad)
                if disc < 0 or b <= 0:
                    continue
                t0 = (b - np.sqrt(disc)) / aa
                if t0 > 1.0:
                    continue
            out[2 * k:2 * k + 2] = (1.0 - t0) * a
        return out

    def _input(self, tool: np.ndarray, s: np.ndarray, m: np.ndarray, action: np.ndarray) -> np.ndarray:
        rel = s.copy()
        for i in range(2, len(s), 2):  # object positions relative to the tool (what matters for contact)
            rel[i:i + 2] = np.clip((s[i:i + 2] - tool[:2]) / 0.1, -3.0, 3.0) if m[i] else 0.0
        act = np.concatenate([action[:3] / 0.1, action[3:]])
        cue = self.contact(tool, s, m, action) / 0.05
        return np.concatenate([(tool - TOOL_CENTRE) / 0.2, rel, act, cue, m.astype(float)])

    def predict(self, tool: np.ndarray, s: np.ndarray, m: np.ndarray, action: np.ndarray) -> np.ndarray:
        x = torch.tensor(self._input(tool, s, m, action), dtype=torch.float32)
        with torch.no_grad():
            d = self.net(x[None]).numpy()[0]
        return s + d * self.out_scale

    def error(self, pred: np.ndarray, actual: np.ndarray, valid: np.ndarray) -> float:
        """Normalized error in [0, 1] (module docstring)."""
        if not np.any(valid):
            return 0.0
        pred = pred.copy()
        pred[:2] = np.clip(pred[:2], 0.0, 1.0)  # the binary sensors
        e = np.maximum(0.0, np.abs(pred - actual) - self.floor) / self.scale
        return float(min(1.0, np.max(e[valid])))

    def adapt_scale(self, s: np.ndarray, s_next: np.ndarray, valid: np.ndarray) -> None:
        """Running mean of the size of real changes, per variable."""
        d = np.abs(s_next - s)
        big = valid & (d > 3 * self.floor)
        self.scale[big] += self.scale_rate * (d[big] - self.floor[big] - self.scale[big])
        np.maximum(self.scale, self.scale_min, out=self.scale)

    def learn(self, tool: np.ndarray, s: np.ndarray, m: np.ndarray, action: np.ndarray,
              s_next: np.ndarray, m_next: np.ndarray, steps: int = 16) -> None:
        x = self._input(tool, s, m, action)
        valid = m & m_next
        error = self.error(self.predict(tool, s, m, action), s_next, valid)
        target = np.where(valid, (s_next - s) / self.out_scale, 0.0)
        sample = (x, target, valid.astype(float))
        self.samples.append(sample)
        if error > self.surprise:
            self.surprising.append(sample)
        self.adapt_scale(s, s_next, valid)
        data, rare = list(self.samples), list(self.surprising)
        for _ in range(steps):
            b = [data[self._rng.randrange(len(data))] for _ in range(min(16, len(data)))]
            if rare:
                b += [rare[self._rng.randrange(len(rare))] for _ in range(min(8, len(data)))]
            bx = torch.tensor(np.array([t[0] for t in b]), dtype=torch.float32)
            by = torch.tensor(np.array([t[1] for t in b]), dtype=torch.float32)
            bm = torch.tensor(np.array([t[2] for t in b]), dtype=torch.float32)
            self.opt.zero_grad()
            loss = (((self.net(bx) - by) ** 2) * bm).sum() / bm.sum().clamp(min=1.0)
            loss.backward()
            self.opt.step()


def action_vector(tool: np.ndarray, tool_target: np.ndarray | None, close: bool) -> np.ndarray:
    d = (tool_target - tool) if tool_target is not None else np.zeros(3)
    return np.array([d[0], d[1], d[2], 1.0 if close else 0.0])
