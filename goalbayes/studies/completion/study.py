"""The completion study: the demonstration's likelihood, both directions, the t-test.

See :mod:`goalbayes.studies.completion` (docs/science.md §4.2-4.3).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from concurrent.futures import ThreadPoolExecutor
from typing import Any

import numpy as np
from scipy import stats

from goalbayes.dimension.neighbors import usable_threads
from goalbayes.studies.completion.bodies import imitator_plan, pooled_demo_likelihood
from goalbayes.studies.completion.cells import (
    ImitatorPlan,
    _body_fields,
    _scoring_code,
    add_cell_times,
    candidate_cells,
    candidate_seed,
    completion_cells,
    counts_cell,
    stack_counts,
)
from goalbayes.studies.completion.config import CompletionConfig, CompletionStudyConfig
from goalbayes.symbols.likelihood import DoFLikelihood, single_swings
from goalbayes.workflow.cache import Cache, cached, source_digest
from goalbayes.workflow.seeds import child_seed
from goalbayes.workflow.timing import Timer

__all__ = [
    "completion_study",
    "curves_from_counts",
    "demo_likelihood",
    "demo_likelihood_fields",
    "mixture_summary",
    "model_direction",
    "plot_curves",
    "split_test",
]


def curves_from_counts(likelihood: DoFLikelihood, counts: np.ndarray) -> dict[str, np.ndarray]:
    """Both directions from ``(B, n, M, M)`` counts.

    Returns:
        ``{"mimic": (B, n) normalised log-likelihoods, "model": (B, n_obs) normalised
        model-direction log-likelihoods}``.
    """
    return {
        "mimic": likelihood.mimic_from_counts(counts, normalized=True),
        "model": likelihood.model_from_counts(counts, normalized=True),
    }


# =========================================================================== demonstration
def demo_likelihood_fields(
    config: CompletionConfig,
    *,
    goal: float | None = None,
    num_trials: int = 1,
    single_swing: bool = False,
    duration: float | None = None,
) -> dict[str, Any]:
    """Every field that determines :func:`demo_likelihood`'s result (its cache key)."""
    g = config.demo_goal if goal is None else float(goal)
    return {
        "kind": "demo_likelihood",
        "code": source_digest(*_scoring_code()),
        "body": _body_fields(config.demo_body()),
        "goal": g,
        "seed": config.demo_seed(g),
        "num_trials": num_trials,
        "single_swing": single_swing,
        "duration": config.duration if duration is None else duration,
        "transient": config.transient,
        "dt": config.dt,
        "backend": config.backend,
        # every symbol setting the fit uses, num_actions aside (it does not enter the fit)
        "method": config.method().replace(num_actions=1).to_dict(),
        "random_state": child_seed(config.seed, "mixture") % (2**32),
    }


def demo_likelihood(
    config: CompletionConfig,
    timer: Timer,
    cache: Cache | None,
    *,
    goal: float | None = None,
    num_trials: int = 1,
    single_swing: bool = False,
    duration: float | None = None,
) -> dict[str, Any]:
    """Simulate the demonstration and fit its likelihood, through the cache.

    Keyed by every field that determines the result (the demonstration's body, goal,
    seed, timing, backend, and the mixture's settings) plus the engine's source digest.

    Returns:
        ``{"likelihood": DoFLikelihood, "demo_samples": [samples of each movement]}``.
    """
    g = config.demo_goal if goal is None else float(goal)
    random_state = child_seed(config.seed, "mixture") % (2**32)
    fields = demo_likelihood_fields(
        config, goal=g, num_trials=num_trials, single_swing=single_swing, duration=duration
    )

    def compute() -> dict[str, Any]:
        with timer("simulate_demonstration"):
            demo = config.demo_actions(goal=g, num_trials=num_trials, duration=duration)
            if single_swing:
                demo = single_swings(demo)
        with timer("fit_demonstration"):
            lik = DoFLikelihood.fit(demo, method=config.method(), random_state=random_state)
        lengths = [len(s) for s in demo] if single_swing else [int(demo.num_steps)]
        return {"likelihood": lik, "demo_samples": lengths}

    return cached(cache, "demo_likelihood", fields, compute)


