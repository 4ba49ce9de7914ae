"""Observation features and delay embedding."""

from __future__ import annotations

import math

import numpy as np
import pytest
import torch
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from goalbayes.features import (
    acceleration,
    delay_embed,
    finite_difference,
    jerk,
    mechanical_energy,
    spectral_peaks,
    velocity,
)
from goalbayes.sim import EnergyController, Pendulum, simulate

series = st.tuples(st.integers(1, 40), st.integers(1, 4)).flatmap(
    lambda s: st.tuples(
        arrays(np.float64, s, elements=st.floats(-1e6, 1e6, allow_nan=False)),
        st.integers(1, s[0]),
    )
)


@settings(max_examples=60, deadline=None)
@given(series)
def test_delay_embedding_properties(data):
    x, k = data
    t, d = x.shape
    emb = delay_embed(x, k)
    assert emb.shape == (t - k + 1, d * k)
    for row in (0, t - k):
        for lag in range(k):
            np.testing.assert_array_equal(emb[row, lag * d : (lag + 1) * d], x[row + lag])
    # lags = 1 is the identity; rows are overlapping windows (row i+1 shifts row i by D)
    np.testing.assert_array_equal(delay_embed(x, 1), x)
    if t - k >= 1:
        np.testing.assert_array_equal(emb[1:, : d * (k - 1)], emb[:-1, d:])


@settings(max_examples=20, deadline=None)
@given(st.integers(2, 5), st.integers(5, 30), st.integers(1, 5))
def test_delay_embedding_batches(b, t, k):
    x = np.random.default_rng(0).normal(size=(b, t, 2))
    emb = delay_embed(x, k)
    assert emb.shape == (b, t - k + 1, 2 * k)
    for i in range(b):
        np.testing.assert_array_equal(emb[i], delay_embed(x[i], k))


def test_delay_embedding_paper_layout():
    # (x_t, y_t, x_{t+1}, y_{t+1}, ...) for a 2-D position series
    x = np.arange(10.0).reshape(5, 2)
    np.testing.assert_array_equal(delay_embed(x, 2)[0], [0, 1, 2, 3])
    assert delay_embed(torch.zeros(5000, 2), 20).shape == (4981, 40)


@pytest.mark.parametrize(
    ("args", "msg"),
    [
        ((np.zeros(5), 2), "dimension"),
        ((np.zeros((5, 2)), 0), "lags"),
        ((np.zeros((5, 2)), 6), "lags"),
        ((np.full((5, 2), np.nan), 2), "NaN"),
    ],
)
def test_delay_embedding_bad_input(args, msg):
    with pytest.raises(ValueError, match=msg):
        delay_embed(*args)


def test_finite_differences_of_polynomials():
    # exact for polynomials: d/dt t^3 forward differences with dt = 0.1
    dt = 0.1
    t = np.arange(50) * dt
    x = t**3
    np.testing.assert_allclose(jerk(x, dt), 6.0, rtol=1e-8)
    np.testing.assert_allclose(acceleration(x, dt), 6 * t[:-2] + 6 * dt, rtol=1e-8, atol=1e-9)
    np.testing.assert_allclose(velocity(2 * t, dt), 2.0)
    assert finite_difference(np.zeros((3, 7)), 2).shape == (3, 5)
    with pytest.raises(ValueError, match="order"):
        finite_difference(np.zeros(3), 3)


def test_spectral_peaks_find_a_sinusoid():
    dt = 0.01
    t = np.arange(2000) * dt
    x = np.sin(2 * math.pi * 0.6 * t) + 0.3 * np.sin(2 * math.pi * 2.0 * t)
    peaks = spectral_peaks(x, dt, window=5.0, num_peaks=2, step=50)
    assert peaks.shape == ((2000 - 500) // 50 + 1, 2)
    np.testing.assert_allclose(peaks[:, 0], 0.6)  # 5-s window: 0.2 Hz resolution
    np.testing.assert_allclose(peaks[:, 1], 2.0)


def test_energy_matches_trajectory():
    tr = simulate(Pendulum(mass=2.0, length=1.5), EnergyController(0.0), duration=2.0)
    e = mechanical_energy(tr.theta, tr.omega, mass=2.0, length=1.5)
    np.testing.assert_allclose(e, tr.energy().numpy())
    with pytest.raises(ValueError, match="same shape"):
        mechanical_energy(np.zeros(3), np.zeros(4))
