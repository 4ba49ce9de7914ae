"""Action completion: score candidate goals by the DoF dynamics of simulated actions.

The science shared by the completion experiments (paper 4.1-4.3; docs/science.md §3-4):

1. the demonstration is simulated and its :class:`~goalbayes.symbols.likelihood.DoFLikelihood`
   fitted once (:func:`demo_likelihood`, through the cache);
2. for every candidate goal ``G`` of the grid, the imitator simulates ``num_actions``
   actions with its own body (one :class:`CandidateCell` per ``(body, G)``);
3. each cell's actions are symbolised by the demonstration's mixture and their transitions
   counted (:func:`counts_cell`), or, for single-shot completion, each one-swing action is
   scored (:func:`single_shot_cell`);
4. the counts give both directions of the likelihood (:func:`curves_from_counts`) and the
   log-likelihoods of goals below / above the bound are compared by a t-test
   (:func:`split_test`).

:class:`DemonstrationConfig` holds the demonstrators' settings every experiment shares (the
goal-failed demonstrator runs G = 0, the goal-achieved one G = theta_min, on the pendulum
with the infeasible region ``|theta| < theta_min``); :class:`CompletionConfig` adds the
imitator's grid and the method settings of completion.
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
from scipy import stats

import goalbayes.dimension
import goalbayes.sim
import goalbayes.symbols
from goalbayes import features as _features
from goalbayes.sim import EnergyController, Pendulum, Trajectory, simulate
from goalbayes.symbols.likelihood import DoFLikelihood, single_swings
from goalbayes.workflow.cache import Cache, cached, source_digest
from goalbayes.workflow.config import ConfigError, regular_grid
from goalbayes.workflow.config import DemonstrationConfig as _DemonstrationBase
from goalbayes.workflow.seeds import child_seed
from goalbayes.workflow.timing import Timer

__all__ = [
    "CONDITIONS",
    "CandidateCell",
    "CompletionConfig",
    "DemonstrationConfig",
    "add_cell_times",
    "candidate_cells",
    "candidate_seed",
    "completion_cells",
    "completion_study",
    "counts_cell",
    "curves_from_counts",
    "demo_likelihood",
    "mixture_summary",
    "model_direction",
    "plot_curves",
    "single_shot_cell",
    "split_test",
    "stack_counts",
]

#: The imitator's pendulums of paper 4.3: condition -> (mass, length).
CONDITIONS: dict[str, tuple[float, float]] = {
    "same": (1.0, 1.0),
    "mass4": (4.0, 1.0),
    "length2": (1.0, 2.0),
}


# =========================================================================== configs
@dataclasses.dataclass(frozen=True)
class DemonstrationConfig(_DemonstrationBase):
    """The demonstrators' settings (:class:`goalbayes.workflow.config.DemonstrationConfig`)
    and the simulation of their actions."""

    def demonstration(
        self,
        goal: float,
        seed: int,
        *,
        num_trials: int = 1,
        duration: float | None = None,
        body: Pendulum | None = None,
    ) -> Trajectory:
        """``num_trials`` actions of the energy controller with goal ``goal``, transient dropped.

        Returns:
            A Trajectory of ``num_trials`` trials, ``(duration - transient) / dt`` samples each.
        """
        return simulate(
            self.demo_body() if body is None else body,
            EnergyController(float(goal)),
            duration=self.duration if duration is None else duration,
            dt=self.dt,
            num_trials=num_trials,
            seed=seed,
            backend=self.backend,
        ).drop(self.transient)


@dataclasses.dataclass(frozen=True)
class CompletionConfig(DemonstrationConfig):
    """Settings shared by the completion experiments (paper 4.1-4.3, docs/science.md §3-4).

    Attributes:
        demo_goal: The demonstrator's goal (0: the goal-failed demonstrator).
        goal_step: Step of the candidate goal grid ``0, step, ..., goal_max`` (rad).
        goal_max: Largest candidate goal (rad).
        num_actions: Simulated actions per candidate goal and imitator body.
        conditions: Imitator bodies: same, mass4 (m = 4), length2 (l = 2).
        embedding_lags: Delay-embedding lags k of the positions (2 k dimensions).
        n_neighbors: K of the Weibull-gamma mixture.
        max_components: Largest number of mixture components tried by AIC.
        pseudocount: Dirichlet pseudocount of the transition probabilities (> 0).
        common_random_numbers: Reuse the same simulation trials for every goal.
    """

    demo_goal: float = 0.0
    goal_step: float = 0.05
    goal_max: float = 0.9
    num_actions: int = 20
    conditions: tuple[str, ...] = ("same", "mass4", "length2")
    # Defaults chosen by evidence, not the paper's (lags 20, K 10): over demonstration
    # seeds 1-3 of Fig. 10 (20 actions per goal), lags 20 / K 10 gave the wrong sign for
    # the (4, 1) and (1, 2) imitators on 3 of 4 condition-seeds measured, lags 5 / K 20
    # the right sign on 8 of 9 with the same-pendulum t unchanged (37-67). See the
    # completion_ablations experiment.
    embedding_lags: int = 5
    n_neighbors: int = 20
    max_components: int = 8
    pseudocount: float = 0.5
    common_random_numbers: bool = False
    seed: int = 10000  # held out (docs/seeds.md); the settings were chosen on seeds 1-3

    def validate(self) -> None:
        super().validate()
        if self.goal_step <= 0 or self.goal_max < 0:
            raise ConfigError("goal_step must be > 0 and goal_max >= 0")
        for name in ("num_actions", "embedding_lags", "n_neighbors", "max_components"):
            if getattr(self, name) < 1:
                raise ConfigError(f"{name} must be >= 1, got {getattr(self, name)}")
        if self.pseudocount <= 0:
            raise ConfigError(f"pseudocount must be > 0, got {self.pseudocount}")
        unknown = sorted(set(self.conditions) - set(CONDITIONS))
        if unknown or not self.conditions:
            raise ConfigError(
                f"conditions must be a non-empty subset of {sorted(CONDITIONS)}, got {unknown}"
            )

    def smoke(self) -> CompletionConfig:
        """Seconds-long settings: 15-s actions, 7 goals, 2 actions each, 3 components."""
        return dataclasses.replace(
            self,
            duration=20.0,
            transient=5.0,
            goal_step=0.15,
            num_actions=2,
            max_components=3,
            embedding_lags=10,
        )

    @property
    def goals(self) -> np.ndarray:
        """The candidate goal grid ``0, step, ..., max`` (paper: 0, 0.05, ..., 0.9)."""
        return regular_grid(self.goal_step, self.goal_max)

    def imitator_body(self, condition: str, theta_min: float | None = None) -> Pendulum:
        """The imitator's pendulum of ``condition``, with its own (hypothetical) bound."""
        mass, length = CONDITIONS[condition]
        tm = self.theta_min if theta_min is None else theta_min
        return Pendulum(mass=mass, length=length, theta_min=tm, noise_std=self.noise_std)

    def demo_seed(self, goal: float) -> int:
        """Seed of the demonstration with goal ``goal``."""
        return child_seed(self.seed, "demo", repr(float(goal)))

    def demo_actions(
        self, goal: float | None = None, num_trials: int = 1, duration: float | None = None
    ) -> Trajectory:
        """The completion demonstration (seed :meth:`demo_seed`), transient dropped."""
        g = self.demo_goal if goal is None else goal
        return self.demonstration(g, self.demo_seed(g), num_trials=num_trials, duration=duration)


