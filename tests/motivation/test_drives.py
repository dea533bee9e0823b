"""Drive functions, normalization, homeostatic satiation, heterostatic floor, spec errors."""

import math
from pathlib import Path

import pytest

from motive.config import ConfigError
from services.motivation.drives import Drive, DriveSet
from services.motivation.spec import load_drives, parse_drives

REPO = Path(__file__).resolve().parents[2]


def one(drive: dict) -> Drive:
    spec = parse_drives({"drives": {"d": {"kind": "operational", **drive}}})
    return Drive("d", spec.drives["d"])


def value(drive: dict, x: float) -> float:
    return one(drive).value_f({"x": x}, None)


@pytest.mark.parametrize(
    "function,x,want",
    [
        ({"type": "linear", "slope": -1, "offset": 1}, 0.25, 0.75),
        ({"type": "linear", "slope": 2}, 0.3, 0.6),
        ({"type": "power", "a": 0.8, "b": 10}, 0.5, 0.8**5),
        ({"type": "power", "a": 0.8, "b": 10, "scale": 0.5}, 0.0, 0.5),
        ({"type": "exponential", "a": 1.0, "b": -2.0}, 0.5, math.exp(-1.0)),
        ({"type": "tanh", "a": 2.0}, 0.3, math.tanh(0.6)),
        ({"type": "logistic", "k": 12, "x0": 0.3}, 0.3, 0.5),
        ({"type": "logistic", "k": 12, "x0": 0.3}, 0.0, 1 / (1 + math.exp(3.6))),
        ({"type": "piecewise", "points": [[0, 0], [1, 0], [2, 1]]}, 1.5, 0.5),
        ({"type": "piecewise", "points": [[0, 0], [1, 0], [2, 1]]}, 5.0, 1.0),
        ({"type": "piecewise", "points": [[0, 0.2], [1, 0.8]]}, -3.0, 0.2),
        ({"type": "expression", "expr": "x * x + 0.1"}, 0.5, 0.35),
    ],
)
def test_functions(function, x, want):
    assert value({"input": "x", "function": function}, x) == pytest.approx(want)


def test_normalization_and_clipping():
    d = {"input": "x", "function": {"type": "power", "a": 0.8, "b": 10},
         "normalize": {"lo": 0.8**10, "hi": 1.0}}
    assert value(d, 1.0) == pytest.approx(0.0, abs=1e-12)  # full light: no energy drive
    assert value(d, 0.0) == pytest.approx(1.0)
    assert 0 < value(d, 0.3) < 1
    assert value({"input": "x", "function": {"type": "linear", "slope": 5}}, 1.0) == 1.0
    assert value({"input": "x", "function": {"type": "linear", "slope": -5}}, 1.0) == 0.0


def test_energy_shape_is_decreasing_in_light():
    spec = load_drives(REPO / "experiments/operational/drives.yaml")
    d = Drive("energy", spec.drives["energy"])
    vals = [d.value_f({"light": x / 20}, None) for x in range(21)]
    # 1 (the drive limit) below light 0.35, strictly decreasing from 0.35 to 0.5, 0 from 0.5 up
    assert all(v == pytest.approx(1.0, abs=1e-3) for v in vals[:8])
    assert all(b < a for a, b in zip(vals[7:10], vals[8:11], strict=False))
    assert all(v == pytest.approx(0.0, abs=1e-6) for v in vals[10:])
    assert 0.55 < d.value_f({"light": 0.4}, None) < 0.7


def test_expression_input_and_history():
    d = one({"input": "delta(count) > 0.5", "function": {"type": "linear", "slope": -1, "offset": 1}})
    assert d.value_f({"count": 1}, {"count": 0}) == 0.0
    assert d.value_f({"count": 1}, {"count": 1}) == 1.0


def test_homeostatic_task_drive_satiates_and_fades_back():
    spec = load_drives(REPO / "experiments/operational/drives.yaml")
    task = Drive("task", spec.drives["task"])
    seq = [0, 0, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1]  # a piece is stored at step 2
    raws, reduced = [], []
    prev = None
    for n in seq:
        env = {"pieces_in_storage": n}
        v = task.step(env, prev)
        raws.append(v.raw)
        reduced.append(v.reduced)
        prev = env
    assert raws[:2] == [1.0, 1.0]
    assert raws[2] == 0.0 and reduced[2] and sum(reduced) == 1
    # the operational design (drives.yaml): no lingering satiation, fully active again at once
    assert raws[3:] == [1.0] * (len(seq) - 3)
    assert task.step({"pieces_in_storage": 1}, {"pieces_in_storage": 1}).weighted == pytest.approx(0.85)


