"""What a goal model hands the engines and the posterior (docs/design.md §1).

:func:`~goalbayes.models.goal.infer_goal` asks a model's declaration
(:class:`~goalbayes.models.registry.GoalModel`) for the builder of the body at hand; the
builder turns the :class:`Request` into :class:`ModelInputs`: the program's arguments (the
likelihood table and the priors of its axes) and the model's facts of the posterior (its
per-observation terms for exact LOO, the observed data, the predictive simulator, the
infeasible region, settings and constant data). The engine then runs once and
:meth:`GoalPosterior.from_engine <goalbayes.inference.GoalPosterior.from_engine>` joins the
two. Builders here: the pendulum's likelihood table (:func:`pendulum_table_inputs`), any
body's cycle table (:func:`body_table_inputs`) and a user's program
(:func:`user_program_inputs`); the IRL model's is in :mod:`goalbayes.models.irl`.

Every builder declares the infeasible region with
:class:`~goalbayes.inference.InfeasibleGoals`, the one predicate of every model.

Pure: no I/O; imports only the engine.
"""

from __future__ import annotations

import warnings
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np
import pyro
import torch
from pyro import poutine
from pyro.infer import Predictive

from goalbayes._validation import check_int
from goalbayes.inference import InfeasibleGoals
from goalbayes.models.body_table import build_body_table
from goalbayes.models.goal_table import (
    BODY_AXES,
    LikelihoodTable,
    build_likelihood_table,
    default_goal_grid,
)
from goalbayes.models.priors import as_pyro, check_prior, grid_prior_probs, support_bounds
from goalbayes.models.programs import goal_model_grid
from goalbayes.names import DEFAULT_BACKEND
from goalbayes.sim import EnergyController, Pendulum, Trajectory, simulate, wrap_angle
from goalbayes.sim import energy as pendulum_energy
from goalbayes.sim.io import outside_reach
from goalbayes.sim.sensor import Sensor, resolve_sensor

if TYPE_CHECKING:
    from goalbayes.models.registry import GoalModel

__all__ = [
    "ModelInputs",
    "bracket_support",
    "Request",
    "body_table_inputs",
    "goal_axes",
    "observables",
    "pendulum_table_inputs",
    "user_program_inputs",
    "with_barrier",
]

DTYPE = torch.float64
#: The observed site of the DoF model, whose counts the predictive simulator draws.
TRANSITIONS = "transitions"


@dataclass(frozen=True)
class Request:
    """What the caller of :func:`~goalbayes.models.goal.infer_goal` asked for.

    Attributes:
        demonstration: The one observed movement (one trial, already picked).
        body: The imitator's body; ``None``: the demonstration's own.
        prior, grid, table, seed, engine, refine: As in ``infer_goal``.
        options: ``infer_goal``'s further keywords (the table's, or the program's).
        sensor: ``infer_goal``'s ``sensor`` (:func:`goalbayes.sim.sensor.resolve_sensor`).
        progress: Progress bars of the table build (``None``: on a terminal).
    """

    demonstration: Any
    body: Any
    prior: Any
    grid: Any
    table: Any
    seed: int
    engine: str
    refine: int | None
    options: Mapping[str, Any] = field(default_factory=dict)
    sensor: Any = "estimate"
    progress: bool | None = None

    def refuse(self, model: str, *names: str) -> None:
        """Raise if any of these arguments was given (the model does not take them)."""
        given = sorted(n for n in names if getattr(self, n) is not None)
        if given:
            raise ValueError(f"model {model!r} does not take {', '.join(given)}")


@dataclass(frozen=True)
class ModelInputs:
    """A model's program arguments and its facts of the posterior.

    Attributes:
        args, kwargs: The program's arguments.
        site_log_lik: ``site -> (S, n_obs)`` per-observation terms that replace the
            engine's (the grid tables' exact leave-one-swing-out terms); ``None``: the
            engine's.
        observed, predictive, infeasible, settings, constant_data: As in
            :class:`~goalbayes.inference.GoalPosterior`.
    """

    args: tuple
    kwargs: Mapping[str, Any] = field(default_factory=dict)
    site_log_lik: Mapping[str, np.ndarray] | None = None
    observed: Mapping[str, np.ndarray] = field(default_factory=dict)
    predictive: Callable | None = None
    infeasible: Callable | None = None
    settings: Mapping[str, Any] = field(default_factory=dict)
    constant_data: Mapping[str, Any] = field(default_factory=dict)


