"""Drive evaluation: input -> function -> normalization -> regulation -> coefficient.

For drive j at step t (env = percept scalars plus the internal scalars of spec.py)::

    x      = input(env, prev_env)
    D_f    = clip((f(x) - lo) / (hi - lo), 0, 1)
    homeostatic:   s = 1 on the rising edge of ``satisfied`` (or when D_f falls to ``below``
                   or less from above it), else s fades (linear or exponential);
                   D = D_f * (1 - s)
    heterostatic:  D = max(floor, D_f)
    weighted = c_j * D

'Drive reduced' (an event and a learning signal) is the satiation trigger of a homeostatic
drive, or a fall of ``reduced_delta`` or more of a heterostatic drive in one step.
An input that cannot be evaluated (a scalar missing from the percept, a domain error) does not
stop the service: the drive keeps its previous value and ``error`` says why.
"""

from __future__ import annotations

import bisect
import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

from motive.expr import ExprError, compile_expr
from services.motivation.spec import (
    DriveSpec,
    DrivesSpec,
    Exponential,
    Expression,
    Homeostatic,
    Linear,
    Logistic,
    Piecewise,
    Power,
    Tanh,
)


def make_function(f: Any) -> Callable[[float, Mapping[str, Any], Mapping[str, Any] | None], float]:
    """The drive function f(x, env, prev) of a spec.Function."""
    if isinstance(f, Linear):
        s, o = f.slope, f.offset
        return lambda x, e, p: s * x + o
    if isinstance(f, Power):
        a, b, sc = f.a, f.b, f.scale

        def power(x: float, e: Any, p: Any) -> float:
            z = b * x * math.log(a)
            return sc * (math.exp(z) if z < 700 else math.inf)

        return power
    if isinstance(f, Exponential):
        a, b = f.a, f.b
        return lambda x, e, p: a * math.exp(min(700.0, b * x))
    if isinstance(f, Tanh):
        a = f.a
        return lambda x, e, p: math.tanh(a * x)
    if isinstance(f, Logistic):
        k, x0 = f.k, f.x0

        def logistic(x: float, e: Any, p: Any) -> float:
            z = -k * (x - x0)
            return 0.0 if z > 700 else 1.0 / (1.0 + math.exp(z))

        return logistic
    if isinstance(f, Piecewise):
        xs = [pt[0] for pt in f.points]
        ys = [pt[1] for pt in f.points]

        def table(x: float, e: Any, p: Any) -> float:
            if x <= xs[0]:
                return ys[0]
            if x >= xs[-1]:
                return ys[-1]
            i = bisect.bisect_right(xs, x)
            x0, x1, y0, y1 = xs[i - 1], xs[i], ys[i - 1], ys[i]
            return y0 + (y1 - y0) * (x - x0) / (x1 - x0)

        return table
    if isinstance(f, Expression):
        ex = compile_expr(f.expr)

        def expression(x: float, e: Mapping[str, Any], p: Mapping[str, Any] | None) -> float:
            env = dict(e)
            env["x"] = x
            return float(ex(env, p))

        return expression
    raise TypeError(f"unknown drive function {f!r}")


@dataclass(slots=True)
class DriveValue:
    name: str
    kind: str
    value_f: float  # D_f, the normalized function value before regulation
    raw: float  # D in [0, 1]
    coefficient: float
    weighted: float
    satiation: float  # s in [0, 1] (homeostatic; 0 for heterostatic)
    satiated: bool
    reduced: bool  # the drive was just reduced (see module doc)
    error: str = ""


