"""Utility models of section 4.2: an ANN trained on-line by SGD on the robot's own samples.

Inputs: distance from the primary gripper tip to the goal's object (m) and the gripper
speed (m/s); two hidden layers of 5 (tanh); one output, the expected utility in [0, 1]
(sigmoid). Targets come from the trajectory that led to the goal: when the goal is
reached at step T, the sample of step t gets ``gamma ** (T - t)``; a trajectory that
ends without reaching it (``max_trace`` steps) gives its samples the target 0. Actions
are chosen along the positive gradient: each candidate action's predicted next input
(kinematic prediction) is scored and the best is taken; the gradient step itself is
one of the candidates. Stored in LTM as a ``utility`` model (architecture JSON, torch
state-dict weights, the training curve) and a ``utility_model`` policy.
"""

from __future__ import annotations

import io
import random
from collections import deque

import numpy as np
import torch
from torch import nn

from motive.messages.ltm import Model

torch.set_num_threads(1)

INPUTS = ["distance", "gripper_speed"]
SCALE = np.array([0.30, 0.20])  # m, m/s: inputs are divided by these


class UtilityNet(nn.Module):
    def __init__(self, hidden: tuple[int, int] = (5, 5)) -> None:
        super().__init__()
        self.net = nn.Sequential(
            nn.Linear(2, hidden[0]), nn.Tanh(), nn.Linear(hidden[0], hidden[1]), nn.Tanh(),
            nn.Linear(hidden[1], 1), nn.Sigmoid(),
        )

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.net(x)


class UtilityModel:
    """One expected-utility model (one goal) with its samples and training curve."""

    def __init__(self, model_id: str, goal: str = "", seed: int = 0, lr: float = 0.3,
                 gamma: float = 0.7, max_trace: int = 12, buffer: int = 2000, balanced: bool = True) -> None:
        torch.manual_seed(seed)
        self.id, self.goal = model_id, goal
        self.net = UtilityNet()
        self.opt = torch.optim.SGD(self.net.parameters(), lr=lr)
        self.gamma, self.max_trace = gamma, max_trace
        self.balanced = balanced
        self.trace: list[np.ndarray] = []
        self.samples: deque[tuple[np.ndarray, float]] = deque(maxlen=buffer)
        self.curve: list[float] = []
        self.updates = 0
        self.reached = 0
        self.episodes = 0
        self._rng = random.Random(seed)
        self.loaded = False  # weights from LTM (a skill learned before), not from this run's samples

    # --- samples ----------------------------------------------------------------
    @staticmethod
    def features(distance: float, speed: float) -> np.ndarray:
        return np.array([distance, speed], dtype=float) / SCALE

    def observe(self, distance: float, speed: float, reached: bool) -> None:
        """Add the robot's state of this step; close the trace when the goal was reached."""
        self.trace.append(self.features(distance, speed))
        if reached:
            n = len(self.trace)
            for t, x in enumerate(self.trace):
                self.samples.append((x, self.gamma ** (n - 1 - t)))
            self.reached += 1
            self.episodes += 1
            self.trace = []
        elif len(self.trace) >= self.max_trace:
            for x in self.trace:
                self.samples.append((x, 0.0))
            self.episodes += 1
            self.trace = []

    def add_sample(self, distance: float, speed: float, target: float) -> None:
        self.samples.append((self.features(distance, speed), float(target)))

    # --- learning -----------------------------------------------------------------
    def train(self, steps: int = 20, batch: int = 32) -> float:
        """SGD on minibatches of the stored samples; returns the mean loss."""
        if not self.samples:
            return float("nan")
        data = list(self.samples)
        # half of each minibatch from the samples of traces that reached the goal (when there
        # are any): reaches are rare among the steps and would otherwise be averaged away
        pos = [s for s in data if s[1] > 0.0] if self.balanced else []
        total = 0.0
        for _ in range(steps):
            n = min(batch, len(data))
            if pos:
                b = ([data[self._rng.randrange(len(data))] for _ in range(n - n // 2)]
                     + [pos[self._rng.randrange(len(pos))] for _ in range(n // 2)])
            else:
                b = [data[self._rng.randrange(len(data))] for _ in range(n)]
            x = torch.tensor(np.array([s[0] for s in b]), dtype=torch.float32)
            y = torch.tensor([[s[1]] for s in b], dtype=torch.float32)
            self.opt.zero_grad()
            loss = nn.functional.mse_loss(self.net(x), y)
            loss.backward()
            self.opt.step()
            total += float(loss.detach())
            self.updates += 1
        mean = total / steps
        self.curve.append(mean)
        return mean

    # --- use --------------------------------------------------------------------------
    def value(self, distance: float | np.ndarray, speed: float | np.ndarray) -> np.ndarray:
        d = np.atleast_1d(np.asarray(distance, dtype=float))
        v = np.atleast_1d(np.asarray(speed, dtype=float))
        x = np.stack(np.broadcast_arrays(d, v), axis=-1) / SCALE
        with torch.no_grad():
            return self.net(torch.tensor(x, dtype=torch.float32)).numpy()[..., 0]

    def gradient(self, distance: float, speed: float) -> np.ndarray:
        """dU/d(distance, speed) at a point (in physical units)."""
        x = torch.tensor(self.features(distance, speed), dtype=torch.float32, requires_grad=True)
        self.net(x[None]).sum().backward()
        return x.grad.numpy() / SCALE

    def choose(self, predicted: list[tuple[float, float]], explore: float = 0.1) -> int:
        """Index of the candidate whose predicted next input has the highest utility."""
        if not predicted:
            raise ValueError("no candidates")
        if self._rng.random() < explore:
            return self._rng.randrange(len(predicted))
        u = self.value(np.array([p[0] for p in predicted]), np.array([p[1] for p in predicted]))
        return int(np.argmax(u))

    def input_range(self, q: float = 95.0) -> dict[str, float]:
        """The ``q``-th percentile of each input over the samples (physical units): the
        region of (distance, speed) the robot has experienced, where the model was fitted."""
        if not self.samples:
            return {}
        x = np.array([s[0] for s in self.samples]) * SCALE
        p = np.percentile(x, q, axis=0)
        return {f"{n}_p{int(q)}": float(v) for n, v in zip(INPUTS, p, strict=True)}

    # --- LTM ---------------------------------------------------------------------------
    def to_model(self, name: str = "", policy: str = "") -> Model:
        buf = io.BytesIO()
        torch.save(self.net.state_dict(), buf)
        return Model(
            id=self.id, kind="utility", name=name or self.id, goal=self.goal, policy=policy,
            inputs=list(INPUTS), outputs=["expected_utility"],
            architecture={"type": "mlp", "inputs": 2, "hidden": [5, 5], "activation": "tanh",
                          "output": "sigmoid", "input_scale": SCALE.tolist(), "gamma": self.gamma,
                          "optimizer": "sgd", "lr": self.opt.param_groups[0]["lr"]},
            weights_format="torch_state_dict", weights=buf.getvalue(),
            stats={**self.input_range(), "samples": float(len(self.samples)), "updates": float(self.updates),
                   "reached": float(self.reached), "episodes": float(self.episodes),
                   "loss": float(self.curve[-1]) if self.curve else float("nan")},
            curve=[float(c) for c in self.curve[-500:]],
        )

    @classmethod
    def from_model(cls, m: Model) -> UtilityModel:
        um = cls(m.id, m.goal)
        if m.weights:
            um.net.load_state_dict(torch.load(io.BytesIO(m.weights), weights_only=True))
        um.curve = list(m.curve)
        um.loaded = True
        return um
