"""Grid cells of the completion experiments: simulate one goal's actions and count them.

A cell is one (imitator body, candidate goal) pair; each is reproducible on its own, on any
worker (see :class:`CandidateCell`), and its simulated actions go through the run's cache.
"""

from __future__ import annotations

import dataclasses
import importlib
import pkgutil
import time
import types
from collections.abc import Mapping
from typing import Any

import numpy as np

import goalbayes.dimension
import goalbayes.sim
import goalbayes.symbols
from goalbayes import features as _features
from goalbayes.features import delay_embed
from goalbayes.sim import EnergyController, Pendulum, Trajectory, simulate
from goalbayes.studies.completion.config import CompletionConfig
from goalbayes.symbols.invariance import natural_time
from goalbayes.symbols.likelihood import DoFLikelihood, as_movements, single_swings
from goalbayes.symbols.transitions import transition_counts
from goalbayes.workflow.cache import Cache, source_digest
from goalbayes.workflow.seeds import child_seed
from goalbayes.workflow.timing import Timer

__all__ = [
    "CandidateCell",
    "ImitatorPlan",
    "add_cell_times",
    "candidate_cells",
    "cell_candidates",
    "candidate_seed",
    "completion_cells",
    "counts_cell",
    "shared_counts_cell",
    "single_shot_cell",
    "stack_counts",
]


#: Source files whose code determines the cached values (a change misses the cache).
_SIMULATION_CODE = goalbayes.sim.SOURCE_MODULES


def _scoring_code() -> tuple[types.ModuleType, ...]:
    """Every module of the sim, dimension and symbols packages, and the features."""
    out: list[types.ModuleType] = [_features]
    for pkg in (goalbayes.sim, goalbayes.dimension, goalbayes.symbols):
        prefix = pkg.__name__ + "."
        names = sorted(m.name for m in pkgutil.walk_packages(pkg.__path__, prefix))
        out += [pkg, *(importlib.import_module(n) for n in names)]
    return tuple(out)


def _body_fields(body: Pendulum) -> dict[str, float]:
    return {f.name: float(getattr(body, f.name)) for f in dataclasses.fields(body)}


@dataclasses.dataclass(frozen=True)
class ImitatorPlan:
    """How one imitator body simulates its candidates under the body-invariance measures
    (:func:`goalbayes.studies.completion.imitator_plan`; :mod:`goalbayes.symbols.invariance`).

    Attributes:
        body: The imitator's pendulum, its ``noise_std`` matched when ``"noise"`` applies.
        duration, transient: Simulated and dropped seconds (lengthened by
            ``sample_step / dt`` in natural time, so that ``num_samples`` samples fit).
        sample_step: Resampling step of the candidates (s), or None (the simulation's).
        num_samples: Samples of each candidate after resampling (the demonstration's).
        noise_factor: The estimated noise factor (None when ``"noise"`` does not apply).
        measures: The measures applied, sorted.
    """

    body: Pendulum
    duration: float
    transient: float
    sample_step: float | None = None
    num_samples: int | None = None
    noise_factor: float | None = None
    measures: tuple[str, ...] = ()

    def record(self) -> dict[str, Any]:
        """JSON-able summary: the measures, noise factor, sampling step, body."""
        return {
            "measures": list(self.measures),
            "noise_factor": self.noise_factor,
            "sample_step": self.sample_step,
            "num_samples": self.num_samples,
            "body": _body_fields(self.body),
        }


