"""K-nearest-neighbour distances of point sets against reference sets (docs/science.md §4.1).

The pointwise-dimension estimator (:mod:`goalbayes.dimension.mixture`) needs, for every point
``x`` of a trajectory, the sorted distances ``r_1 <= ... <= r_K`` from ``x`` to its K nearest
neighbours in a *reference set*: the trajectory itself (completion, paper 4.2) or a training
trajectory (recognition, paper 3.2). This module computes them with scipy's
:class:`~scipy.spatial.cKDTree` in its default layout (about 8 ms for 10-NN on a 5000 x 40
delay embedding; the attractors are low-dimensional, so a KD-tree beats brute force and
scikit-learn here, and no other leaf size or split rule was faster: notes/runs_report.md,
"Fig. 10 in under 30 s"). The layout is part of the result: another tree gives the same
distances bit for bit but may order neighbours at exactly tied distances differently, and
the tests pin the indices, ties included, to those of this tree.

Conventions:

* Distances are Euclidean, float64, sorted ascending along the last axis.
* *Self-reference* (``reference=None``): the points are their own reference set and each
  point is excluded from its own neighbours, by *index*, not by distance, so an exact
  duplicate of a point still counts as a neighbour (at distance 0).
* *Theiler window* ``w`` (self-reference only, default 0): neighbours ``j`` with
  ``|i - j| <= w`` are excluded (``w = 0`` is plain self-exclusion). The row index is
  taken as the time index, so pass points in time order. Temporally adjacent samples
  of a smooth trajectory lie on a line, which biases a dimension estimate towards 1;
  the window removes them. The search asks the tree for ``k + 2 w + 1`` candidates
  and keeps the first ``k`` outside the window, which is exact because at most
  ``2 w + 1`` candidates can be inside it.
* *Zero distances*: exact repeats happen (a clamped pendulum sits on the barrier with
  velocity 0, and its 2-D positions then repeat exactly; integer data repeat too). By
  default they are returned as 0. ``exclude_zero=True`` drops neighbours at distance
  exactly 0, so the ``k`` distances are to the nearest points at *other* locations
  (rows short of such neighbours are re-queried with more candidates); ``min_distance``
  raises every returned distance to at least that floor (``np.maximum``). The
  estimator in :mod:`goalbayes.dimension.mixture` chooses between the two; see its module
  docstring.
* *Batches*: ``points`` may have any leading batch shape ``(..., N, D)``; each batch
  element (one trajectory) gets its own tree. ``reference`` is either ``None``, one
  ``(M, D)`` set shared by the whole batch, or ``(..., M, D)`` with the same batch shape
  as ``points``.
"""

from __future__ import annotations

import os
from typing import Any

import numpy as np
from scipy.spatial import cKDTree

from goalbayes._validation import as_float_array, check_int, check_real

__all__ = ["as_points", "default_workers", "knn_distances", "usable_threads"]


def as_points(x: Any, name: str = "points", *, min_ndim: int = 2) -> np.ndarray:
    """Validate a point array and return it as float64.

    Args:
        x: Array-like (numpy, torch, nested lists) of shape ``(..., N, D)``.
        name: Name used in error messages.
        min_ndim: Minimal rank (2: one set of N points in D dimensions; 1: a series).

    Returns:
        ``(..., N, D)`` float64 numpy array (a view when no conversion is needed).

    Raises:
        ValueError: if ``x`` is not numeric, has rank < ``min_ndim``, has no points or no
            coordinates, or contains NaN or inf.
    """
    arr = as_float_array(x, name, min_ndim=min_ndim, shape="(..., N, D)")
    if arr.shape[-1] == 0 or (arr.ndim >= 2 and arr.shape[-2] == 0):
        raise ValueError(f"{name} has no points or no coordinates: shape {arr.shape}")
    return arr


