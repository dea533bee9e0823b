"""The expression language: parsing, precedence, functions, history, errors."""

import math

import pytest

from motive.expr import ExprEvalError, ExprNameError, ExprSyntaxError, compile_expr, parse

ENV = {"x": 2.0, "y": 0.5, "light": 0.25, "on": 1.0, "off": 0.0, "cls": "green_brick"}


@pytest.mark.parametrize(
    "src,want",
    [
        ("1 + 2 * 3", 7.0),
        ("(1 + 2) * 3", 9.0),
        ("-2^2", -4.0),
        ("2^3^2", 512.0),
        ("2 ** -1", 0.5),
        ("x / 4 - y", 0.0),
        ("7 % 4", 3.0),
        ("1 - on * off", 1.0),
        ("0.8 ^ (light * 10)", 0.8**2.5),
        ("1e-3 * 1000", 1.0),
        (".5 + .5", 1.0),
        ("x > 1 and y < 1", True),
        ("x > 1 and y > 1", False),
        ("off or on", True),
        ("not on", False),
        ("not off and on", True),
        ("0 < y <= 0.5", True),
        ("0 < x <= 1", False),
        ("x == 2 != 3", True),
        ("3 if on else 4", 3.0),
        ("3 if off else 4 if off else 5", 5.0),
        ("if x > 1 then 10 else 20", 10.0),
        ("x + 1 if off else x - 1", 1.0),
        ("min(x, y, 3)", 0.5),
        ("max(x, y)", 2.0),
        ("abs(-x)", 2.0),
        ("clip(x, 0, 1)", 1.0),
        ("clip(-x, 0, 1)", 0.0),
        ("tanh(0)", 0.0),
        ("exp(0)", 1.0),
        ("log(exp(2))", 2.0),
        ("log(8, 2)", 3.0),
        ("pow(x, 3)", 8.0),
        ("sqrt(16)", 4.0),
        ("logistic(0)", 0.5),
        ("logistic(x, 10, 2)", 0.5),
        ("cls == 'green_brick'", True),
        ('cls != "box"', True),
        ("true + true", 2),
        ("false", False),
    ],
)
def test_values(src, want):
    got = compile_expr(src)(ENV)
    if isinstance(want, float):
        assert got == pytest.approx(want)
    else:
        assert got == want


def test_short_circuit_does_not_touch_missing_names():
    assert compile_expr("off and missing > 1")(ENV) is False
    assert compile_expr("on or missing")(ENV) is True
    assert compile_expr("1 if on else missing")(ENV) == 1.0


def test_prev_and_delta():
    e = compile_expr("delta(light)")
    assert e({"light": 0.9}, prev={"light": 0.4}) == pytest.approx(0.5)
    assert e({"light": 0.9}) == 0.0  # no previous step: prev = current
    assert compile_expr("prev(light, -1)")({"light": 0.9}) == -1.0
    assert compile_expr("prev(light)")({"light": 0.9}, {"light": 0.1}) == 0.1


def test_names_are_collected():
    assert compile_expr("a + prev(b) + delta(c) if d else max(e, 1)").names == set("abcde")


def test_canonical_str_roundtrip():
    for src in ["-2^2 + x * (y - 1)", "a if b > 1 and not c else d", "0 < x <= 1"]:
        once = str(parse(src))
        assert str(parse(once)) == once
        env = {"a": 1, "b": 2, "c": 0, "d": 3, "x": 0.5, "y": 4}
        assert compile_expr(once)(env) == compile_expr(src)(env)


@pytest.mark.parametrize(
    "src,col",
    [("1 +", 3), ("foo(1)", 0), ("(1", 2), ("1 2", 2), ("clip(1)", 0), ("prev(1)", 5),
     ("x $ 2", 2), ("", 0), ("1 if x", 6), ("if x then 1", 11), ("max()", 0), (")", 0)],
)
def test_syntax_errors_name_expression_and_column(src, col):
    with pytest.raises(ExprSyntaxError) as ei:
        compile_expr(src)
    assert ei.value.col == col
    assert repr(src) in str(ei.value)
    assert f"column {col + 1}" in str(ei.value)


def test_unknown_name_is_clear():
    e = compile_expr("lihgt * 2")
    with pytest.raises(ExprNameError) as ei:
        e({"light": 1.0})
    msg = str(ei.value)
    assert "'lihgt'" in msg and "light" in msg and "lihgt * 2" in msg
    with pytest.raises(ExprNameError):
        compile_expr("lihgt", allowed=["light"])


def test_runtime_errors_are_clear():
    with pytest.raises(ExprEvalError, match="log"):
        compile_expr("log(x)")({"x": 0.0})
    with pytest.raises(ExprEvalError, match="/"):
        compile_expr("1 / x")({"x": 0.0})
    with pytest.raises(ExprEvalError, match="fractional"):
        compile_expr("x ^ 0.5")({"x": -1.0})
    with pytest.raises(ExprEvalError):
        compile_expr("cls < 1")(ENV)
    with pytest.raises(ExprEvalError):
        compile_expr("cls").value(ENV)


def test_no_eval_escape():
    for src in ["__import__('os')", "x.__class__", "().__class__"]:
        with pytest.raises((ExprSyntaxError, ExprNameError)):
            compile_expr(src)(ENV)


def test_fast():
    import time

    e = compile_expr("1 - assembled * in_storage if human_present < 0.5 else tanh(2 * x)")
    env = {"assembled": 1.0, "in_storage": 0.0, "human_present": 1.0, "x": 0.3}
    t = time.perf_counter()
    for _ in range(20000):
        e(env)
    per = (time.perf_counter() - t) / 20000
    assert per < 50e-6, per
    assert e(env) == pytest.approx(math.tanh(0.6))