@dataclasses.dataclass(frozen=True)
class CandidateCell:
    """One grid cell: the ``num_actions`` simulated actions of one goal on one body.

    Goal ``index`` ``b`` uses trials ``b n .. (b+1) n - 1`` of ``seed`` (independent
    candidates) or trials ``0 .. n - 1`` (common random numbers), exactly the trials
    :func:`goalbayes.symbols.likelihood.simulate_candidates` gives that goal, so a cell is
    reproducible on its own, on any worker. With ``sample_step`` the simulated actions
    (cached as simulated) are resampled every ``sample_step`` s to ``num_samples`` samples
    (:func:`goalbayes.symbols.invariance.natural_time`).
    """

    body: Pendulum
    goal: float
    index: int
    num_actions: int
    seed: int
    duration: float
    transient: float
    dt: float
    common_random_numbers: bool
    backend: str
    single_swing: bool = False
    pooled: bool = False
    cache: Cache | None = None
    sample_step: float | None = None
    num_samples: int | None = None

    def simulation_fields(self) -> dict[str, Any]:
        """Every setting that determines the cell's simulated actions (the cache key)."""
        first = 0 if self.common_random_numbers else self.index * self.num_actions
        return {
            "kind": "candidates",
            "code": source_digest(*_SIMULATION_CODE),
            "body": _body_fields(self.body),
            "goal": float(self.goal),
            "num_trials": self.num_actions,
            "first_trial": first,
            "seed": self.seed,
            "duration": self.duration,
            "transient": self.transient,
            "dt": self.dt,
            "backend": self.backend,
        }

    def simulate(self) -> Trajectory:
        """The cell's ``num_actions`` actions, transient dropped."""
        first = 0 if self.common_random_numbers else self.index * self.num_actions
        return simulate(
            self.body,
            EnergyController(float(self.goal)),
            duration=self.duration,
            dt=self.dt,
            num_trials=self.num_actions,
            seed=self.seed,
            first_trial=first,
            backend=self.backend,
        ).drop(self.transient)


def _cell_candidates(cell: CandidateCell) -> tuple[Trajectory, bool]:
    """The cell's simulated actions, from the cache when possible; ``(traj, hit)``."""
    if cell.cache is None:
        traj, hit = cell.simulate(), False
    else:
        traj, hit = cell.cache.lookup("candidates", cell.simulation_fields(), cell.simulate)
    if cell.sample_step is not None:
        traj = natural_time(traj, cell.sample_step, int(cell.num_samples))
    return traj, hit


def cell_candidates(cell: CandidateCell) -> Trajectory:
    """The cell's actions as the likelihood sees them (through the cache, resampled)."""
    return _cell_candidates(cell)[0]


def counts_cell(likelihood: DoFLikelihood, cell: CandidateCell) -> dict[str, Any]:
    """Grid-cell function: simulate (or load) the cell's actions and count transitions.

    Args:
        likelihood: The demonstration's likelihood (the grid's shared object).
        cell: The cell.

    Returns:
        ``{"counts": (n, M, M), "t_simulate": s, "t_score": s, "cache_hit": bool}``.
    """
    t0 = time.perf_counter()
    cand, hit = _cell_candidates(cell)
    t1 = time.perf_counter()
    counts = likelihood.counts(cand)
    t2 = time.perf_counter()
    return {"counts": counts, "t_simulate": t1 - t0, "t_score": t2 - t1, "cache_hit": hit}


def _shareable(likelihoods: list[DoFLikelihood]) -> bool:
    """Whether every likelihood embeds and measures distances the same way."""
    keys = ("n_neighbors", "theiler", "scale", "duplicates", "distance_floor")
    first = likelihoods[0]
    return all(
        lik.embedding_lags == first.embedding_lags
        and all(getattr(lik.mixture, k) == getattr(first.mixture, k) for k in keys)
        for lik in likelihoods
    )


def shared_counts_cell(shared: Mapping[str, DoFLikelihood], cell: CandidateCell) -> dict:
    """Grid-cell function: the cell's actions, simulated once, counted under every likelihood.

    For grids whose candidates do not depend on the demonstration (Fig. 11: the same
    hypothetical-bound candidates for every demonstrated goal). When the likelihoods embed
    and measure distances alike, each action's K-NN distances (most of the cost) are
    computed once and every mixture symbolises from them (bit-identical to
    :meth:`DoFLikelihood.counts`).

    Returns:
        ``{"counts_<key>": (n, M_key, M_key) for every key of shared, "t_simulate": s,
        "t_score": s, "cache_hit": bool}``.
    """
    t0 = time.perf_counter()
    cand, hit = _cell_candidates(cell)
    t1 = time.perf_counter()
    liks = list(shared.values())
    if _shareable(liks):
        mv = as_movements(cand)
        per_key: dict[str, list[np.ndarray]] = {k: [] for k in shared}
        for series in mv.series:
            dist, n_ref = liks[0].mixture.neighbor_distances(
                delay_embed(series, liks[0].embedding_lags)
            )
            for k, lik in shared.items():
                symbols = lik.mixture.predict_from_distances(dist, n_ref)
                per_key[k].append(transition_counts(symbols, lik.n_symbols))
        out: dict[str, Any] = {
            f"counts_{k}": np.stack(v).reshape(*mv.batch_shape, *v[0].shape)
            for k, v in per_key.items()
        }
    else:
        out = {f"counts_{k}": lik.counts(cand) for k, lik in shared.items()}
    out.update(t_simulate=t1 - t0, t_score=time.perf_counter() - t1, cache_hit=hit)
    return out