# --------------------------------------------------------------------------- grids
def goal_axes(grid: Any, prior_g: Any) -> dict[str, np.ndarray]:
    """``name -> grid``: the given grid(s), or the default goal grid restricted to the
    support of a continuous prior of G."""
    if grid is None:
        axes: dict[str, np.ndarray] = {"G": default_goal_grid()}
    elif isinstance(grid, Mapping):
        axes = {k: np.asarray(v, dtype=np.float64) for k, v in grid.items()}
    else:
        axes = {"G": np.asarray(grid, dtype=np.float64)}
    if (
        grid is None
        and isinstance(prior_g, torch.distributions.Distribution)
        and not isinstance(prior_g, torch.distributions.Categorical)
    ):
        axes["G"] = bracket_support(axes["G"], *support_bounds(as_pyro(prior_g)))
    return axes


def bracket_support(grid: np.ndarray, lo: float | None, hi: float | None) -> np.ndarray:
    """The smallest part of ``grid`` whose range holds the support ``[lo, hi]``: its points
    inside, and the nearest point beyond an end that is not a grid point (float32 bounds
    within 1e-6, so ``Uniform(0., 0.9)`` keeps G = 0.9), so the table of the sampling
    engines covers the whole support."""
    g = np.asarray(grid, dtype=np.float64)
    tol = 1e-6 * max(1.0, float(np.ptp(g)) if g.size else 1.0)
    lo = -np.inf if lo is None else lo
    hi = np.inf if hi is None else hi
    inside = np.flatnonzero((g >= lo - tol) & (g <= hi + tol))
    if not inside.size:
        return g
    first, last = int(inside[0]), int(inside[-1])
    if g[first] > lo + tol and first > 0:
        first -= 1
    if g[last] < hi - tol and last < len(g) - 1:
        last += 1
    return g[first : last + 1]


def with_barrier(goals: np.ndarray, theta_min: float) -> np.ndarray:
    """The goal grid with the barrier ``theta_min`` added (if inside it and not on it)."""
    g = np.asarray(goals, dtype=np.float64)
    if g[0] < theta_min < g[-1] and not np.isclose(g, theta_min, atol=1e-9).any():
        g = np.sort(np.append(g, theta_min))
    return g


def _engine_priors(engine: str, priors: Mapping[str, Any], table: LikelihoodTable) -> dict:
    """The program's priors: grid probabilities for the grid engine, else the (continuous)
    distributions themselves."""
    if engine == "grid":
        return {name: grid_prior_probs(priors[name], name, g) for name, g in table.axes.items()}
    for name, p in priors.items():
        if isinstance(p, torch.distributions.Categorical):
            raise ValueError(
                f"engine {engine!r} needs continuous priors; {name} has a Categorical one "
                f"(use engine='grid')"
            )
    return dict(priors)


def _site_terms(table: LikelihoodTable, sites: Sequence[str]) -> dict[str, np.ndarray]:
    """``site -> (atoms, n_obs)`` the table's exact per-swing terms of the observed sites.

    The DoF plate's terms in the program are the Polya-urn sequence (they sum to the exact
    joint); exact LOO needs each swing given all the others, which the table holds.
    """
    terms: dict[str, np.ndarray] = {}
    for site in sites:
        if site == TRANSITIONS:
            terms[site] = table.tempered()
        else:
            hit, apex = (table.tempering * x for x in table.kinematic.log_lik_parts())
            terms[site] = {"hit": hit, "apex": apex}[site]
    return {k: v.reshape(-1, table.n_obs) for k, v in terms.items()}


