"""The pieces of benchmarks/open_questions.py that decide what a number means.

The branch masks split a swing into approach / leave / contact samples and the fall test
compares bins; both are checked on hand-made inputs (no simulation, < 0.1 s).
"""

from __future__ import annotations

import math

import numpy as np

from benchmarks.open_questions import _band, branches, mean_ci, parse_seeds


def test_parse_seeds():
    assert parse_seeds("11000-11003") == [11000, 11001, 11002, 11003]
    assert parse_seeds("1,3-4") == [1, 3, 4]


def test_branches_by_hand():
    tm = math.pi / 8
    # approaching the bound from the positive side (theta decreasing), the stop, leaving,
    # and the same on the negative side (theta increasing towards -tm)
    theta = np.array([1.0, 0.5, tm, 0.5, -1.0, -0.5, -tm, -0.5])
    omega = np.array([-2.0, -1.0, 0.0, 1.0, 2.0, 1.0, 0.0, -1.0])
    m = branches(theta, omega, tm)
    np.testing.assert_array_equal(m["approach"], [1, 1, 0, 0, 1, 1, 0, 0])
    np.testing.assert_array_equal(m["leave"], [0, 0, 0, 1, 0, 0, 0, 1])
    np.testing.assert_array_equal(m["contact"], [0, 0, 1, 0, 0, 0, 1, 0])
    np.testing.assert_allclose(m["phi"][[0, 2, 4]], [1.0 - tm, 0.0, 1.0 - tm], atol=1e-12)
    # a full turn later the wrapped angle gives the same masks
    m2 = branches(theta + 2 * math.pi, omega, tm)
    np.testing.assert_array_equal(m2["approach"], m["approach"])


def test_band_weights_bins_by_points():
    rows = [
        {"lo": 0.0, "hi": 0.02, "n": 1, "dim": 1.0},
        {"lo": 0.02, "hi": 0.05, "n": 3, "dim": 2.0},
        {"lo": 0.05, "hi": 0.1, "n": 0, "dim": None},
    ]
    assert _band(rows, 0.0, 0.05) == 1.75
    assert _band(rows, 0.05, 0.1) is None


def test_mean_ci_by_hand():
    m, sd, lo, hi = mean_ci([1.0, 2.0, 3.0])
    assert (m, sd) == (2.0, 1.0)
    # t(0.975, 2) = 4.303; half width 4.303 / sqrt(3)
    assert abs((hi - lo) / 2 - 4.302653 / math.sqrt(3)) < 1e-5
