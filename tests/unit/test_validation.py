"""Tests of the shared parameter checks (goalbayes/_validation.py)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pytest

from goalbayes._validation import (
    Integral,
    Interval,
    Real,
    StrOptions,
    check_bool,
    check_choice,
    check_int,
    check_real,
    validate_params,
)


def test_check_int_accepts_python_and_numpy_integers():
    assert check_int("n", 3, min=1) == 3
    assert type(check_int("n", np.int64(4), min=1, max=4)) is int


@pytest.mark.parametrize("value", [True, 2.0, "3", None, np.float64(1.0)])
def test_check_int_rejects_non_integers(value):
    with pytest.raises(ValueError, match=r"^n must be an integer; got"):
        check_int("n", value)


def test_check_int_bounds_message_names_parameter_and_range():
    with pytest.raises(ValueError, match=r"^f: n must be an integer in \[1, 5\]; got 0$"):
        check_int("n", 0, min=1, max=5, caller="f")
    with pytest.raises(ValueError, match=r"in \[-inf, 5\]"):
        check_int("n", 6, max=5)


def test_check_real_bounds_and_closedness():
    assert check_real("x", 1, min=0) == 1.0
    assert check_real("x", 0.0, min=0.0, closed="both") == 0.0
    with pytest.raises(ValueError, match=r"x must be in \(0.0, inf\); got 0.0"):
        check_real("x", 0.0, min=0.0, closed="neither")
    with pytest.raises(ValueError, match=r"x must be in \[0.0, 1.0\)"):
        check_real("x", 1.0, min=0.0, max=1.0, closed="left")
    with pytest.raises(ValueError, match="closed must be one of"):
        check_real("x", 1.0, closed="open")


@pytest.mark.parametrize("value", [float("nan"), float("inf"), -np.inf])
def test_check_real_rejects_non_finite(value):
    with pytest.raises(ValueError, match="x must be finite"):
        check_real("x", value)


@pytest.mark.parametrize("value", [True, "1.0", None, [1.0]])
def test_check_real_rejects_non_reals(value):
    with pytest.raises(ValueError, match="x must be a real number"):
        check_real("x", value)


def test_check_bool_and_choice():
    assert check_bool("flag", np.bool_(True)) is True
    with pytest.raises(ValueError, match="flag must be true or false; got 1"):
        check_bool("flag", 1)
    assert check_choice("engine", "grid", ("grid", "nuts")) == "grid"
    with pytest.raises(ValueError, match="engine must be one of 'grid', 'nuts'; got 'svi'"):
        check_choice("engine", "svi", ("grid", "nuts"))
    with pytest.raises(ValueError, match="got \\[1\\]"):
        check_choice("engine", [1], ("grid",))


@dataclass(frozen=True)
class _Settings:
    _parameter_constraints = {
        "n": Interval(Integral, 1, None, closed="left"),
        "rate": [Interval(Real, 0, 1, closed="right"), None],
        "engine": StrOptions({"grid", "nuts"}),
        "extra": "no_validation",
    }
    n: int = 1
    rate: float | None = 0.5
    engine: str = "grid"
    extra: object = None

    def __post_init__(self):
        validate_params(self)


def test_declared_constraints_from_dataclass_post_init():
    _Settings()
    _Settings(n=np.int32(5), rate=None, engine="nuts", extra=object())
    with pytest.raises(ValueError, match=r"^_Settings: n must be an int in the range \[1, inf\)"):
        _Settings(n=0)
    with pytest.raises(ValueError, match="n must be"):
        _Settings(n=True)
    with pytest.raises(ValueError, match=r"rate must be a float in the range \(0.0, 1.0\] or None"):
        _Settings(rate=float("nan"))
    with pytest.raises(ValueError, match="engine must be a str among"):
        _Settings(engine="svi")


def test_validate_params_on_a_mapping_skips_missing_names():
    constraints = {"k": Interval(Integral, 2, None, closed="left"), "absent": int}
    validate_params({"k": 3}, constraints)
    with pytest.raises(ValueError, match=r"^cfg: k must be"):
        validate_params({"k": 1}, constraints, caller="cfg")
    with pytest.raises(ValueError, match=r"^k must be"):
        validate_params({"k": 1}, constraints)


def test_messages_are_one_line_and_short():
    with pytest.raises(ValueError) as info:
        check_choice("x", "a\nb" * 100, ("c",))
    message = str(info.value)
    assert "\n" not in message and len(message) < 120


def test_validate_params_without_constraints_is_an_error():
    with pytest.raises(ValueError, match="needs constraints"):
        validate_params(object())


def test_as_float_array_converts_and_refuses_in_one_line():
    import numpy as np
    import torch

    from goalbayes._validation import as_float_array

    arr = as_float_array(torch.ones(3, 2, dtype=torch.float32), "x", min_ndim=2)
    assert arr.dtype == np.float64 and arr.shape == (3, 2)
    for bad, match in [
        ("abc", "x must be a numeric array"),
        (np.zeros(3), "at least 2 dimension"),
        ([[0.0, np.nan]], "NaN or inf"),
    ]:
        with pytest.raises(ValueError, match=match):
            as_float_array(bad, "x", min_ndim=2)
    with pytest.raises(ValueError, match=r"shape \(\.\.\., N, D\) with rank >= 2"):
        as_float_array(np.zeros(3), "x", min_ndim=2, shape="(..., N, D)")