# =========================================================================== statistics
def split_test(values: np.ndarray, goals: np.ndarray, bound: float) -> dict[str, Any]:
    """Two-sample Student t-test of the log-likelihoods of ``G < bound`` vs ``G >= bound``.

    Args:
        values: ``(B, n)`` log-likelihoods per goal and action.
        goals: ``(B,)`` goals.
        bound: The split (the imitator's theta_min).

    Returns:
        ``t``, ``df``, ``p`` (None with fewer than two values on a side), ``mean_below``,
        ``mean_above``, ``n_below``, ``n_above``, ``best_goal`` (argmax of the mean over
        actions) and ``correct_sign`` (``t > 0``).
    """
    below = values[goals < bound - 1e-12].ravel()
    above = values[goals >= bound - 1e-12].ravel()
    out: dict[str, Any] = {
        "mean_below": float(below.mean()) if below.size else None,
        "mean_above": float(above.mean()) if above.size else None,
        "n_below": int(below.size),
        "n_above": int(above.size),
    }
    if below.size > 1 and above.size > 1:
        res = stats.ttest_ind(below, above, equal_var=True)
        out.update(t=float(res.statistic), df=int(below.size + above.size - 2), p=float(res.pvalue))
    else:
        out.update(t=None, df=None, p=None)
    means = values.mean(axis=1)
    out["best_goal"] = float(goals[int(np.argmax(means))])
    out["correct_sign"] = bool(out["t"] is not None and out["t"] > 0)
    return out


def model_direction(curve: np.ndarray, goals: np.ndarray, bound: float) -> dict[str, float]:
    """A ``(B,)`` model-direction curve's ``best_goal``, ``mean_below`` and ``mean_above``."""
    return {
        "best_goal": float(goals[int(np.argmax(curve))]),
        "mean_below": float(curve[goals < bound].mean()),
        "mean_above": float(curve[goals >= bound].mean()),
    }


