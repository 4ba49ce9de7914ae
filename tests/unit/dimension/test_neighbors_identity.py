"""The neighbour search returns what it returned before it was sped up, bit for bit.

The reference is the search as it was at commit 6febd03 (:func:`old_search`): one
``cKDTree`` query with ``k + 2 w + 1`` candidates, the excluded ones (Theiler window,
exact repeats) dropped by a stable sort of every row, short rows asked again. The
current code builds the same tree and asks the same queries, so distances *and* indices
must be identical, including the order of neighbours at exactly tied distances
(notes/runs_report.md, "Fig. 10 in under 30 s").
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial import cKDTree

from goalbayes.dimension import knn_distances
from goalbayes.features import delay_embed


def old_search(points, reference=None, k=1, theiler=0, exclude_zero=False):
    """``(N, k)`` distances and indices of one point set, as computed at commit 6febd03."""
    self_ref = reference is None
    tree = cKDTree(points if self_ref else reference)
    n, n_ref = points.shape[0], tree.n
    out_d, out_i = np.empty((n, k)), np.empty((n, k), dtype=np.int64)
    rows = np.arange(n)
    kq = k + 2 * theiler + 1 if self_ref else k
    while rows.size:
        kq = min(kq, n_ref)
        dist, idx = tree.query(points[rows], k=kq)
        dist, idx = dist.reshape(rows.size, kq), idx.reshape(rows.size, kq)
        excluded = np.zeros(dist.shape, dtype=bool)
        if self_ref:
            excluded |= np.abs(idx - rows[:, None]) <= theiler
        if exclude_zero:
            excluded |= dist == 0
        done = (~excluded).sum(axis=1) >= k
        order = np.argsort(excluded[done], axis=1, kind="stable")[:, :k]
        out_d[rows[done]] = np.take_along_axis(dist[done], order, axis=1)
        out_i[rows[done]] = np.take_along_axis(idx[done], order, axis=1)
        rows = rows[~done]
        kq *= 2
    return out_d, out_i


def assert_same(points, reference=None, threads=(1, 2), **kw):
    """The current search equals :func:`old_search` bit for bit, on 1 and 2 threads."""
    want_d, want_i = old_search(points, reference, **kw)
    for workers in threads:
        got_d, got_i = knn_distances(points, reference, return_indices=True, workers=workers, **kw)
        np.testing.assert_array_equal(got_d, want_d)  # bit for bit (NaN-free)
        np.testing.assert_array_equal(got_i, want_i)


def fig10_candidates(smoke: bool, goal_indices=None):
    """Fig. 10's candidate actions (all, or of some goals), embedded as the likelihood does.

    Returns ``(config, [(N, 2 lags) arrays])``.
    """
    from goalbayes.experiments import fig10_completion
    from goalbayes.studies.completion import completion_cells

    config = fig10_completion.Config()
    config = config.smoke() if smoke else config
    out = []
    for _, cell in completion_cells(config, None):
        if goal_indices is None or cell.index in goal_indices:
            positions = cell.simulate().positions().numpy()
            out += [delay_embed(p, config.embedding_lags) for p in positions]
    return config, out


def test_fig10_smoke_candidates_have_the_same_neighbours():
    # Goals 0 and 0.9 of the Fig. 10 smoke grid on the three bodies (6 cells x 2
    # actions, 1491 x 20), K = 20, self-reference, repeats skipped: the mixture's search of
    # a candidate. Every smoke cell and full-size cells: the slow test below.
    config, candidates = fig10_candidates(smoke=True, goal_indices={0, 6})
    assert len(candidates) == 12
    for x in candidates:
        assert_same(x, k=config.n_neighbors, exclude_zero=True, threads=(1,))


@pytest.mark.slow
def test_fig10_candidates_have_the_same_neighbours():
    # All 42 smoke candidates, and the full-size candidates (4996 x 10, 20 per cell) of
    # goals 0, 0.25 (below the bound) and 0.5, 0.9 (above) on the three bodies: 240.
    for smoke, goals in ((True, None), (False, {0, 5, 10, 18})):
        config, candidates = fig10_candidates(smoke, goals)
        assert len(candidates) == (42 if smoke else 240)
        for x in candidates:
            assert_same(x, k=config.n_neighbors, exclude_zero=True)


@pytest.mark.parametrize("seed", range(6))
@pytest.mark.parametrize("exclude_zero", [False, True])
def test_random_points_with_ties_and_repeats(seed, exclude_zero):
    # Integer points on a 4 x 4 x 3 grid (seeds 0-5): many exactly tied distances and
    # repeated points, so tie order, the Theiler window and the re-query of short rows
    # (exclude_zero) are all exercised; the indices must match in order too.
    rng = np.random.default_rng(seed)
    x = rng.integers(0, 4, size=(120, 3)).astype(float)
    x[:, 2] = np.minimum(x[:, 2], 2)
    for theiler in (0, 2):
        for k in (1, 5, 12):
            assert_same(x, k=k, theiler=theiler, exclude_zero=exclude_zero)
    ref = rng.integers(0, 4, size=(60, 3)).astype(float)
    for k in (1, 7):
        assert_same(x, ref, k=k, exclude_zero=exclude_zero)
        assert_same(x, x, k=k, exclude_zero=exclude_zero)  # the points as a reference


def test_a_trajectory_that_rests_on_the_barrier():
    # A pendulum-like series that sits still for 30 samples: its embedded rows repeat
    # exactly (ties at 0 and at every positive distance to the resting state).
    t = np.linspace(0, 20, 400)
    angle = np.where((t > 5) & (t < 5.75), 0.4, np.sin(t))
    series = np.stack([np.sin(angle), np.cos(angle)], axis=1)
    x = delay_embed(series, 3)
    for exclude_zero in (False, True):
        for theiler in (0, 1):
            assert_same(x, k=10, theiler=theiler, exclude_zero=exclude_zero)


def test_batched_search_matches_the_old_per_element_search():
    # A (2, 3, 50, 2) batch with a shared and a per-element reference (seed 7).
    rng = np.random.default_rng(7)
    x = np.round(rng.normal(size=(2, 3, 50, 2)), 1)  # rounded: ties
    ref = np.round(rng.normal(size=(2, 3, 40, 2)), 1)
    d, i = knn_distances(x, k=6, theiler=1, exclude_zero=True, return_indices=True)
    dr, ir = knn_distances(x, ref, k=6, return_indices=True)
    for a in range(2):
        for b in range(3):
            want = old_search(x[a, b], k=6, theiler=1, exclude_zero=True)
            np.testing.assert_array_equal(d[a, b], want[0])
            np.testing.assert_array_equal(i[a, b], want[1])
            want = old_search(x[a, b], ref[a, b], k=6)
            np.testing.assert_array_equal(dr[a, b], want[0])
            np.testing.assert_array_equal(ir[a, b], want[1])
