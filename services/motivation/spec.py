"""The designer's spec: needs and drives, in YAML, validated into msgspec Structs.

A drive reads an ``input`` (a percept scalar name or an expression of motive.expr over the
percept scalars and the motivation's own internal scalars, see ``INTERNAL_SCALARS``), maps it
through a ``function``, normalizes the result to [0, 1] and is weighted by ``coefficient``.
``regulation`` says whether it is homeostatic (reaches zero, stays satiated for a while,
re-activates as the satiation fades) or heterostatic (never zero).

Example (one drive)::

    drives:
      energy:
        kind: operational
        input: light
        function: {type: power, a: 0.8, b: 10}
        normalize: {lo: 0.107, hi: 1.0}
        coefficient: 1.0
        regulation: {type: homeostatic, satisfied: "delta(light) > 0.2", fade: {steps: 5}}

Errors name the file and the field, e.g.
``drives.yaml: $.drives.energy.function.a: Expected `float`, got `str```.
"""

from __future__ import annotations

import hashlib
from pathlib import Path
from typing import Annotated, Any, Literal

import msgspec

from motive import config as cfgmod
from motive.expr import ExprError, compile_expr

# Scalars the motivation service adds to the percept scalars before evaluating drives, goal
# predicates and contexts (domain-independent measures of the cognitive system itself).
INTERNAL_SCALARS = {
    "novelty": "Nov of the current state against the trajectory buffer, [0, 1]",
    "novelty_best": "max Nov over the N random candidates of this step, [0, 1]",
    "prediction_error": "the world model's latest prediction error e >= 0 (0 if none recent)",
    "virtual_error": "the largest interest (related error) of the unretired virtual goals",
    "focus_class": "class of the object in focus ('' if none) - a string",
    "focus_moved": "m the focus object moved since the previous percept (0 if new or none)",
    "objects_moved": "m, the largest move of any object since the previous percept",
    "moved_class": "class of the object that moved most ('' if none) - a string",
    "moved_gripper_distance": "m, gripper to that object at the previous percept (1000 if none)",
    "tick": "the percept's tick",
}

Coef = Annotated[float, msgspec.Meta(ge=0.0)]


class Struct(msgspec.Struct, forbid_unknown_fields=True, kw_only=True):
    pass


# --- drive functions (tag: type) --------------------------------------------------------


class Linear(Struct, tag="linear", tag_field="type"):
    """D = slope * x + offset."""

    slope: float = 1.0
    offset: float = 0.0


class Power(Struct, tag="power", tag_field="type"):
    """D = scale * a ^ (b * x)  (Fig. 3-left / Fig. 6-right: the energy drive)."""

    a: Annotated[float, msgspec.Meta(gt=0.0)]
    b: float = 1.0
    scale: float = 1.0


class Exponential(Struct, tag="exponential", tag_field="type"):
    """D = a * exp(b * x)."""

    a: float = 1.0
    b: float = -1.0


class Tanh(Struct, tag="tanh", tag_field="type"):
    """D = tanh(a * x)  (Fig. 3-right: the integrity drive on motor effort)."""

    a: float = 1.0


class Logistic(Struct, tag="logistic", tag_field="type"):
    """D = 1 / (1 + exp(-k (x - x0)))."""

    k: float = 1.0
    x0: float = 0.0


class Piecewise(Struct, tag="piecewise", tag_field="type"):
    """Linear interpolation through ``points`` [[x, y], ...] (x increasing), flat outside."""

    points: list[tuple[float, float]]


class Expression(Struct, tag="expression", tag_field="type"):
    """D = expr, where ``x`` is the input and any percept/internal scalar may appear."""

    expr: str


Function = Linear | Power | Exponential | Tanh | Logistic | Piecewise | Expression


class Normalize(Struct):
    """D_norm = clip((D - lo) / (hi - lo), 0, 1)."""

    lo: float = 0.0
    hi: float = 1.0


class Fade(Struct):
    """How the satiation s (1 right after the need is met) fades back to 0.

    linear: s falls by 1/steps per step; exponential: s halves every ``steps`` steps (and is
    set to 0 below 0.01); steps 0: no satiation (the drive follows its input at once).
    """

    shape: Literal["linear", "exponential"] = "linear"
    steps: Annotated[int, msgspec.Meta(ge=0)] = 10


class Homeostatic(Struct, tag="homeostatic", tag_field="type"):
    """Can reach zero. When the need is met (``satisfied`` turns true, or without it the
    function value falls to ``below`` or less), the satiation s is set to 1; the drive is then
    D = D_f * (1 - s) while s fades, so it rises again as the effect fades."""

    satisfied: str | None = None  # expression; its rising edge means the need was just met
    below: Annotated[float, msgspec.Meta(ge=0.0, le=1.0)] = 0.05
    fade: Fade = msgspec.field(default_factory=Fade)


