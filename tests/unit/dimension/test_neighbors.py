"""Tests of goalbayes.dimension.neighbors: exact K-NN distances against brute force."""

from __future__ import annotations

import numpy as np
import pytest
import torch
from hypothesis import given, settings
from hypothesis import strategies as st

from goalbayes.dimension import knn_distances


def brute_force(points, reference=None, k=1, theiler=0):
    """Reference implementation: full distance matrix, masked, sorted."""
    ref = points if reference is None else reference
    dist = np.sqrt(((points[:, None, :] - ref[None, :, :]) ** 2).sum(-1))
    if reference is None:
        i = np.arange(points.shape[0])
        dist[np.abs(i[:, None] - i[None, :]) <= theiler] = np.inf
    return np.sort(dist, axis=1)[:, :k]


@settings(max_examples=60, deadline=None)
@given(
    n=st.integers(12, 40),
    dim=st.integers(1, 4),
    k=st.integers(1, 5),
    theiler=st.integers(0, 3),
    seed=st.integers(0, 2**31 - 1),
)
def test_self_reference_matches_brute_force(n, dim, k, theiler, seed):
    # Exact agreement (1e-12) with brute force on random point sets (hypothesis seeds).
    x = np.random.default_rng(seed).normal(size=(n, dim))
    got = knn_distances(x, k=k, theiler=theiler)
    np.testing.assert_allclose(got, brute_force(x, k=k, theiler=theiler), rtol=0, atol=1e-12)


@settings(max_examples=40, deadline=None)
@given(
    n=st.integers(1, 30),
    m=st.integers(5, 40),
    dim=st.integers(1, 4),
    k=st.integers(1, 5),
    seed=st.integers(0, 2**31 - 1),
)
def test_explicit_reference_matches_brute_force(n, m, dim, k, seed):
    rng = np.random.default_rng(seed)
    x, ref = rng.normal(size=(n, dim)), rng.normal(size=(m, dim))
    got = knn_distances(x, ref, k=k)
    np.testing.assert_allclose(got, brute_force(x, ref, k=k), rtol=0, atol=1e-12)


def test_batched_equals_loop():
    rng = np.random.default_rng(0)
    x = rng.normal(size=(2, 3, 30, 3))
    per_batch_ref = rng.normal(size=(2, 3, 25, 3))
    shared_ref = rng.normal(size=(25, 3))
    self_d = knn_distances(x, k=4, theiler=1)
    per_d = knn_distances(x, per_batch_ref, k=4)
    shared_d = knn_distances(x, shared_ref, k=4)
    assert self_d.shape == per_d.shape == shared_d.shape == (2, 3, 30, 4)
    for i in range(2):
        for j in range(3):
            np.testing.assert_array_equal(self_d[i, j], knn_distances(x[i, j], k=4, theiler=1))
            np.testing.assert_array_equal(
                per_d[i, j], knn_distances(x[i, j], per_batch_ref[i, j], k=4)
            )
            np.testing.assert_array_equal(shared_d[i, j], knn_distances(x[i, j], shared_ref, k=4))


def test_indices_point_at_the_neighbours():
    rng = np.random.default_rng(1)
    x = rng.normal(size=(50, 2))
    dist, idx = knn_distances(x, k=3, return_indices=True)
    assert idx.dtype == np.int64 and idx.shape == (50, 3)
    assert not (idx == np.arange(50)[:, None]).any()  # self excluded
    np.testing.assert_allclose(np.linalg.norm(x[idx] - x[:, None, :], axis=-1), dist, atol=1e-12)


