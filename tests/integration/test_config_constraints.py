"""Every declared constraint of every experiment's config refuses a value just outside it,
with one line that names the field and says what would work."""

from __future__ import annotations

import math
from numbers import Integral

import pytest

import goalbayes.experiments as experiments
from goalbayes._validation import _Each, _LazyInterval, _OneOf, _SubsetOf
from goalbayes.workflow import ConfigError


def outside(constraint):
    """A value just outside ``constraint`` (None when none is derived)."""
    if isinstance(constraint, list):
        return outside(constraint[0])
    if isinstance(constraint, _LazyInterval):
        kind, left, right, closed = constraint._args
        one = 1 if kind is Integral else 1.0
        if left is not None:  # below a closed bound, or on an open one
            edge = left if kind is Integral else float(left)
            return edge - one if closed in ("both", "left") else edge
        if right is not None:
            return right + one
        return math.nan
    if isinstance(constraint, _OneOf):
        return "not-a-choice" if all(isinstance(v, str) for v in constraint.values) else None
    if isinstance(constraint, _SubsetOf):
        return ("not-a-choice",)
    if isinstance(constraint, _Each):
        inner = outside(constraint.constraint)
        return None if inner is None else (inner,)
    return None


@pytest.mark.parametrize("name", sorted(experiments.EXPERIMENTS))
def test_each_declared_constraint_refuses_a_value_outside_it(name):
    config = experiments.load(name).Config
    checked = 0
    for key, constraint in config.constraints().items():
        bad = outside(constraint)
        if bad is None:  # e.g. a list of any floats: nothing lies outside
            continue
        with pytest.raises(ConfigError) as info:
            config(**{key: bad})
        text = str(info.value)
        assert "\n" not in text and text.startswith(f"{key} must be "), (key, text)
        checked += 1
    assert checked >= 2  # seed and at least one field of the experiment's own