def _table_facts(table: LikelihoodTable) -> tuple[dict, dict]:
    """The settings and constant data every table model records."""
    constant = {f"grid_{k}": v for k, v in table.axes.items()}
    arrays = ("variance_inflation", "kappa", "surrogate_bandwidth")
    for k in arrays:
        if k in table.info:
            constant[k] = np.asarray(table.info[k])
    settings = {"tempering": table.tempering}
    settings |= {k: v for k, v in table.info.items() if k not in arrays}
    return settings, constant


# --------------------------------------------------------------------------- builders
def pendulum_table_inputs(spec: GoalModel, req: Request) -> ModelInputs:
    """A table model of the pendulum: :func:`build_likelihood_table` over the goal grid
    (and any latent body axes), refined ``spec.refine`` times for the grid engine."""
    prior = req.prior
    priors_in: dict[str, Any] = dict(prior) if isinstance(prior, Mapping) else {"G": prior}
    axes = goal_axes(req.grid, priors_in.get("G"))
    demonstration = req.demonstration
    imitator = demonstration.body if req.body is None else req.body
    table = req.table
    if req.grid is None and spec.barrier_on_grid and table is None:
        # the turning point changes qualitatively at the barrier: make it a grid point
        axes["G"] = with_barrier(axes["G"], float(imitator.theta_min))
    unknown = sorted(set(priors_in) - set(axes) - set(BODY_AXES))
    if unknown:
        raise ValueError(f"priors given for unknown axes {unknown}")
    for k in priors_in:
        if k not in axes:
            raise ValueError(f"a prior of {k} needs a grid for {k} (grid={{'{k}': ...}})")
    if table is None:
        seen, record = resolve_sensor(req.sensor, demonstration)
        table = build_likelihood_table(
            demonstration, body=req.body, axes=axes, seed=req.seed, sensor=seen,
            progress=req.progress, **req.options,
        )  # fmt: skip
        table.info["sensor"] = record
    kin = table.kinematic  # a demonstration no candidate resembles must say so (issue 26)
    if (reach := outside_reach(kin.apex, kin.hit, kin.mu, kin.sd)) is not None:
        warnings.warn(reach, UserWarning, stacklevel=4)
    refine = req.refine
    if refine is None:
        refine = spec.refine if req.engine == "grid" else 1
    refine = check_int("refine", refine, min=1, caller="infer_goal")
    if refine > 1:
        table = table.refine(refine)
    priors = {name: check_prior(priors_in.get(name), name, g) for name, g in table.axes.items()}
    settings, constant = _table_facts(table)
    counts = table.observation_counts
    observed = {
        **_count_variables(counts),
        **{k: v.reshape(1) for k, v in observables(demonstration).items()},
    }
    if "hit" in spec.observation_sites:
        observed |= {"apex": table.kinematic.apex, "hit": table.kinematic.hit.astype(np.int64)}
    return ModelInputs(
        args=(table, _engine_priors(req.engine, priors, table)),
        site_log_lik=_site_terms(table, spec.observation_sites) if req.engine == "grid" else None,
        observed=observed,
        predictive=_pendulum_predictive(demonstration, table, imitator),
        infeasible=InfeasibleGoals(imitator),
        settings=settings,
        constant_data=constant,
    )


def body_table_inputs(spec: GoalModel, req: Request) -> ModelInputs:
    """The DoF model of any :class:`~goalbayes.sim.Body`: the table is
    :func:`~goalbayes.models.body_table.build_body_table`'s (candidates from the body's
    batched simulation over its goal grid); the one latent axis is G."""
    body = req.body
    kind = type(body).__name__
    if req.refine not in (None, 1):
        raise ValueError("refine is for the pendulum's turning-point models; use refine=None")
    grid, prior = req.grid, req.prior
    if isinstance(grid, Mapping):
        if set(grid) - {"G"}:
            raise ValueError(f"a {kind} has only the latent axis G")
        grid = grid.get("G")
    if isinstance(prior, Mapping):
        if set(prior) - {"G"}:
            raise ValueError(f"a {kind} has only the latent axis G")
        prior = prior.get("G")
    table = req.table
    if req.sensor not in (None, "estimate"):
        raise ValueError("sensor= applies to a pendulum's angle; use sensor=None here")
    if table is None:
        table = build_body_table(req.demonstration, body, goals=grid, seed=req.seed, **req.options)
    elif list(table.axes) != ["G"]:
        raise ValueError("the table of a body must have the one axis G")
    priors = {"G": check_prior(prior, "G", table.axes["G"])}
    settings, constant = _table_facts(table)

    def predictive(draws: Mapping[str, np.ndarray], seed: int) -> dict[str, np.ndarray]:
        return _count_variables(_predicted_counts(table, draws, seed))

    return ModelInputs(
        args=(table, _engine_priors(req.engine, priors, table)),
        site_log_lik=_site_terms(table, spec.observation_sites) if req.engine == "grid" else None,
        observed=_count_variables(table.observation_counts),
        predictive=predictive,
        infeasible=InfeasibleGoals(body),
        settings=settings,
        constant_data=constant,
    )


