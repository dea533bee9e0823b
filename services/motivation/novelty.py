"""Novelty: a trajectory buffer of the last M states and the novelty of candidate states.

Section 4.2 of the paper (after Salgado et al.)::

    Nov_k = (1/M) sum_{i=1..M} dist(s_c,k, s_i)^n          cgD_o = 1 - Nov_k

States are vectors of percept scalars (``variables``), each scaled to [0, 1] by its
``range``; dist is Euclidean, so dist <= sqrt(d) and Nov_k / d^(n/2) is in [0, 1] (that is
the normalization). An empty buffer makes every state fully novel (Nov = 1).

Each step the motivation scores the current state against the buffer (``novelty``, the input
of the novelty drive), draws N random candidates uniformly in the scaled state box from a
seeded RNG (``novelty_best``: the best novelty available anywhere) and then appends the
current state. The executive scores its own candidates' predicted states through the
``motivation/novelty`` queryable (same buffer, same formula). Everything is vectorized.
"""

from __future__ import annotations

import threading
from collections.abc import Mapping
from typing import Any

import msgspec
import numpy as np


class NoveltyConfig(msgspec.Struct, forbid_unknown_fields=True, kw_only=True):
    # percept scalars that make up a state, with the range used to scale each to [0, 1]
    variables: dict[str, tuple[float, float]] = msgspec.field(
        default_factory=lambda: {
            "focus_distance": (0.0, 1.0),  # m; beyond 1 m everything is 'far'
            "focus_angle": (-3.1416, 3.1416),  # rad
            "gripper_speed": (0.0, 0.5),  # m/s
            "holding": (0.0, 1.0),
            "object_between_pads": (0.0, 1.0),
        }
    )
    buffer: int = 20  # M, states kept (the authors' code used 20)
    candidates: int = 25  # N, random candidates drawn per step (about 25 in the authors' code)
    exponent: float = 0.5  # n, balance between distant and near states (0.5 in their code)


class NoveltyError(ValueError):
    pass


class Novelty:
    """Trajectory buffer and novelty scores. ``score`` is thread-safe (used by the queryable)."""

    def __init__(self, cfg: NoveltyConfig, seed: int = 0) -> None:
        if cfg.buffer < 1 or cfg.candidates < 0 or cfg.exponent <= 0:
            raise NoveltyError("novelty: buffer >= 1, candidates >= 0 and exponent > 0 needed")
        self.cfg = cfg
        self.names = list(cfg.variables)
        self.dim = len(self.names)
        if self.dim == 0:
            raise NoveltyError("novelty: at least one variable is needed")
        lo = np.array([cfg.variables[n][0] for n in self.names], dtype=np.float64)
        hi = np.array([cfg.variables[n][1] for n in self.names], dtype=np.float64)
        if np.any(hi <= lo):
            raise NoveltyError(f"novelty: every range needs hi > lo, got {cfg.variables}")
        self.lo, self.span = lo, hi - lo
        self.rng = np.random.default_rng(seed)
        self.buf = np.zeros((cfg.buffer, self.dim), dtype=np.float64)
        self.count = 0  # states appended so far
        self._lock = threading.Lock()

    def scale(self, raw: np.ndarray, cols: np.ndarray | None = None) -> np.ndarray:
        lo = self.lo if cols is None else self.lo[cols]
        span = self.span if cols is None else self.span[cols]
        return np.clip((raw - lo) / span, 0.0, 1.0)

    def vector(self, env: Mapping[str, Any]) -> np.ndarray:
        try:
            raw = np.array([float(env[n]) for n in self.names], dtype=np.float64)
        except KeyError as exc:
            raise NoveltyError(f"novelty: percept scalar {exc.args[0]!r} is missing") from None
        return self.scale(raw)

    def _nov(self, cand: np.ndarray, buf: np.ndarray, cols: np.ndarray | None = None) -> np.ndarray:
        """Nov of scaled candidates (K, d') against a buffer (M, d) restricted to ``cols``."""
        if buf.shape[0] == 0:
            return np.ones(cand.shape[0])
        b = buf if cols is None else buf[:, cols]
        diff = cand[:, None, :] - b[None, :, :]
        d2 = np.einsum("kmd,kmd->km", diff, diff)  # squared distances
        half = self.cfg.exponent / 2.0
        norm = float(b.shape[1]) ** half
        nov = (d2**half).sum(axis=1) / (b.shape[0] * norm)  # dist^n = (dist^2)^(n/2)
        return np.clip(nov, 0.0, 1.0)

    def _buffer(self) -> np.ndarray:
        m = min(self.count, self.cfg.buffer)
        return self.buf[:m].copy()

    def step(self, env: Mapping[str, Any]) -> tuple[float, float]:
        """Score the current state and N random candidates, then append the state."""
        x = self.vector(env)
        with self._lock:
            buf = self._buffer()
        if self.cfg.candidates:  # the current state and the N candidates in one pass
            cands = self.rng.random((self.cfg.candidates, self.dim))
            scores = self._nov(np.vstack((x[None, :], cands)), buf)
            nov, best = float(scores[0]), float(scores.max())
        else:
            nov = best = float(self._nov(x[None, :], buf)[0])
        with self._lock:
            self.buf[self.count % self.cfg.buffer] = x
            self.count += 1
        return nov, best

    def score(self, variables: list[str], candidates: list[list[float]]) -> list[float]:
        """Nov of raw candidate states given over ``variables`` (a subset of the state's)."""
        unknown = [v for v in variables if v not in self.names]
        if unknown or not variables:
            raise NoveltyError(
                f"novelty: unknown variables {unknown}; the state is {self.names}"
                if unknown
                else "novelty: no variables given"
            )
        cols = np.array([self.names.index(v) for v in variables], dtype=np.int64)
        arr = np.asarray(candidates, dtype=np.float64)
        if arr.ndim != 2 or arr.shape[1] != len(variables):
            raise NoveltyError(
                f"novelty: candidates must be a list of {len(variables)}-vectors, got shape "
                f"{list(arr.shape)}"
            )
        if not np.all(np.isfinite(arr)):
            raise NoveltyError("novelty: candidates contain NaN or infinity")
        with self._lock:
            buf = self._buffer()
        return self._nov(self.scale(arr, cols), buf, cols).tolist()