# =========================================================================== grid cells
#: Source files whose code determines the cached values (a change misses the cache).
_SIMULATION_CODE = goalbayes.sim.SOURCE_MODULES


def _scoring_code() -> tuple[types.ModuleType, ...]:
    """Every module of the sim, dimension and symbols packages, and the features."""
    out: list[types.ModuleType] = [_features]
    for pkg in (goalbayes.sim, goalbayes.dimension, goalbayes.symbols):
        names = sorted(m.name for m in pkgutil.iter_modules(pkg.__path__))
        out += [pkg, *(importlib.import_module(f"{pkg.__name__}.{n}") for n in names)]
    return tuple(out)


def _body_fields(body: Pendulum) -> dict[str, float]:
    return {f.name: float(getattr(body, f.name)) for f in dataclasses.fields(body)}


@dataclasses.dataclass(frozen=True)
class CandidateCell:
    """One grid cell: the ``num_actions`` simulated actions of one goal on one body.

    Goal ``index`` ``b`` uses trials ``b n .. (b+1) n - 1`` of ``seed`` (independent
    candidates) or trials ``0 .. n - 1`` (common random numbers), exactly the trials
    :func:`goalbayes.symbols.likelihood.simulate_candidates` gives that goal, so a cell is
    reproducible on its own, on any worker.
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
    likelihood_key: str = ""
    single_swing: bool = False
    pooled: bool = False
    cache: Cache | None = None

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


def _likelihood_of(shared: Any, cell: CandidateCell) -> DoFLikelihood:
    return shared[cell.likelihood_key] if isinstance(shared, Mapping) else shared


def _cell_candidates(cell: CandidateCell) -> tuple[Trajectory, bool]:
    """The cell's simulated actions, from the cache when possible; ``(traj, hit)``."""
    if cell.cache is None:
        return cell.simulate(), False
    return cell.cache.lookup("candidates", cell.simulation_fields(), cell.simulate)