class Drive:
    """One drive with its regulation state."""

    def __init__(self, name: str, spec: DriveSpec) -> None:
        self.name = name
        self.spec = spec
        self.kind = spec.kind
        self.coefficient = spec.coefficient
        self._input = compile_expr(spec.input)
        self._f = make_function(spec.function)
        self._lo, self._hi = spec.normalize.lo, spec.normalize.hi
        reg = spec.regulation
        self.homeostatic = isinstance(reg, Homeostatic)
        self._satisfied = (
            compile_expr(reg.satisfied) if self.homeostatic and reg.satisfied else None
        )
        self.names = set(self._input.names)
        if self._satisfied is not None:
            self.names |= self._satisfied.names
        if isinstance(spec.function, Expression):
            self.names |= compile_expr(spec.function.expr).names - {"x"}
        self.reset()

    def reset(self) -> None:
        self.s = 0.0  # satiation
        self._was_satisfied: bool | None = None  # None: no previous step
        self._prev_f: float | None = None
        self._prev_raw: float | None = None
        self.errors = 0

    def value_f(self, env: Mapping[str, Any], prev: Mapping[str, Any] | None) -> float:
        x = self._input.value(env, prev)
        y = float(self._f(x, env, prev))
        if math.isnan(y):
            raise ExprError("the drive function gave NaN", self.spec.input)
        d = (y - self._lo) / (self._hi - self._lo)
        return 0.0 if d < 0.0 else 1.0 if d > 1.0 else d

    def step(self, env: Mapping[str, Any], prev: Mapping[str, Any] | None) -> DriveValue:
        error = ""
        try:
            d_f = self.value_f(env, prev)
            satisfied_now = None
            if self._satisfied is not None:
                satisfied_now = self._satisfied.truth(env, prev)
        except ExprError as exc:  # keep the previous value, say why
            self.errors += 1
            error = f"drive {self.name}: {exc.msg} in {exc.source!r}"
            d_f = self._prev_f if self._prev_f is not None else 0.0
            satisfied_now = self._was_satisfied if self._satisfied is not None else None
        reduced = False
        reg = self.spec.regulation
        if self.homeostatic:
            fade = reg.fade
            if satisfied_now is None:  # no explicit condition: D_f falling to `below`
                satisfied_now = d_f <= reg.below
            # a rising edge only: the first step (no previous) and errors never trigger
            trigger = bool(satisfied_now) and self._was_satisfied is False and not error
            # fade the old satiation first, then a new trigger sets it to 1
            if fade.steps == 0:
                self.s = 0.0
            elif fade.shape == "linear":
                self.s = max(0.0, self.s - 1.0 / fade.steps)
            else:
                self.s *= 0.5 ** (1.0 / fade.steps)
                if self.s < 0.01:
                    self.s = 0.0
            if trigger:
                reduced = True
                if fade.steps > 0:
                    self.s = 1.0
            self._was_satisfied = bool(satisfied_now)
            raw = d_f * (1.0 - self.s)
        else:
            raw = max(reg.floor, d_f)
            if self._prev_raw is not None and self._prev_raw - raw >= reg.reduced_delta:
                reduced = True
        self._prev_f = d_f
        self._prev_raw = raw
        return DriveValue(
            name=self.name,
            kind=self.kind,
            value_f=d_f,
            raw=raw,
            coefficient=self.coefficient,
            weighted=self.coefficient * raw,
            satiation=self.s,
            satiated=self.s > 0.0,
            reduced=reduced,
            error=error,
        )

    # state for a restart-free snapshot (tests)
    def snapshot(self) -> tuple[float, bool | None, float | None, float | None]:
        return (self.s, self._was_satisfied, self._prev_f, self._prev_raw)


class DriveSet:
    """Every drive of a spec, evaluated together, in the spec's order."""

    def __init__(self, spec: DrivesSpec) -> None:
        self.spec = spec
        self.drives = [Drive(name, d) for name, d in spec.drives.items()]
        self.by_name = {d.name: d for d in self.drives}

    def step(self, env: Mapping[str, Any], prev: Mapping[str, Any] | None) -> list[DriveValue]:
        return [d.step(env, prev) for d in self.drives]

    def names(self) -> set[str]:
        out: set[str] = set()
        for d in self.drives:
            out |= d.names
        return out