def test_zero_distances_from_repeats_are_kept_or_floored():
    # A clamped pendulum repeats its state exactly: duplicates are neighbours at distance 0
    # (self is excluded by index, not by distance); min_distance floors them.
    x = np.array([[0.0, 0.0], [0.0, 0.0], [0.0, 0.0], [1.0, 0.0], [3.0, 0.0]])
    d = knn_distances(x, k=2)
    np.testing.assert_array_equal(d[:3], np.zeros((3, 2)))
    np.testing.assert_array_equal(d[3], [1.0, 1.0])
    floored = knn_distances(x, k=2, min_distance=1e-6)
    np.testing.assert_array_equal(floored[:3], np.full((3, 2), 1e-6))
    np.testing.assert_array_equal(floored[3:], d[3:])


def test_many_duplicates_still_k_neighbours():
    # More exact copies than k + 1: the tree may not return the point itself; still k.
    x = np.zeros((20, 3))
    x[10:] = 1.0
    d = knn_distances(x, k=4)
    np.testing.assert_array_equal(d, np.zeros((20, 4)))


def test_theiler_window_excludes_temporal_neighbours():
    # Points on a line in time order: with window w the nearest allowed is w + 1 away.
    x = np.arange(40, dtype=float)[:, None]
    for w in (0, 1, 3):
        d = knn_distances(x, k=2, theiler=w)
        np.testing.assert_array_equal(d[20], [w + 1.0, w + 1.0])
        assert d[0, 0] == w + 1.0


def test_float64_from_any_input():
    x32 = np.random.default_rng(2).normal(size=(30, 2)).astype(np.float32)
    for x in (x32, x32.astype(np.int64), torch.from_numpy(x32), x32.tolist()):
        d = knn_distances(x, k=3)
        assert d.dtype == np.float64 and d.shape == (30, 3)


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"points": np.array([[0.0, np.nan]] * 5)}, "NaN or inf"),
        ({"points": np.array([[0.0, np.inf]] * 5)}, "NaN or inf"),
        ({"points": np.zeros(5)}, "rank >= 2"),
        ({"points": np.zeros((5, 2)), "k": 5}, "too few"),
        ({"points": np.zeros((9, 2)), "k": 5, "theiler": 2}, "too few"),
        ({"points": np.zeros((5, 2)), "reference": np.zeros((3, 2)), "k": 4}, "fewer than"),
        ({"points": np.zeros((5, 2)), "reference": np.zeros((8, 3))}, "dimension 3"),
        ({"points": np.zeros((2, 5, 2)), "reference": np.zeros((3, 8, 2))}, "batch shape"),
        ({"points": np.zeros((5, 2)), "reference": np.zeros((8, 2)), "theiler": 1}, "theiler"),
        ({"points": np.zeros((5, 2)), "k": 0}, "k must"),
        ({"points": np.zeros((5, 2)), "k": 2.0}, "k must"),
        ({"points": np.zeros((5, 2)), "theiler": -1}, "theiler must"),
        ({"points": np.zeros((5, 2)), "min_distance": -1.0}, "min_distance"),
        ({"points": np.zeros((0, 2))}, "no points"),
        ({"points": "abc"}, "numeric"),
    ],
)
def test_bad_input_raises(kwargs, message):
    kwargs = {"k": 2, **kwargs}
    with pytest.raises(ValueError, match=message):
        knn_distances(**kwargs)


def test_default_workers_follow_omp_num_threads(monkeypatch):
    # A worker process limited to one thread (goalbayes.workflow.executors.limit_threads sets
    # OMP_NUM_THREADS=1) must not start a KD-tree thread per core; results are the same.
    from goalbayes.dimension import default_workers

    pts = np.random.default_rng(0).normal(size=(300, 3))
    monkeypatch.delenv("OMP_NUM_THREADS", raising=False)
    assert default_workers() == -1
    all_cores = knn_distances(pts, k=5)
    monkeypatch.setenv("OMP_NUM_THREADS", "1")
    assert default_workers() == 1
    np.testing.assert_array_equal(knn_distances(pts, k=5), all_cores)
    monkeypatch.setenv("OMP_NUM_THREADS", "junk")
    assert default_workers() == -1
