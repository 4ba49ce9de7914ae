"""Work and memory of a mixture fit, estimated before it starts (issue 15).

:meth:`goalbayes.dimension.WeibullGammaMixture.fit` calls :func:`check_fit_resources`
before searching any neighbour: a fit whose estimated memory exceeds a fraction of the
memory available now, or whose estimated time exceeds a limit, is refused with one line that
says what would fit (how many components on these points, or how many points with these
components). The estimates are deliberately simple (:func:`sweep_cost`) and calibrated on
this machine (:data:`FIT_LIMITS`); a sweep expected to take longer than
``FIT_LIMITS["progress_seconds"]`` shows a progress bar.
"""

from __future__ import annotations

from collections.abc import Sequence

from goalbayes._memory import available_memory, gib

__all__ = ["FIT_LIMITS", "available_memory", "check_fit_resources", "sweep_cost"]

#: Resource limits of :meth:`WeibullGammaMixture.fit`, checked before any allocation:
#: ``memory_fraction`` of the memory available now, ``max_seconds`` of estimated work at
#: ``seconds_per_update`` per point-component update of :func:`sweep_cost` (measured here:
#: a sweep M = 1..8 on 5000 points, 1e8 updates by that count, takes 1-2.6 s, one fit of
#: M = 1000 on 5000 points, 2.5e9 updates, 160 s), and a progress bar from
#: ``progress_seconds`` on. Adjust them for another machine.
FIT_LIMITS: dict[str, float] = {
    "memory_fraction": 0.5,
    "max_seconds": 3600.0,
    "seconds_per_update": 5e-8,
    "progress_seconds": 20.0,
}


def format_duration(seconds: float) -> str:
    """``"40 s"``, ``"12 min"`` or ``"3.1 h"``."""
    if seconds < 120:
        return f"{seconds:.0f} s"
    if seconds < 7200:
        return f"{seconds / 60:.0f} min"
    return f"{seconds / 3600:.3g} h"


def sweep_cost(
    n_points: int,
    components: Sequence[int],
    n_init: int = 1,
    max_iter: int = 500,
    screen_steps: int = 10,
) -> tuple[float, float]:
    """Work and peak memory of fitting each M in ``components`` in turn (a sweep).

    A fit of M components to N points holds ``(M, N)`` float64 arrays: about 30 for the
    selected run and 5.5 per start screened (measured with ``tracemalloc``: 9-11 arrays of
    ``M N`` per start at M = 6-10, N = 5000). A sweep screens ``n_init`` starts plus the
    ``M - 1`` split starts of the previous fit. The work counts point-component updates:
    ``screen_steps`` steps per start plus ``max_iter`` EM steps for the selected run (an
    upper bound: small M converge in 20-80 steps, large M run to ``max_iter``).

    Args:
        n_points: N.
        components: The M fitted, in order (the split starts need the previous M).
        n_init: Quantile / k-means++ starts per M.
        max_iter: EM steps of the selected run.
        screen_steps: EM steps per start before one is selected.

    Returns:
        ``(work, peak_bytes)``: point-component updates summed over the sweep, and the
        largest memory of one fit (fits run one after the other).
    """
    work, peak = 0.0, 0.0
    previous = None
    for m in components:
        starts = (n_init if m > 1 else 1) + (m - 1 if previous == m - 1 and m > 1 else 0)
        screened = screen_steps * starts if starts > 1 else 0
        work += float(n_points) * m * (screened + max_iter)
        peak = max(peak, 8.0 * n_points * m * (30.0 + 5.5 * starts))
        previous = m
    return work, peak


def check_fit_resources(
    *,
    n_points: int,
    n_features: int,
    n_neighbors: int,
    theiler: int,
    components: Sequence[int],
    n_init: int = 1,
    max_iter: int = 500,
) -> float:
    """Refuse, before allocating, a fit this machine cannot hold or finish in time.

    Args:
        n_points, n_features: The shape ``(N, D)`` of the points.
        n_neighbors, theiler: K and the Theiler window of the neighbour search.
        components: The M to fit, in order (one, or the sweep ``1..max_components``).
        n_init, max_iter: Starts per M and EM steps of the selected start.

    Returns:
        The estimated seconds of the fit.

    Raises:
        ValueError: naming the estimate, the limits, and the largest number of components
            and of points that fit them.
    """
    tried = list(components)
    # Per point: the K-NN candidates (distances, indices, scaled copy) and the tree.
    knn_per_point = 8.0 * (3 * (n_neighbors + 2 * theiler + 1) + n_features)
    budget = FIT_LIMITS["memory_fraction"] * available_memory()
    limit = FIT_LIMITS["max_seconds"]
    rate = FIT_LIMITS["seconds_per_update"]

    def cost(points: int, ms: list[int]) -> tuple[float, float]:
        work, em_bytes = sweep_cost(points, ms, n_init, max_iter)
        return work * rate, em_bytes + knn_per_point * points

    seconds, memory = cost(n_points, tried)
    if memory <= budget and seconds <= limit:
        return seconds

    def sweep(m: int) -> list[int]:
        return [m] if len(tried) == 1 else list(range(1, m + 1))

    feasible = [
        m
        for m in range(1, tried[-1])
        if cost(n_points, sweep(m))[0] <= limit and cost(n_points, sweep(m))[1] <= budget
    ]
    seconds_1, memory_1 = cost(1, tried)  # both grow linearly with the points
    points = int(min(budget / memory_1, limit / max(seconds_1, 1e-300)))
    what = "n_components" if len(tried) == 1 else "max_components"
    advice = f"{what}={feasible[-1]}" if feasible else f"no {what}"
    raise ValueError(
        f"fitting {tried[-1]} component(s) to {n_points} points needs about "
        f"{gib(memory)} and {format_duration(seconds)} (limits {gib(budget)}, "
        f"{format_duration(limit)}): {advice} fits on these points, or at most {points} "
        f"points with {what}={tried[-1]}"
    )