def counts_cell(shared: Any, cell: CandidateCell) -> dict[str, Any]:
    """Grid-cell function: simulate (or load) the cell's actions and count transitions.

    Args:
        shared: The demonstration's likelihood, or ``{key: likelihood}`` picked by
            ``cell.likelihood_key``.
        cell: The cell.

    Returns:
        ``{"counts": (n, M, M), "t_simulate": s, "t_score": s, "cache_hit": bool}``.
    """
    likelihood = _likelihood_of(shared, cell)
    t0 = time.perf_counter()
    cand, hit = _cell_candidates(cell)
    t1 = time.perf_counter()
    counts = likelihood.counts(cand)
    t2 = time.perf_counter()
    return {"counts": counts, "t_simulate": t1 - t0, "t_score": t2 - t1, "cache_hit": hit}


def single_shot_cell(shared: Any, cell: CandidateCell) -> dict[str, Any]:
    """Grid-cell function of single-shot completion: one-swing candidates, scored.

    Returns:
        ``{"ll": (n,) normalised mimic log-likelihoods, "swing_samples": (n,),
        "t_simulate": s, "t_score": s, "cache_hit": bool}``.
    """
    likelihood = _likelihood_of(shared, cell)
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
    likelihood_key: str = "",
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
        likelihood_key: Which shared likelihood scores the cells.
        **extra: Further :class:`CandidateCell` fields.
    """
    body = config.imitator_body(condition, theta_min)
    return [
        (
            f"{prefix}{condition}-b{b:03d}",
            CandidateCell(
                body=body,
                goal=float(g),
                index=b,
                num_actions=config.num_actions,
                seed=seed,
                duration=config.duration,
                transient=config.transient,
                dt=config.dt,
                common_random_numbers=config.common_random_numbers,
                backend=config.backend,
                likelihood_key=likelihood_key,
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


def stack_counts(results: Mapping[str, Mapping[str, np.ndarray]], keys: list[str]) -> np.ndarray:
    """``(B, n, M, M)`` counts of one body's cells, in goal order."""
    return np.stack([np.asarray(results[k]["counts"]) for k in keys])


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
    fields = {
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
        "embedding_lags": config.embedding_lags,
        "n_neighbors": config.n_neighbors,
        "max_components": config.max_components,
        "pseudocount": config.pseudocount,
        "random_state": random_state,
    }

    def compute() -> dict[str, Any]:
        with timer("simulate_demonstration"):
            demo = config.demo_actions(goal=g, num_trials=num_trials, duration=duration)
            if single_swing:
                demo = single_swings(demo)
        with timer("fit_demonstration"):
            lik = DoFLikelihood.fit(
                demo,
                embedding_lags=config.embedding_lags,
                n_neighbors=config.n_neighbors,
                max_components=config.max_components,
                pseudocount=config.pseudocount,
                random_state=random_state,
            )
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

    Args:
        config: The completion settings.
        run: A run directory (:class:`goalbayes.workflow.RunDir`): its ``grid`` runs
            the cells resumably on its executor, its ``cache`` holds intermediate values.
        timer: Receives the stage times.
        name: Name of the grid (the folder ``cells/<name>/``).

    Returns:
        ``{"likelihood": DoFLikelihood, "mimic": {condition: (B, n)}, "model":
        {condition: (B,)}, "conditions": {condition: split_test record},
        "model_direction": {condition: model_direction record}}``.
    """
    likelihood = demo_likelihood(config, timer, run.cache)["likelihood"]
    goals = config.goals
    cells = completion_cells(config, run.cache)
    with timer("grid_wall"):
        results = run.grid(counts_cell, likelihood, cells, name=name)
    add_cell_times(timer, results, run.cache)
    out: dict[str, Any] = {"likelihood": likelihood, "mimic": {}, "model": {}}
    out["conditions"], out["model_direction"] = {}, {}
    for cond in config.conditions:
        keys = [k for k, _ in cells if k.startswith(f"{cond}-")]
        res = curves_from_counts(likelihood, stack_counts(results, keys))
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
