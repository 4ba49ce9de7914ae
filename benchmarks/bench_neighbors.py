"""The K-NN search of the completion candidates: options, timed against the old code.

Workload: Fig. 10's candidate search. Each candidate is one simulated action (60 s, first
10 s dropped, noise 1, theta_min = pi/8) of a goal in {0, 0.3, 0.6} on one of the three
imitator bodies, delay-embedded with 5 lags (4996 x 10), and searched within itself for
its K = 20 neighbours, self excluded, exact repeats skipped (``exclude_zero``): exactly what
:meth:`goalbayes.dimension.WeibullGammaMixture.predict` asks of
:func:`goalbayes.dimension.knn_distances` for every candidate (docs/science.md §4.1).

Each option is timed on the same candidates in the same process, alternating with the
baseline (the search as it was at commit 6febd03: :func:`baseline_knn`), and reported as the
median over ``--repeats`` rounds of its time / the baseline's time, wall and CPU (the
machine is shared, so absolute times are noisy; ratios of adjacent runs much less so, and
CPU ratios least). Every option's distances and
indices are compared with the baseline's: ``same_distances`` (bit for bit) and
``same_indices``. Options:

* ``current``: :func:`knn_distances` (the same cKDTree and query, the exclusions selected by
  a slice instead of a sort of every row), one thread and ``workers=2``;
* ``leafsize32``, ``sliding_midpoint``: another cKDTree layout (same distance arithmetic;
  neighbours at exactly tied distances may come in another order);
* ``sklearn_kdtree``: scikit-learn's ``KDTree`` (leaf size 16);
* ``numpy_brute``: a chunked brute force (BLAS distance matrix, ``argpartition``, sort);
* ``numba_brute``: a compiled brute force (the differences squared and summed in order).

``python -m benchmarks neighbors [--repeats=5] [--per-goal=2]``; results in
``runs/bench/neighbors.json``. Numbers in ``notes/runs_report.md``.
"""

from __future__ import annotations

import argparse
import math
import time
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np
from scipy.spatial import cKDTree

from goalbayes.dimension import knn_distances
from goalbayes.features import delay_embed
from goalbayes.sim import EnergyController, Pendulum, simulate

K = 20
LAGS = 5
BODIES = {"same": (1.0, 1.0), "mass4": (4.0, 1.0), "length2": (1.0, 2.0)}


def candidates(per_goal: int, seed: int = 1000) -> list[np.ndarray]:
    """``3 bodies x 3 goals x per_goal`` embedded candidate actions, each ``(4996, 10)``."""
    out = []
    for mass, length in BODIES.values():
        body = Pendulum(theta_min=math.pi / 8, noise_std=1.0, mass=mass, length=length)
        for goal in (0.0, 0.3, 0.6):
            traj = simulate(
                body, EnergyController(goal), duration=60.0, dt=0.01, num_trials=per_goal, seed=seed
            ).drop(10.0)
            out += [delay_embed(p, LAGS) for p in traj.positions().numpy()]
    return out


def baseline_knn(points: np.ndarray, k: int, tree: Any = None) -> tuple[np.ndarray, np.ndarray]:
    """The self-reference search with ``exclude_zero`` as it was at commit 6febd03.

    Args:
        points: ``(N, D)`` points.
        k: Neighbours.
        tree: A prebuilt tree on ``points`` (default: scipy's ``cKDTree(points)``).

    Returns:
        ``(N, k)`` distances and indices.
    """
    tree = cKDTree(points) if tree is None else tree
    n = points.shape[0]
    out_d, out_i = np.empty((n, k)), np.empty((n, k), dtype=np.int64)
    rows, kq = np.arange(n), k + 1
    while rows.size:
        kq = min(kq, n)
        dist, idx = tree.query(points[rows], k=kq, workers=1)
        excluded = (idx == rows[:, None]) | (dist == 0)
        done = (~excluded).sum(axis=1) >= k
        order = np.argsort(excluded[done], axis=1, kind="stable")[:, :k]
        out_d[rows[done]] = np.take_along_axis(dist[done], order, axis=1)
        out_i[rows[done]] = np.take_along_axis(idx[done], order, axis=1)
        rows = rows[~done]
        kq *= 2
    return out_d, out_i