def test_homeostatic_satisfied_expression_rising_edge_only():
    spec = load_drives(REPO / "experiments/operational/drives.yaml")
    human = Drive("human", spec.drives["human"])
    frames = [
        {"human_present": 0, "thumbs_up": 0},
        {"human_present": 1, "thumbs_up": 0},
        {"human_present": 1, "thumbs_up": 0},
        {"human_present": 1, "thumbs_up": 1},  # satisfied
        {"human_present": 1, "thumbs_up": 0},  # still there, marker gone: satiated
        {"human_present": 0, "thumbs_up": 0},
        {"human_present": 1, "thumbs_up": 0},  # back after 3 steps: drive partly faded back
    ]
    out = []
    prev = None
    for f in frames:
        out.append(human.step(f, prev))
        prev = f
    assert [v.raw for v in out[:3]] == [0.0, 1.0, 1.0]
    assert out[3].reduced and out[3].raw == 0.0
    assert not any(v.reduced for i, v in enumerate(out) if i != 3)  # leaving is not satisfaction
    assert out[4].raw == pytest.approx(0.1) and out[4].satiated
    assert out[6].raw == pytest.approx(0.3)


def test_exponential_fade():
    d = one({"input": "x", "regulation": {"type": "homeostatic", "satisfied": "x < 0.5",
                                          "fade": {"shape": "exponential", "steps": 2}}})
    prev = None
    vals = []
    for x in [1, 0, 1, 1, 1, 1]:
        vals.append(d.step({"x": x}, prev).raw)
        prev = {"x": x}
    assert vals[1] == 0.0
    assert vals[2] == pytest.approx(1 - 0.5**0.5) and vals[3] == pytest.approx(0.5)


def test_heterostatic_never_zero_and_reduced():
    d = one({"kind": "cognitive", "input": "1 - x",
             "regulation": {"type": "heterostatic", "floor": 0.05, "reduced_delta": 0.5}})
    v0 = d.step({"x": 0.0}, None)
    v1 = d.step({"x": 1.0}, {"x": 0.0})
    assert v0.raw == 1.0 and not v0.reduced
    assert v1.raw == 0.05 and v1.reduced  # floor, and a fall of 0.95 >= 0.5


def test_coefficient_weighting():
    spec = parse_drives({"drives": {"a": {"kind": "operational", "input": "x", "coefficient": 0.85}}})
    (v,) = DriveSet(spec).step({"x": 0.5}, None)
    assert v.weighted == pytest.approx(0.425) and v.coefficient == 0.85


def test_bad_input_keeps_previous_value_and_says_why():
    d = one({"input": "x"})
    assert d.step({"x": 0.4}, None).raw == 0.4
    v = d.step({"y": 1.0}, {"x": 0.4})
    assert v.raw == 0.4 and "'x'" in v.error


@pytest.mark.parametrize(
    "drive,field",
    [
        ({"kind": "operational", "input": "x", "coefficient": "high"}, "$.drives.d.coefficient"),
        ({"kind": "sometimes", "input": "x"}, "$.drives.d.kind"),
        ({"kind": "operational", "input": "x +"}, "$.drives.d.input"),
        ({"kind": "operational", "input": "x", "function": {"type": "cubic"}}, "$.drives.d.function"),
        ({"kind": "operational", "input": "x", "function": {"type": "power"}}, "$.drives.d.function"),
        ({"kind": "operational", "input": "x",
          "function": {"type": "piecewise", "points": [[1, 0], [0, 1]]}}, "$.drives.d.function.points"),
        ({"kind": "operational", "input": "x", "normalize": {"lo": 1, "hi": 0}}, "$.drives.d.normalize"),
        ({"kind": "operational", "input": "x",
          "regulation": {"type": "homeostatic", "satisfied": "x >"}}, "$.drives.d.regulation.satisfied"),
        ({"kind": "operational", "input": "x", "colour": "red"}, "$.drives.d"),
    ],
)
def test_spec_errors_name_file_and_field(tmp_path, drive, field):
    import yaml

    f = tmp_path / "drives.yaml"
    f.write_text(yaml.safe_dump({"drives": {"d": drive}}))
    with pytest.raises(ConfigError) as ei:
        load_drives(f)
    assert ei.value.source == str(f)
    assert ei.value.field.startswith(field), ei.value.field
    assert str(f) in str(ei.value)


def test_experiment_specs_load():
    op = load_drives(REPO / "experiments/operational/drives.yaml")
    c = {n: d.coefficient for n, d in op.drives.items()}
    assert c["task"] == 0.85 and c["human"] == 0.95 and c["energy"] == 1.0
    assert c["novelty"] == 0.6 and c["effectance"] == 1.0
    assert c["maintenance"] < 0.5 and c["integrity"] < 0.5
    boot = load_drives(REPO / "experiments/bootstrap/drives.yaml")
    assert set(boot.drives) == {"novelty", "effectance"}
    assert boot.drives["novelty"].coefficient == boot.drives["effectance"].coefficient