def _keep_first(
    dist: np.ndarray,
    idx: np.ndarray,
    excluded: np.ndarray,
    k: int,
    out_d: np.ndarray,
    out_i: np.ndarray,
) -> None:
    """Write the first ``k`` kept (not excluded) candidates of each row into the outputs.

    ``dist``, ``idx`` and the mask ``excluded`` are ``(R, kq)``, every row keeping at least
    ``k`` columns; ``out_d``, ``out_i`` are ``(R, k)``. Rows whose excluded columns are
    exactly the leading ``kq - k`` (the query point itself first, the usual case) are a
    slice; the others a stable sort of the mask, which puts the kept columns first, still
    in ascending distance order. Both select the same columns.
    """
    lead = excluded.shape[1] - k
    out_d[...] = dist[:, lead:]
    out_i[...] = idx[:, lead:]
    simple = ~excluded[:, lead:].any(axis=1)
    if lead:
        simple &= excluded[:, :lead].all(axis=1)
    other = np.flatnonzero(~simple)
    if other.size:
        cols = np.argsort(excluded[other], axis=1, kind="stable")[:, :k]
        out_d[other] = np.take_along_axis(dist[other], cols, axis=1)
        out_i[other] = np.take_along_axis(idx[other], cols, axis=1)


def _query_one(
    points: np.ndarray,
    tree: cKDTree | None,
    k: int,
    theiler: int,
    exclude_zero: bool,
    workers: int,
) -> tuple[np.ndarray, np.ndarray]:
    """K-NN of one ``(N, D)`` point set in ``tree`` (``None``: self-reference).

    Candidates inside the Theiler window (self-reference) and, with ``exclude_zero``, at
    distance exactly 0 are dropped; rows left with fewer than ``k`` candidates are asked
    again with twice as many. The first query asks for every row (no copy of the points);
    with nothing to exclude (an explicit reference without ``exclude_zero``) its ``k``
    candidates are the answer, and when every row's only excluded candidate is its first
    (the point itself, or nothing with an explicit reference; no window, no repeat) the
    answer is a slice. Every path selects the candidates the stable sort of the mask would.

    Returns ``(N, k)`` distances and indices.
    """
    self_ref = tree is None
    if tree is None:
        tree = cKDTree(points)
    n, n_ref = points.shape[0], tree.n
    kq = min(k + 2 * theiler + 1 if self_ref else k, n_ref)
    dist, idx = tree.query(points, k=kq, workers=workers)
    dist, idx = dist.reshape(n, kq), idx.reshape(n, kq)
    if not (self_ref or exclude_zero):
        return dist, idx
    if theiler == 0 and kq == k + int(self_ref):
        # The usual case, checked without a mask: every row's first candidate is the point
        # itself (self-reference; indices are unique in a row, so it is nowhere else) and
        # no kept candidate is at distance 0 (distances ascend: the first kept suffices).
        first = int(self_ref)
        if (not self_ref or bool((idx[:, 0] == np.arange(n)).all())) and (
            not exclude_zero or bool((dist[:, first] > 0).all())
        ):
            return dist[:, first:], idx[:, first:]
    out_d = np.empty((n, k), dtype=np.float64)
    out_i = np.empty((n, k), dtype=np.int64)
    rows = np.arange(n)
    while True:
        excluded = dist == 0 if exclude_zero else np.zeros(dist.shape, dtype=bool)
        if self_ref:
            excluded |= np.abs(idx - rows[:, None]) <= theiler
        done = kq - np.count_nonzero(excluded, axis=1) >= k
        if rows.size == n and done.all():  # the usual case: every row on the first pass
            _keep_first(dist, idx, excluded, k, out_d, out_i)
            return out_d, out_i
        part_d, part_i = np.empty((int(done.sum()), k)), np.empty((int(done.sum()), k), np.int64)
        _keep_first(dist[done], idx[done], excluded[done], k, part_d, part_i)
        out_d[rows[done]], out_i[rows[done]] = part_d, part_i
        rows = rows[~done]
        if not rows.size:
            return out_d, out_i
        if kq >= n_ref:
            raise ValueError(
                f"{rows.size} point(s) have fewer than k={k} neighbours at a positive "
                "distance (too many exact duplicates)"
            )
        kq = min(2 * kq, n_ref)
        dist, idx = tree.query(points[rows], k=kq, workers=workers)
        dist, idx = dist.reshape(rows.size, kq), idx.reshape(rows.size, kq)


def default_workers() -> int:
    """KD-tree query threads: ``OMP_NUM_THREADS`` when set to a positive integer, else -1."""
    value = os.environ.get("OMP_NUM_THREADS", "")
    return int(value) if value.isdigit() and int(value) > 0 else -1


def usable_threads(threads: int | None, tasks: int) -> int:
    """Threads for ``tasks`` independent searches: ``threads`` (``None``:
    :func:`default_workers`, -1: the cores this process may run on), at most ``tasks``."""
    n = default_workers() if threads is None else int(threads)
    if n < 1:
        n = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()
    return max(1, min(int(n or 1), int(tasks)))