def _select(points: np.ndarray, dist: np.ndarray, idx: np.ndarray, k: int):
    """The first ``k`` candidates that are neither the point itself nor at distance 0."""
    excluded = (idx == np.arange(points.shape[0])[:, None]) | (dist == 0)
    order = np.argsort(excluded, axis=1, kind="stable")[:, :k]
    return np.take_along_axis(dist, order, axis=1), np.take_along_axis(idx, order, axis=1)


def sklearn_kdtree(points: np.ndarray, k: int):
    """scikit-learn's KDTree, ``k + 1`` candidates (no row here has a repeat)."""
    from sklearn.neighbors import KDTree

    dist, idx = KDTree(points, leaf_size=16).query(points, k=k + 1)
    return _select(points, dist, idx, k)


def numpy_brute(points: np.ndarray, k: int, chunk: int = 500):
    """Chunked brute force: ``|x|^2 + |y|^2 - 2 x.y`` (BLAS), ``argpartition``, then the
    exact distances of the candidates recomputed and sorted."""
    sq = np.einsum("ij,ij->i", points, points)
    out_d, out_i = [], []
    for s in range(0, points.shape[0], chunk):
        block = points[s : s + chunk]
        d2 = sq[s : s + chunk, None] + sq[None, :] - 2.0 * block @ points.T
        part = np.argpartition(d2, k + 1, axis=1)[:, : k + 2]
        exact = np.sqrt(((block[:, None, :] - points[part]) ** 2).sum(-1))
        order = np.argsort(exact, axis=1, kind="stable")
        out_d.append(np.take_along_axis(exact, order, axis=1))
        out_i.append(np.take_along_axis(part, order, axis=1))
    return _select(points, np.concatenate(out_d)[:, : k + 1], np.concatenate(out_i)[:, : k + 1], k)


def _numba_kernel() -> Callable:
    import numba

    @numba.njit(cache=False)
    def brute(points, kq):  # pragma: no cover - compiled
        n, dim = points.shape
        out_d = np.full((n, kq), np.inf)
        out_i = np.zeros((n, kq), dtype=np.int64)
        for i in range(n):
            for j in range(n):
                s = 0.0
                for c in range(dim):
                    t = points[i, c] - points[j, c]
                    s += t * t
                if s < out_d[i, kq - 1]:
                    m = kq - 1
                    while m > 0 and out_d[i, m - 1] > s:
                        out_d[i, m] = out_d[i, m - 1]
                        out_i[i, m] = out_i[i, m - 1]
                        m -= 1
                    out_d[i, m] = s
                    out_i[i, m] = j
        return np.sqrt(out_d), out_i

    return brute


def _time(fn: Callable[[], Any]) -> tuple[float, float, Any]:
    """Wall and CPU seconds (every thread of the process) of ``fn()``, and its result."""
    t0, c0 = time.perf_counter(), time.process_time()
    out = fn()
    return time.perf_counter() - t0, time.process_time() - c0, out