def user_program_inputs(spec: GoalModel, req: Request) -> ModelInputs:
    """A user's Pyro program, called as ``program(demonstration, **options)``; it holds its
    own priors and grid (see :func:`~goalbayes.models.goal.infer_goal`)."""
    req.refuse(spec.name, "prior", "grid", "table")
    body = req.demonstration.body if req.body is None else req.body
    observed, predictive = _program_predictive(spec.program(req.engine), req.demonstration,
                                               req.options)  # fmt: skip
    return ModelInputs(
        args=(req.demonstration,),
        kwargs=dict(req.options),
        observed=observed,
        predictive=predictive,
        infeasible=InfeasibleGoals(body),
    )


def _program_predictive(program: Callable[..., Any], demonstration: Any, kwargs: Mapping):
    """A user's program's observed sites and a predictive of them (``pyro.infer.Predictive``
    on the program, conditioned on latent draws), for arviz' observed_data and predictive
    groups. Enumerated latents are given as the index of their ``infer["values"]``;
    ``pyro.factor`` sites (no distribution to draw from) are left out."""
    import pyro.distributions as dist

    with pyro.poutine.block():
        trace = pyro.poutine.trace(program).get_trace(demonstration, **kwargs)
    observed, grids = {}, {}
    for name, site in trace.nodes.items():
        if site["type"] != "sample":
            continue
        if site["is_observed"]:
            if not isinstance(site["fn"], dist.Unit):
                observed[name] = site["value"].detach().cpu().numpy()
        elif site["infer"].get("values") is not None:
            grids[name] = np.asarray(site["infer"]["values"], dtype=np.float64).reshape(-1)

    def predict(draws: Mapping[str, np.ndarray], seed: int) -> dict[str, np.ndarray]:
        samples = {}
        for k, v in draws.items():
            v = np.asarray(v)
            if k in grids:  # the enumerated site samples the index of its grid value
                samples[k] = torch.as_tensor(np.abs(grids[k][None] - v[:, None]).argmin(-1))
            else:
                samples[k] = torch.as_tensor(v, dtype=DTYPE)
        out = None
        for parallel in (True, False):  # vectorised if the program broadcasts, else a loop
            pyro.set_rng_seed(seed)
            pred = Predictive(  # unconditioned: every observation simulated, none copied
                pyro.poutine.uncondition(program),
                posterior_samples=samples,
                return_sites=list(observed),
                parallel=parallel,
            )
            try:
                out = pred(demonstration, **kwargs)
                break
            except (RuntimeError, ValueError, IndexError):
                if not parallel:
                    raise
        n = len(next(iter(samples.values())))
        return {
            k: v.detach().cpu().numpy().reshape(n, *np.shape(observed[k]))
            for k, v in out.items()
            if k in observed
        }

    return observed, (predict if observed else None)