# =========================================================================== the study
def completion_study(config: CompletionConfig, run: Any, timer: Timer, *, name: str = "fig10"):
    """Fig. 10's computation: fit the demonstration, score every (body, goal) cell.

    With a :class:`CompletionStudyConfig` whose ``body_invariance`` applies to a
    condition, that imitator simulates by its :func:`imitator_plan` and, with
    ``"alphabet"``, is scored in the pooled alphabet (:func:`pooled_demo_likelihood`); its
    cells form their own grid ``<name>-<condition>-invariant``. The other conditions are
    computed exactly as with a plain :class:`CompletionConfig` (one grid ``<name>``).

    Args:
        config: The completion settings.
        run: A run directory (:class:`goalbayes.workflow.RunDir`): its ``grid`` runs
            the cells resumably on its executor, its ``cache`` holds intermediate values.
        timer: Receives the stage times.
        name: Name of the grid (the folder ``cells/<name>/``).

    Returns:
        ``{"likelihood": DoFLikelihood, "likelihoods": {condition: DoFLikelihood},
        "invariance": {condition: ImitatorPlan.record() or None}, "mimic": {condition:
        (B, n)}, "model": {condition: (B,)}, "conditions": {condition: split_test record},
        "model_direction": {condition: model_direction record}}``.
    """
    likelihood = demo_likelihood(config, timer, run.cache)["likelihood"]
    goals = config.goals
    plans: dict[str, ImitatorPlan | None] = dict.fromkeys(config.conditions)
    demo = None
    if isinstance(config, CompletionStudyConfig) and config.body_invariance != "none":
        demo = config.demo_actions()
        with timer("imitator_plan"):
            plans = {c: imitator_plan(config, c, demo) for c in config.conditions}
    plain = [c for c in config.conditions if plans[c] is None]
    liks: dict[str, DoFLikelihood] = dict.fromkeys(plain, likelihood)
    results: dict[str, Any] = {}
    keys: dict[str, list[str]] = {}
    if plain:
        cells = completion_cells(dataclasses.replace(config, conditions=tuple(plain)), run.cache)
        with timer("grid_wall"):
            results.update(run.grid(counts_cell, likelihood, cells, name=name))
        for cond in plain:
            keys[cond] = [k for k, _ in cells if k.startswith(f"{cond}-")]
    invariant = [c for c in config.conditions if plans[c] is not None]
    cells_of = {
        c: candidate_cells(config, run.cache, c, candidate_seed(config, c, None), plan=plans[c])
        for c in invariant
    }
    pooled = [c for c in invariant if "alphabet" in plans[c].measures]

    def pooled_alphabet(cond: str) -> DoFLikelihood:
        return pooled_demo_likelihood(
            config,
            likelihood,
            demo_likelihood_fields(config),
            demo,
            cond,
            [c for _, c in cells_of[cond]],
            run.cache,
        )

    if pooled:
        # The bodies' pooled alphabets are independent fits, made here before their grids:
        # in threads (numpy's kernels release the GIL), the same fits in any order.
        with timer("pooled_alphabet"):
            threads = usable_threads(None, len(pooled))
            if threads > 1:
                with ThreadPoolExecutor(max_workers=threads) as pool:
                    fitted = dict(zip(pooled, pool.map(pooled_alphabet, pooled), strict=True))
            else:
                fitted = {c: pooled_alphabet(c) for c in pooled}
    for cond in invariant:
        cells = cells_of[cond]
        liks[cond] = fitted[cond] if cond in pooled else likelihood
        with timer("grid_wall"):
            results.update(
                run.grid(counts_cell, liks[cond], cells, name=f"{name}-{cond}-invariant")
            )
        keys[cond] = [k for k, _ in cells]
    add_cell_times(timer, results, run.cache)
    out: dict[str, Any] = {"likelihood": likelihood, "likelihoods": liks, "mimic": {}, "model": {}}
    out["invariance"] = {c: (None if p is None else p.record()) for c, p in plans.items()}
    out["conditions"], out["model_direction"] = {}, {}
    for cond in config.conditions:
        res = curves_from_counts(liks[cond], stack_counts(results, keys[cond]))
        out["mimic"][cond] = res["mimic"]
        out["model"][cond] = res["model"][:, 0]
        out["conditions"][cond] = split_test(res["mimic"], goals, config.theta_min)
        out["model_direction"][cond] = model_direction(out["model"][cond], goals, config.theta_min)
    return out


def mixture_summary(likelihood: DoFLikelihood) -> dict[str, Any]:
    """``n_components``, ``dimensions`` and ``weights`` of the demonstration's mixture."""
    mix = likelihood.mixture
    return {
        "n_components": int(mix.n_components_),
        "dimensions": mix.dimensions_.tolist(),
        "weights": mix.weights_.tolist(),
    }


# =========================================================================== plotting
def plot_curves(
    ax: Any,
    goals: np.ndarray,
    curves: Mapping[str, np.ndarray],
    bound: float,
    ylabel: str = "log-likelihood per transition",
    bound_label: str = "bound theta_min",
) -> None:
    """Mean +- sd over actions of each ``(B, n)`` curve on ``ax``, the bound dashed.

    Args:
        ax: A matplotlib Axes.
        goals: ``(B,)`` candidate goals (the x axis).
        curves: label -> ``(B, n)`` log-likelihoods.
        bound: Where the dashed vertical line is drawn.
        ylabel: Label of the y axis.
        bound_label: Legend entry of the dashed line.
    """
    for i, (label, values) in enumerate(curves.items()):
        offset = (i - (len(curves) - 1) / 2) * 0.006
        ax.errorbar(
            goals + offset,
            values.mean(1),
            yerr=values.std(1),
            fmt="o-",
            ms=3,
            lw=1,
            capsize=2,
            label=label,
        )
    ax.axvline(bound, ls="--", c="k", lw=0.8, label=bound_label)
    ax.set(xlabel="goal angle G (rad)", ylabel=ylabel)
    ax.legend(fontsize=8)