def main(argv: Sequence[str] | None = None) -> dict[str, Any]:
    """Time the options against the baseline; print and return the ratios.

    Args:
        argv: ``--repeats=N`` (rounds, default 5), ``--per-goal=N`` (actions per goal and
            body, default 2), ``--skip-brute`` (leave out the two brute forces).

    Returns:
        ``{"candidates": n, "shape": [N, D], "baseline_ms": median ms per candidate,
        "options": {name: {"ratio": median wall-time ratio, "ratios": [...], "cpu_ratio":
        median CPU-time ratio, "same_distances": bool, "same_indices": bool}}}``.
    """
    parser = argparse.ArgumentParser(prog="python -m benchmarks neighbors")
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--per-goal", type=int, default=2)
    parser.add_argument("--skip-brute", action="store_true")
    args = parser.parse_args(list(argv or []))
    xs = candidates(args.per_goal)
    brute_x = xs[:: max(1, len(xs) // 2)][:2]  # the brute forces: two candidates
    numba_brute = None if args.skip_brute else _numba_kernel()

    def each(fn: Callable[[np.ndarray], Any], data: list[np.ndarray]) -> Callable[[], list]:
        return lambda: [fn(x) for x in data]

    def numba_fn(x: np.ndarray):
        dist, idx = numba_brute(x, K + 1)
        return _select(x, dist, idx, K)

    options: dict[str, tuple[Callable[[np.ndarray], Any], list[np.ndarray]]] = {
        "current": (
            lambda x: knn_distances(x, k=K, exclude_zero=True, workers=1, return_indices=True),
            xs,
        ),
        "current_workers2": (
            lambda x: knn_distances(x, k=K, exclude_zero=True, workers=2, return_indices=True),
            xs,
        ),
        "leafsize32": (lambda x: baseline_knn(x, K, cKDTree(x, leafsize=32)), xs),
        "sliding_midpoint": (lambda x: baseline_knn(x, K, cKDTree(x, balanced_tree=False)), xs),
        "sklearn_kdtree": (lambda x: sklearn_kdtree(x, K), xs),
    }
    if numba_brute is not None:
        numba_brute(xs[0][:50], K + 1)  # compile outside the timings
        options["numpy_brute"] = (lambda x: numpy_brute(x, K), brute_x)
        options["numba_brute"] = (numba_fn, brute_x)
    reference = {id(x): baseline_knn(x, K) for x in xs}
    ratios: dict[str, list[float]] = {name: [] for name in options}
    cpu_ratios: dict[str, list[float]] = {name: [] for name in options}
    base_ms: list[float] = []
    same: dict[str, tuple[bool, bool]] = {}
    for _ in range(args.repeats):
        for name, (fn, data) in options.items():
            t_base, c_base, _ = _time(each(lambda x: baseline_knn(x, K), data))
            t_opt, c_opt, got = _time(each(fn, data))
            ratios[name].append(t_opt / t_base)
            cpu_ratios[name].append(c_opt / c_base)
            if name == "current":
                base_ms.append(t_base / len(data) * 1e3)
            if name not in same:
                pairs = [(reference[id(x)], g) for x, g in zip(data, got, strict=True)]
                same[name] = (
                    all(np.array_equal(r[0], g[0]) for r, g in pairs),
                    all(np.array_equal(r[1], g[1]) for r, g in pairs),
                )
    out: dict[str, Any] = {
        "candidates": len(xs),
        "shape": list(xs[0].shape),
        "k": K,
        "repeats": args.repeats,
        "baseline_ms": float(np.median(base_ms)),
        "options": {
            name: {
                "ratio": float(np.median(r)),
                "ratios": [round(v, 3) for v in r],
                "cpu_ratio": float(np.median(cpu_ratios[name])),
                "same_distances": same[name][0],
                "same_indices": same[name][1],
            }
            for name, r in ratios.items()
        },
    }
    print(
        f"bench_neighbors: {out['candidates']} candidates of {xs[0].shape[0]} x "
        f"{xs[0].shape[1]}, K = {K}; baseline (6febd03) {out['baseline_ms']:.1f} ms each"
    )
    for name, rec in out["options"].items():
        print(
            f"  {name:18s} ratio {rec['ratio']:6.3f} (CPU {rec['cpu_ratio']:6.3f})"
            f"  same distances {rec['same_distances']!s:5s}"
            f"  same indices {rec['same_indices']!s:5s}  ({rec['ratios']})"
        )
    return out


if __name__ == "__main__":
    import sys

    main(sys.argv[1:])