# --------------------------------------------------------------------------- observables
def observables(traj: Trajectory) -> dict[str, np.ndarray]:
    """Summary observables of movements for predictive checks.

    ``hits_per_minute``: turning points (velocity sign changes) within 0.02 rad of the
    barrier ``theta_min`` per minute; ``mean_energy``: the time-averaged mechanical energy
    (J). Both use angles and velocities only, so they apply to a user's series too.

    Returns:
        ``name -> (n_movements,)`` arrays (one value per trial of the flattened batch).
    """
    body = traj.body
    th = traj.theta.reshape(-1, traj.num_steps)
    om = traj.omega.reshape(-1, traj.num_steps)
    tm = torch.as_tensor(body.theta_min, dtype=DTYPE).reshape(-1, 1)
    near = wrap_angle(th).abs() <= tm + 0.02
    turn = (torch.sign(om[:, 1:]) != torch.sign(om[:, :-1])) & near[:, 1:]
    minutes = traj.num_steps * traj.dt / 60.0
    mgl = torch.as_tensor(body.mass * body.gravity * body.length, dtype=DTYPE).reshape(-1, 1)
    ml2 = torch.as_tensor(body.mass * body.length**2, dtype=DTYPE).reshape(-1, 1)
    e = pendulum_energy(th, om, mgl, ml2)
    return {
        "hits_per_minute": (turn.sum(-1) / minutes).numpy().astype(np.float64),
        "mean_energy": e.mean(-1).numpy().astype(np.float64),
    }


def _pendulum_predictive(demo: Trajectory, table: LikelihoodTable, body: Pendulum):
    """``(draws, seed) -> {name: (n, ...)}``: simulated observables at latent draws,
    recorded through the demonstration's sensor as it was."""
    rec = table.info.get("sensor") or {}
    sensor = Sensor(demo.dt, rec.get("noise_sd", 0.0), rec.get("quantisation", 0.0))

    def predict(draws: Mapping[str, np.ndarray], seed: int) -> dict[str, np.ndarray]:
        n = len(next(iter(draws.values())))
        counts = _predicted_counts(table, draws, seed)
        params = {
            k: torch.as_tensor(np.asarray(draws[k]), dtype=DTYPE) for k in BODY_AXES if k in draws
        }
        sims = simulate(
            body.replace(**params) if params else body,
            EnergyController(torch.as_tensor(np.asarray(draws["G"]), dtype=DTYPE)),
            duration=demo.num_steps * demo.dt,
            dt=sensor.integration_step(),
            num_trials=1,
            seed=seed,
            backend=DEFAULT_BACKEND,
        )
        sims = sensor.observe(sims, seed=seed)
        return {
            **_count_variables(counts),
            **{k: v.reshape(n, 1) for k, v in observables(sims).items()},
        }

    return predict


def _predicted_counts(table: LikelihoodTable, draws: Mapping[str, np.ndarray], seed: int):
    """``(n, n_obs, M, M)`` transition counts drawn from the grid model at latent draws.

    The model runs unconditioned (``poutine.uncondition``): every swing is simulated, from
    one chain drawn per latent draw (:class:`~goalbayes.models.transition_rows
    .SharedChainSwings`), never returned as the observed value.
    """
    axes = table.axes
    n = len(next(iter(draws.values())))
    idx = {
        k: torch.as_tensor(_nearest(axes[k], np.asarray(draws[k])), dtype=torch.long) for k in axes
    }
    probs = {k: torch.ones(len(g), dtype=DTYPE) / len(g) for k, g in axes.items()}
    pyro.set_rng_seed(seed)
    pred = Predictive(
        poutine.uncondition(goal_model_grid),
        posterior_samples=idx,
        return_sites=[TRANSITIONS],
        parallel=True,
    )
    m = table.observation_counts.shape[-1]
    return pred(table, probs)[TRANSITIONS].reshape(n, table.n_obs, m, m).numpy()


def _count_variables(counts: np.ndarray) -> dict[str, np.ndarray]:
    """The transitions and their number of symbol changes (``(..., n_obs)``)."""
    return {
        TRANSITIONS: counts,
        "changes": counts.sum((-1, -2)) - np.trace(counts, axis1=-2, axis2=-1),
    }


def _nearest(grid: np.ndarray, x: np.ndarray) -> np.ndarray:
    i = np.clip(np.searchsorted(grid, x), 1, max(len(grid) - 1, 1))
    if len(grid) == 1:
        return np.zeros_like(x, dtype=np.int64)
    left = grid[i - 1]
    return np.where(np.abs(x - left) <= np.abs(grid[i] - x), i - 1, i)
