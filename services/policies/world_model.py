"""The executive's world model (for effectance): the next percept variables from the
current ones and the action.

State variables: the primary tool position (from our own FK), ``holding``,
``object_between_pads`` and the table position (x, y) of the nearest object of each
tracked class. Action: the commanded tool displacement and the gripper command.
The tool is predicted kinematically (it goes where it was commanded); every other
variable is predicted as "unchanged + a learned delta" by a small torch MLP whose last
layer starts at zero, so before any learning the model predicts that actions have no
effect on the world: the first push or grasp is a surprise. The error of an action is
``e = max_i max(0, |pred_i - actual_i| - floor_i) / scale_i`` over the world variables
(objects not perceived on either side are left out), published as WorldModelError.
"""

from __future__ import annotations

import random
from collections import deque

import numpy as np
import torch
from torch import nn

from services.policies.types import Observation

TRACKED = ("green_brick", "orange_brick", "button", "box")


class WorldModel:
    def __init__(self, model_id: str = "wm_policies", classes: tuple[str, ...] = TRACKED,
                 pos_scale: float = 0.03, pos_floor: float = 0.012, lr: float = 0.05, seed: int = 0) -> None:
        torch.manual_seed(seed)
        self.id = model_id
        self.classes = classes
        self.variables = ["holding", "object_between_pads"] + [f"{c}_{a}" for c in classes for a in ("x", "y")]
        n = len(self.variables)
        self.n_in = 3 + n + 4  # tool xyz, world variables, action (dx, dy, dz, close)
        self.net = nn.Sequential(nn.Linear(self.n_in + n, 32), nn.Tanh(), nn.Linear(32, n))
        nn.init.zeros_(self.net[-1].weight)
        nn.init.zeros_(self.net[-1].bias)
        self.opt = torch.optim.SGD(self.net.parameters(), lr=lr)
        self.scale = np.array([1.0, 1.0] + [pos_scale] * (n - 2))
        self.floor = np.array([0.0, 0.0] + [pos_floor] * (n - 2))
        self.samples: deque[tuple[np.ndarray, np.ndarray, np.ndarray]] = deque(maxlen=1000)
        self.errors: deque[float] = deque(maxlen=200)
        self._rng = random.Random(seed)
        self._last: np.ndarray | None = None  # last known world state (fills occlusions)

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
        return np.array(vals), np.array(mask)

    def _input(self, tool: np.ndarray, s: np.ndarray, m: np.ndarray, action: np.ndarray) -> np.ndarray:
        rel = s.copy()
        for i in range(2, len(s), 2):  # object positions relative to the tool (what matters for contact)
            rel[i:i + 2] = (s[i:i + 2] - tool[:2]) if m[i] else 0.0
        return np.concatenate([tool, rel / self.scale, action, m.astype(float)])

    def predict(self, tool: np.ndarray, s: np.ndarray, m: np.ndarray, action: np.ndarray) -> np.ndarray:
        x = torch.tensor(self._input(tool, s, m, action), dtype=torch.float32)
        with torch.no_grad():
            d = self.net(x[None]).numpy()[0]
        return s + d * self.scale

    def error(self, pred: np.ndarray, actual: np.ndarray, valid: np.ndarray) -> float:
        if not np.any(valid):
            return 0.0
        e = np.maximum(0.0, np.abs(pred - actual) - self.floor) / self.scale
        return float(np.max(e[valid]))

    def learn(self, tool: np.ndarray, s: np.ndarray, m: np.ndarray, action: np.ndarray,
              s_next: np.ndarray, m_next: np.ndarray, steps: int = 8) -> None:
        x = self._input(tool, s, m, action)
        valid = m & m_next
        target = np.where(valid, (s_next - s) / self.scale, 0.0)
        self.samples.append((x, target, valid.astype(float)))
        data = list(self.samples)
        for _ in range(steps):
            b = [data[self._rng.randrange(len(data))] for _ in range(min(16, len(data)))]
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
