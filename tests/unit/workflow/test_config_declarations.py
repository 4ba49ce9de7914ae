"""Experiment configs declare their smoke variant (``SMOKE``) and their fields' constraints
(``_parameter_constraints``) as class attributes, merged over the bases."""

from __future__ import annotations

import dataclasses
import math
from numbers import Integral, Real

import pytest

from goalbayes._validation import each, interval, one_of, subset_of
from goalbayes.workflow.config import KEEP, ConfigError, DemonstrationConfig, ExperimentConfig


@dataclasses.dataclass(frozen=True)
class Base(ExperimentConfig):
    _parameter_constraints = {
        "n": interval(Integral, 1, None, closed="left"),
        "rate": interval(Real, 0, 1, closed="right"),
    }
    SMOKE = {"n": 2, "rate": 0.5}

    n: int = 10
    rate: float = 1.0


@dataclasses.dataclass(frozen=True)
class Child(Base):
    _parameter_constraints = {
        "n": interval(Integral, 3, None, closed="left"),  # replaces the base's
        "kinds": subset_of("a", "b"),
        "widths": each(interval(Real, 0, None, closed="neither"), allow_empty=True),
        "mode": one_of("fast", "slow"),
    }
    SMOKE = {"n": 3, "rate": KEEP, "kinds": ("a",)}

    n: int = 4
    kinds: tuple[str, ...] = ("a", "b")
    widths: tuple[float, ...] = (1.0,)
    mode: str = "fast"


def test_smoke_merges_the_bases_and_keep_cancels_an_entry():
    assert Base().smoke() == Base(n=2, rate=0.5)
    assert Child(rate=0.7).smoke() == Child(n=3, rate=0.7, kinds=("a",))
    plain = DemonstrationConfig()
    assert plain.smoke() is plain  # nothing declared: the config itself


@pytest.mark.parametrize(
    "change, message",
    [
        ({"n": 2}, "n must be an int in the range [3, inf); got 2"),
        ({"n": True}, "n must be of type int"),
        ({"rate": 0.0}, "rate must be a float in the range (0.0, 1.0]; got 0.0"),
        ({"rate": math.nan}, "rate must be a float in the range (0.0, 1.0]; got nan"),
        ({"kinds": ()}, "kinds must be a non-empty list of values among 'a', 'b'; got ()"),
        ({"kinds": ("c",)}, "kinds must be a non-empty list of values among 'a', 'b'"),
        ({"widths": (1.0, -1.0)}, "widths must be a list, each a float in the range (0.0, inf)"),
        ({"mode": "medium"}, "mode must be one of 'fast', 'slow'; got 'medium'"),
        ({"seed": -1}, "seed must be an int in the range [0, 9223372036854775807]; got -1"),
    ],
)
def test_declared_constraints_give_one_line_errors_that_say_what_works(change, message):
    with pytest.raises(ConfigError) as info:
        Child(**change)
    text = str(info.value)
    assert text.startswith(message) and "\n" not in text
    assert Child(widths=()).widths == ()  # allow_empty


def test_constraints_merge_over_the_bases():
    merged = Child.constraints()
    assert set(merged) == {"seed", "n", "rate", "kinds", "widths", "mode"}
    assert "[3, inf)" in str(merged["n"])


def test_cross_field_checks_stay_in_validate():
    with pytest.raises(ConfigError, match=r"duration must exceed transient \(10.0 s\)"):
        DemonstrationConfig(duration=10.0)
    with pytest.raises(ConfigError, match="backend must be one of 'eager', 'compiled', 'numba'"):
        DemonstrationConfig(backend="gpu")