def single_shot_cell(likelihood: DoFLikelihood, cell: CandidateCell) -> dict[str, Any]:
    """Grid-cell function of single-shot completion: one-swing candidates, scored.

    Returns:
        ``{"ll": (n,) normalised mimic log-likelihoods, "swing_samples": (n,),
        "t_simulate": s, "t_score": s, "cache_hit": bool}``.
    """
    t0 = time.perf_counter()
    cand, hit = _cell_candidates(cell)
    swings = single_swings(cand)
    t1 = time.perf_counter()
    if cell.pooled:
        ll = likelihood.log_likelihood(swings, pooled=True)
    else:
        ll = likelihood.log_likelihood(swings)
    t2 = time.perf_counter()
    return {
        "ll": np.asarray(ll).reshape(-1),
        "swing_samples": np.array([len(s) for s in swings]),
        "t_simulate": t1 - t0,
        "t_score": t2 - t1,
        "cache_hit": hit,
    }


def candidate_seed(config: CompletionConfig, condition: str, theta_min: float | None) -> int:
    """Seed of one imitator body's candidates (one seed per body and bound)."""
    return child_seed(config.seed, "candidates", condition, repr(theta_min))


def candidate_cells(
    config: CompletionConfig,
    cache: Cache | None,
    condition: str,
    seed: int,
    *,
    theta_min: float | None = None,
    prefix: str = "",
    plan: ImitatorPlan | None = None,
    **extra: Any,
) -> list[tuple[str, CandidateCell]]:
    """The ``(key, cell)`` pairs of one body's goal grid, keys ``<prefix><condition>-bNNN``.

    Args:
        config: The completion settings.
        cache: The run's cache (its root travels with each cell), or None.
        condition: Imitator body, a key of :data:`CONDITIONS`.
        seed: Seed of the body's candidates (see :func:`candidate_seed`).
        theta_min: The imitator's hypothetical bound (default: the true one).
        prefix: Prefix of the cell keys.
        plan: The body-invariance plan of the body (its body, timing and resampling), or
            None (the condition's body, the config's timing).
        **extra: Further :class:`CandidateCell` fields.
    """
    body = config.imitator_body(condition, theta_min) if plan is None else plan.body
    duration = config.duration if plan is None else plan.duration
    transient = config.transient if plan is None else plan.transient
    if plan is not None and plan.sample_step is not None:
        extra = {"sample_step": plan.sample_step, "num_samples": plan.num_samples, **extra}
    return [
        (
            f"{prefix}{condition}-b{b:03d}",
            CandidateCell(
                body=body,
                goal=float(g),
                index=b,
                num_actions=config.num_actions,
                seed=seed,
                duration=duration,
                transient=transient,
                dt=config.dt,
                common_random_numbers=config.common_random_numbers,
                backend=config.backend,
                cache=cache,
                **extra,
            ),
        )
        for b, g in enumerate(config.goals)
    ]


def completion_cells(
    config: CompletionConfig, cache: Cache | None
) -> list[tuple[str, CandidateCell]]:
    """Every (condition, goal) cell of the Fig. 10 grid, keys ``<condition>-bNNN``."""
    cells = []
    for cond in config.conditions:
        cells += candidate_cells(config, cache, cond, candidate_seed(config, cond, None))
    return cells


def add_cell_times(
    timer: Timer, results: Mapping[str, Mapping[str, np.ndarray]], cache: Cache | None = None
) -> None:
    """Sum the cells' stage times (worker seconds, stored with each cell) into ``timer``,
    and record the cells' candidate-cache hits and misses in ``cache``."""
    for res in results.values():
        if cache is not None and "cache_hit" in res:
            cache.record("candidates", bool(res["cache_hit"]))
        for stage, name in (
            ("t_simulate", "simulate_candidates"),
            ("t_score", "symbolise_and_score"),
        ):
            if stage in res:
                timer.add(name, float(res[stage]))


def stack_counts(
    results: Mapping[str, Mapping[str, np.ndarray]], keys: list[str], field: str = "counts"
) -> np.ndarray:
    """``(B, n, M, M)`` counts (``field`` of each cell) of one body's cells, in goal order."""
    return np.stack([np.asarray(results[k][field]) for k in keys])