def knn_distances(
    points: Any,
    reference: Any = None,
    k: int = 10,
    *,
    theiler: int = 0,
    exclude_zero: bool = False,
    min_distance: float = 0.0,
    workers: int | None = None,
    return_indices: bool = False,
) -> np.ndarray | tuple[np.ndarray, np.ndarray]:
    """Sorted distances from each point to its ``k`` nearest neighbours in a reference set.

    Args:
        points: ``(..., N, D)`` query points (time on the second-to-last axis).
        reference: ``None`` for self-reference (each point set is searched within itself,
            the point itself excluded); an ``(M, D)`` set shared by every batch element;
            or ``(..., M, D)`` with the batch shape of ``points``.
        k: Number of neighbours, ``>= 1``.
        theiler: Theiler window ``w >= 0``: with self-reference, neighbours with
            ``|i - j| <= w`` are excluded. Must be 0 with an explicit reference.
        exclude_zero: Also exclude neighbours at distance exactly 0 (exact repeats of the
            point), so that the ``k`` distances are to points at other locations.
        min_distance: Floor applied to every returned distance (``>= 0``; 0 keeps exact
            zeros from repeated points).
        workers: Threads for the tree query (scipy convention, -1 = all cores). ``None``
            (default) honours ``OMP_NUM_THREADS`` when it is set (so a process-pool worker
            limited to one thread does not oversubscribe the cores) and is -1 otherwise.
        return_indices: Also return the neighbours' row indices in the reference set.

    Returns:
        ``(..., N, k)`` float64 distances, ascending along the last axis; with
        ``return_indices`` also the ``(..., N, k)`` int64 indices.

    Raises:
        ValueError: for NaN/inf, rank < 2, a reference of another dimension ``D`` or batch
            shape, too few reference points (``N - 1 - 2 w < k`` with self-reference,
            ``M < k`` otherwise; with ``exclude_zero``, too few at a positive distance),
            a Theiler window with an explicit reference, or an invalid ``k``,
            ``theiler`` or ``min_distance``.
    """
    pts = as_points(points, "points")
    k = check_int("k", k, min=1)
    theiler = check_int("theiler", theiler, min=0)
    workers = default_workers() if workers is None else int(workers)
    min_distance = check_real("min_distance", min_distance, min=0.0)
    batch = pts.shape[:-2]
    n, dim = pts.shape[-2:]

    ref: np.ndarray | None = None
    shared = False
    if reference is not None:
        if theiler:
            raise ValueError(
                "theiler > 0 needs self-reference (reference=None): the time indices of an "
                "explicit reference set are unrelated to those of the points"
            )
        ref = as_points(reference, "reference")
        if ref.shape[-1] != dim:
            raise ValueError(
                f"reference has dimension {ref.shape[-1]} but points have dimension {dim}"
            )
        shared = ref.ndim == 2
        if not shared and ref.shape[:-2] != batch:
            raise ValueError(
                f"reference batch shape {ref.shape[:-2]} does not match the points' batch "
                f"shape {batch}; pass one (M, D) reference or one per batch element"
            )
        if ref.shape[-2] < k:
            raise ValueError(
                f"the reference set has {ref.shape[-2]} points, fewer than k={k} neighbours"
            )
    elif n - 1 - 2 * theiler < k:
        raise ValueError(
            f"{n} points are too few for k={k} neighbours with self-exclusion and Theiler "
            f"window {theiler}: need at least k + 2*theiler + 1 = {k + 2 * theiler + 1}"
        )

    flat_pts = pts.reshape(-1, n, dim)
    shared_tree = cKDTree(ref) if shared else None
    if ref is not None and not shared:
        flat_ref = ref.reshape(-1, ref.shape[-2], dim)
    dist = np.empty((flat_pts.shape[0], n, k), dtype=np.float64)
    idx = np.empty((flat_pts.shape[0], n, k), dtype=np.int64)
    for b in range(flat_pts.shape[0]):
        if ref is None:
            tree = None
        else:
            tree = shared_tree if shared else cKDTree(flat_ref[b])
        dist[b], idx[b] = _query_one(flat_pts[b], tree, k, theiler, bool(exclude_zero), workers)
    if min_distance > 0:
        np.maximum(dist, min_distance, out=dist)
    dist = dist.reshape(*batch, n, k)
    if return_indices:
        return dist, idx.reshape(*batch, n, k)
    return dist