class Heterostatic(Struct, tag="heterostatic", tag_field="type"):
    """Never zero: D = max(floor, D_f). A fall of ``reduced_delta`` or more in one step is a
    'drive reduced' event."""

    floor: Annotated[float, msgspec.Meta(gt=0.0, le=1.0)] = 0.05
    reduced_delta: Annotated[float, msgspec.Meta(gt=0.0)] = 0.25


Regulation = Homeostatic | Heterostatic


class DriveSpec(Struct):
    kind: Literal["operational", "cognitive"]
    input: str  # a percept scalar name or an expression
    function: Function = msgspec.field(default_factory=Linear)
    normalize: Normalize = msgspec.field(default_factory=Normalize)
    coefficient: Coef = 1.0
    regulation: Regulation = msgspec.field(default_factory=Heterostatic)
    need: str = ""  # the need n_j this drive serves (documentation)
    # the effectance drive (services/motivation/effectance.py) makes virtual goals where an
    # unpredicted effect happens, linked to it, only when this is true
    virtual_goals: bool = False
    doc: str = ""


class DrivesSpec(Struct):
    """The whole designer spec of one experiment."""

    drives: dict[str, DriveSpec]
    version: Literal[1] = 1
    doc: str = ""


def _check_expr(source: str, text: str, field: str) -> None:
    try:
        compile_expr(text)
    except ExprError as exc:
        raise cfgmod.ConfigError(source, field, str(exc)) from None


def validate(spec: DrivesSpec, source: str) -> DrivesSpec:
    """Checks msgspec cannot do: expressions parse, tables are sorted, ranges make sense."""
    if not spec.drives:
        raise cfgmod.ConfigError(source, "$.drives", "at least one drive is needed")
    for name, d in spec.drives.items():
        at = f"$.drives.{name}"
        if not name.isidentifier():
            raise cfgmod.ConfigError(source, at, f"drive name {name!r} must be an identifier")
        _check_expr(source, d.input, f"{at}.input")
        f = d.function
        if isinstance(f, Expression):
            _check_expr(source, f.expr, f"{at}.function.expr")
        if isinstance(f, Piecewise):
            xs = [p[0] for p in f.points]
            if len(xs) < 2:
                raise cfgmod.ConfigError(source, f"{at}.function.points", "needs 2 points or more")
            if any(b <= a for a, b in zip(xs, xs[1:], strict=False)):
                raise cfgmod.ConfigError(
                    source, f"{at}.function.points", f"x must increase strictly, got {xs}"
                )
        if d.normalize.hi <= d.normalize.lo:
            raise cfgmod.ConfigError(
                source, f"{at}.normalize", f"hi ({d.normalize.hi}) must exceed lo ({d.normalize.lo})"
            )
        r = d.regulation
        if isinstance(r, Homeostatic) and r.satisfied is not None:
            _check_expr(source, r.satisfied, f"{at}.regulation.satisfied")
    return spec


def _convert(data: Any, source: str) -> DrivesSpec:
    """Validate drive by drive, so that errors name the drive: ``$.drives.task.function.a``."""
    if not isinstance(data, dict):
        raise cfgmod.ConfigError(source, "$", "the top level must be a mapping")
    raw = data.get("drives")
    if not isinstance(raw, dict):
        raise cfgmod.ConfigError(source, "$.drives", "must be a mapping: drive name -> drive")
    drives: dict[str, DriveSpec] = {}
    for name, d in raw.items():
        try:
            drives[str(name)] = msgspec.convert(d, DriveSpec, strict=False)
        except msgspec.ValidationError as exc:
            text, _, loc = str(exc).partition(" - at `")
            field = f"$.drives.{name}" + (loc.rstrip("`")[1:] if loc else "")
            raise cfgmod.ConfigError(source, field, text) from None
    top = cfgmod.convert({**data, "drives": {}}, DrivesSpec, source)
    return msgspec.structs.replace(top, drives=drives)


def load_drives(path: str | Path) -> DrivesSpec:
    """Read, validate and check a drives file; raises ConfigError naming the file and field."""
    source = str(path)
    return validate(_convert(cfgmod.read_file(path), source), source)


def parse_drives(data: dict, source: str = "<drives>") -> DrivesSpec:
    return validate(_convert(data, source), source)


def spec_hash(spec: DriveSpec) -> str:
    """sha256 of a drive's canonical spec (recorded with the drive in LTM)."""
    return hashlib.sha256(msgspec.json.encode(spec)).hexdigest()
