"""Pyro programs for goal inference, and :func:`infer_goal` (docs/design.md §1).

Generative story (model direction of docs/science.md §4.3). An actor with goal ``G`` (and,
optionally latent, a body: ``theta_min``, ``mass``, ``length``) produces a movement; the
observer cuts it into swings and sees each swing's transition counts ``H_n`` between the
symbols fitted on the demonstration::

    G          ~ prior_G                            uniform on the grid / Uniform(0, 0.9)
    [theta_min ~ prior, mass ~ prior, length ~ prior]             optional latent axes
    for n in plate("observations", n_swings):
        transitions[n] ~ TransitionRows(kappa(G) * p(G), row totals of H_n)   obs=H_n

``p(G)`` is the Markov chain of the imitator's mental simulations of goal ``G``, ``kappa``
the concentration that carries their Monte-Carlo noise and the serial dependence of the
symbols (the stated model, :mod:`goalbayes.models.goal_table`); each row of a swing is
Dirichlet-multinomial. Nothing is tempered by default.

Two programs share these sites: :func:`goal_model_grid` enumerates the grid (exact
posterior by :func:`~goalbayes.inference.enumerate_posterior`); :func:`goal_model` makes
the axes continuous and interpolates the concentrations between grid points (a documented
differentiable relaxation of the simulate-and-symbolise likelihood) for SVI and importance
sampling. Both are ordinary Pyro models: ``pyro.infer.Predictive`` draws the transition
counts of the prior and posterior predictive from them.

Pure: no I/O; imports only the engine.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from typing import Any

import numpy as np
import pyro
import pyro.distributions as dist
import torch
from pyro.infer import Predictive
from pyro.ops.indexing import Vindex

from goalbayes._validation import check_choice, check_int
from goalbayes.inference import (
    GoalPosterior,
    enumerate_posterior,
    importance_posterior,
    svi_posterior,
)
from goalbayes.models.body_table import build_body_table, one_movement
from goalbayes.models.goal_table import (
    BODY_AXES,
    DEFAULT_GOAL_MAX,
    LikelihoodTable,
    TransitionRows,
    build_likelihood_table,
    default_goal_grid,
    grid_sites,
    observe_transitions,
    swing_observations,
)
from goalbayes.models.irl import irl_posterior
from goalbayes.models.kinematic import (
    composite_model,
    composite_model_grid,
    kinematic_model,
    kinematic_model_grid,
)
from goalbayes.models.priors import ScaledBeta, check_prior, grid_prior_probs, support_bounds
from goalbayes.sim import (
    Body,
    EnergyController,
    Pendulum,
    Trajectory,
    one_trial,
    simulate,
    wrap_angle,
)
from goalbayes.sim import energy as pendulum_energy
from goalbayes.sim.sensor import Sensor, recording_check, resolve_sensor, warn_if_cannot_tell

__all__ = [
    "DEFAULT_GOAL_MAX",
    "LikelihoodTable",
    "ScaledBeta",
    "TransitionRows",
    "build_likelihood_table",
    "check_prior",
    "goal_model",
    "goal_model_grid",
    "infer_goal",
    "observables",
    "swing_observations",
]

DTYPE = torch.float64
ENGINES = ("grid", "svi", "importance")
MODELS = ("dof", "kinematic", "composite", "irl")
OBSERVATION_NAMES = {"dof": "transitions", "kinematic": "turning_points", "composite": "swings"}
OBSERVATION_SITE = "transitions"
#: Default refinement of the G grid for the turning-point models (see ``infer_goal``).
KINEMATIC_REFINE = 10


# --------------------------------------------------------------------------- programs
def goal_model_grid(table: LikelihoodTable, priors: Mapping[str, torch.Tensor]) -> None:
    """Grid model: each latent axis an enumerated Categorical over its grid indices.

    Sites: ``pyro.sample(name, Categorical(priors[name]))`` per axis (``infer`` carries
    ``enumerate="parallel"`` and the grid ``values``); in ``pyro.plate("observations",
    n_swings)`` the observed site ``"transitions"`` (``TransitionRows``, event ``(M, M)``).

    Args:
        table: The likelihood table (concentrations on the grid, observed counts).
        priors: ``name -> (n_a,)`` prior probabilities of every axis.
    """
    idx = grid_sites(table, priors)
    observe_transitions(table, Vindex(torch.as_tensor(table.concentration, dtype=DTYPE))[idx])


def goal_model(table: LikelihoodTable, priors: Mapping[str, dist.Distribution]) -> None:
    """Continuous model: every axis a continuous latent, the concentrations interpolated.

    Sites: ``pyro.sample(name, priors[name])`` per axis; the same observed site as
    :func:`goal_model_grid`, its concentrations the multilinear interpolation of the table.
    """
    values = {name: pyro.sample(name, priors[name]) for name in table.axes}
    observe_transitions(table, table.interpolate(values))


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


def _predictive_fn(demo: Trajectory, table: LikelihoodTable, body: Pendulum):
    """``(draws, seed) -> {name: (n, ...)}``: simulated observables at latent draws."""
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
            backend="numba",
        )
        sims = sensor.observe(sims, seed=seed)  # recorded as the demonstration was
        return {
            **_count_variables(counts),
            **{k: v.reshape(n, 1) for k, v in observables(sims).items()},
        }

    return predict


def _predicted_counts(table: LikelihoodTable, draws: Mapping[str, np.ndarray], seed: int):
    """``(n, n_obs, M, M)`` transition counts drawn from the grid model at latent draws."""
    axes = table.axes
    n = len(next(iter(draws.values())))
    idx = {
        k: torch.as_tensor(_nearest(axes[k], np.asarray(draws[k])), dtype=torch.long) for k in axes
    }
    probs = {k: torch.ones(len(g), dtype=DTYPE) / len(g) for k, g in axes.items()}
    pyro.set_rng_seed(seed)
    pred = Predictive(
        goal_model_grid, posterior_samples=idx, return_sites=[OBSERVATION_SITE], parallel=True
    )
    m = table.observation_counts.shape[-1]
    return pred(table, probs)[OBSERVATION_SITE].reshape(n, table.n_obs, m, m).numpy()


def _count_variables(counts: np.ndarray) -> dict[str, np.ndarray]:
    """The transitions and their number of symbol changes (``(..., n_obs)``)."""
    return {
        OBSERVATION_SITE: counts,
        "changes": counts.sum((-1, -2)) - np.trace(counts, axis1=-2, axis2=-1),
    }


def _nearest(grid: np.ndarray, x: np.ndarray) -> np.ndarray:
    i = np.clip(np.searchsorted(grid, x), 1, max(len(grid) - 1, 1))
    if len(grid) == 1:
        return np.zeros_like(x, dtype=np.int64)
    left = grid[i - 1]
    return np.where(np.abs(x - left) <= np.abs(grid[i] - x), i - 1, i)


# --------------------------------------------------------------------------- infer_goal
def infer_goal(
    demonstration: Trajectory,
    *,
    body: Pendulum | None = None,
    model: str | Callable[..., Any] = "dof",
    prior: Any = None,
    engine: str = "grid",
    grid: Mapping[str, Sequence[float]] | Sequence[float] | None = None,
    num_samples: int = 2000,
    seed: int = 0,
    table: LikelihoodTable | None = None,
    svi_steps: int = 600,
    trial: int | None = None,
    refine: int | None = None,
    sensor: Any = "estimate",
    **table_kwargs: Any,
) -> GoalPosterior:
    """Posterior over the goal G (and latent body axes) behind a demonstration.

    Args:
        demonstration: One observed movement (a one-trial Trajectory, transient dropped;
            see :mod:`goalbayes.sim.io` for a user's angle series). A trajectory with
            several trials is refused unless ``trial`` picks one.
        body: The imitator's pendulum; ``None``: the demonstration's own (same-pendulum
            condition). Any other body of the :class:`goalbayes.sim.Body` protocol (e.g.
            :class:`goalbayes.sim.TwoLinkArm`, :class:`goalbayes.sim.PendulumBody`) takes the
            DoF model only: its table is
            :func:`~goalbayes.models.body_table.build_body_table`'s (``table_kwargs`` go
            there; ``grid`` is the goal grid, default :meth:`Body.default_goals`), and
            ``prob_infeasible()`` is the mass of the goals :meth:`Body.is_infeasible` flags.
        model: ``"dof"`` (the DoF-dynamics goal model of this module, the default;
            ``"default"`` is accepted as its old name), ``"kinematic"`` (turning points of
            the swings) or ``"composite"`` (both observations of the same swings), see
            :mod:`goalbayes.models.kinematic` (these two add the barrier ``theta_min`` to
            the default grid); ``"irl"``, the Bayesian IRL model of
            :mod:`goalbayes.models.irl` (grid engine only; ``table_kwargs`` go to
            :func:`~goalbayes.models.irl.goal_log_likelihood`, e.g. ``tiles=(32, 32)``);
            or a user's Pyro program, called as ``model(demonstration, **table_kwargs)``,
            that follows this convention: its goal latent is the site ``"G"`` (other
            latents are allowed and are kept as atoms); its observations are observed
            sites (``pyro.sample(..., obs=...)`` or ``pyro.factor``) inside
            ``pyro.plate(goalbayes.inference.OBS_PLATE, n_obs)`` (``"observations"``, at
            plate dim -1), whose per-element log-probabilities are the per-observation
            log-likelihoods of LOO; for ``engine="grid"`` every latent is discrete and
            enumerable (``infer={"enumerate": "parallel", "values": grid}`` gives the grid
            values), for ``"svi"`` / ``"importance"`` continuous (``"svi"``: a
            likelihood differentiable in them). The program holds its own priors and
            grid, so ``prior``, ``grid`` and ``table`` are refused with it.
        prior: Prior of G: ``None``/``"uniform"``, a distribution (see
            :func:`~goalbayes.models.priors.check_prior`), or ``name -> prior``.
        engine: ``"grid"`` (exact enumeration), ``"svi"`` or ``"importance"``.
        grid: The grid of G, or ``name -> grid`` (e.g. ``{"G": ..., "theta_min": ...}``
            makes theta_min latent too); default ``0, 0.05, ..., 0.9``. With a prior and
            no grid, the default grid is restricted to the prior's support.
        num_samples: Posterior samples of the svi/importance engines (>= 1).
        seed: Seed of the candidates and of the sampling engines.
        table: A precomputed :class:`LikelihoodTable` (skips simulation).
        svi_steps: SVI optimisation steps (>= 1).
        trial: Which trial of a multi-trial demonstration to use.
        refine: Grid engine: enumerate the table refined ``refine`` times along G
            (:meth:`~goalbayes.models.goal_table.LikelihoodTable.refine`, a quadrature of
            the continuous model). ``None``: 10 for ``"kinematic"`` / ``"composite"``
            (a swing's turning point locates G to a few mrad, so on the 0.05-rad grid an
            off-grid goal collapsed onto its nearest grid point, its 90 % interval one
            point wide) and 1 for ``"dof"``.
        sensor: The demonstration's sensor, through which the candidates are observed
            (:mod:`goalbayes.sim.sensor`): ``"estimate"`` (the default: estimated from the
            demonstration, :func:`~goalbayes.sim.sensor.estimate_sensor`), ``None`` (the
            identity) or a :class:`~goalbayes.sim.sensor.Sensor`. Pendulum DoF-family
            models only (ignored with ``table``, which was built with its own; a body of
            another kind takes ``"estimate"``/``None``, both the identity). Recorded in
            ``posterior.settings["sensor"]``; a recording whose sides the sensor leaves
            indistinguishable warns (:class:`~goalbayes.sim.sensor.SensorWarning`).
        **table_kwargs: Passed to :func:`build_likelihood_table` (num_trials,
            embedding_lags, duration, tempering, ...).

    Returns:
        A :class:`~goalbayes.inference.GoalPosterior` over G (and the other axes), with
        ``prob_infeasible()`` = P(G < theta_min) and a predictive simulator for arviz.

    Raises:
        ValueError: for an unknown engine, model or prior name, a bad prior or grid, a
            multi-trial or NaN demonstration, or non-positive sample/step counts.
    """
    check_choice("engine", engine, ENGINES, caller="infer_goal")
    if not callable(model):
        model = "dof" if model == "default" else model
        check_choice("model", model, MODELS, caller="infer_goal")
    num_samples = check_int("num_samples", num_samples, min=1, caller="infer_goal")
    svi_steps = check_int("svi_steps", svi_steps, min=1, caller="infer_goal")
    if body is not None and not isinstance(body, Pendulum):
        if sensor not in (None, "estimate"):
            raise ValueError("sensor= applies to a pendulum's angle; use sensor=None here")
        return _infer_body_goal(
            demonstration, body, model, prior, engine, grid, num_samples, svi_steps, seed,
            table, trial, refine, table_kwargs,
        )  # fmt: skip
    demonstration = one_trial(demonstration, trial, what="demonstration")
    if callable(model) or model == "irl":
        name = "irl" if model == "irl" else getattr(model, "__name__", "user model")
        given = {"table": table}
        given |= {"prior": prior, "grid": grid} if callable(model) else {"body": body}
        refused = sorted(k for k, v in given.items() if v is not None)
        if refused:
            raise ValueError(f"model {name!r} does not take {', '.join(refused)}")
    if model == "irl":
        if engine != "grid":
            raise ValueError(
                f"model 'irl' needs engine='grid' (discrete nuisance latents, a tabulated "
                f"likelihood), got {engine!r}"
            )
        if isinstance(grid, Mapping) and set(grid) - {"G"}:
            raise ValueError("model 'irl' has only the latent axis G")
        g = _goal_axes(grid, prior)["G"]
        p = None if prior is None else grid_prior_probs(check_prior(prior, "G", g), "G", g)
        return irl_posterior(demonstration, g, prior=p, seed=seed, **table_kwargs)
    if callable(model):
        return _infer_user_model(
            model, demonstration, body, engine, num_samples, svi_steps, seed, table_kwargs
        )
    priors_in: dict[str, Any] = dict(prior) if isinstance(prior, Mapping) else {"G": prior}
    axes = _goal_axes(grid, priors_in.get("G"))
    imitator = demonstration.body if body is None else body
    if grid is None and model != "dof" and table is None:
        # the turning point changes qualitatively at the barrier: make it a grid point
        axes["G"] = with_barrier(axes["G"], float(imitator.theta_min))
    unknown = sorted(set(priors_in) - set(axes) - set(BODY_AXES))
    if unknown:
        raise ValueError(f"priors given for unknown axes {unknown}")
    for k in priors_in:
        if k not in axes:
            raise ValueError(f"a prior of {k} needs a grid for {k} (grid={{'{k}': ...}})")
    if table is None:
        seen, record = resolve_sensor(sensor, demonstration)
        table = build_likelihood_table(
            demonstration, body=body, axes=axes, seed=seed, sensor=seen, **table_kwargs
        )
        table.info["sensor"] = record
    if refine is None:
        refine = 1 if model == "dof" or engine != "grid" else KINEMATIC_REFINE
    refine = check_int("refine", refine, min=1, caller="infer_goal")
    if refine > 1:
        table = table.refine(refine)
    priors = {name: check_prior(priors_in.get(name), name, g) for name, g in table.axes.items()}
    programs = {
        "dof": (goal_model_grid, goal_model),
        "kinematic": (kinematic_model_grid, kinematic_model),
        "composite": (composite_model_grid, composite_model),
    }[model]
    if engine == "grid":
        probs = {name: grid_prior_probs(priors[name], name, g) for name, g in table.axes.items()}
        post = enumerate_posterior(programs[0], table, probs, target="G")
        # the DoF plate's terms are the Polya-urn sequence (they sum to the exact joint);
        # exact LOO needs each swing given all the others, which the table holds
        hit, apex = (table.tempering * x for x in table.kinematic.log_lik_parts())
        parts = {"transitions": table.tempered(), "hit": hit, "apex": apex}
        used = {"dof": ["transitions"], "kinematic": ["hit", "apex"]}
        used["composite"] = used["dof"] + used["kinematic"]
        post.site_log_lik = {k: parts[k].reshape(-1, table.n_obs) for k in used[model]}
        post.log_lik = sum(post.site_log_lik.values())
    else:
        for name, p in priors.items():
            if isinstance(p, torch.distributions.Categorical):
                raise ValueError(
                    f"engine {engine!r} needs continuous priors; {name} has a Categorical one "
                    f"(use engine='grid')"
                )
        run = svi_posterior if engine == "svi" else importance_posterior
        extra = {"num_steps": svi_steps} if engine == "svi" else {}
        post = run(
            programs[1], table, priors, num_samples=num_samples, seed=seed, target="G", **extra
        )
    post.constant_data.update({f"grid_{k}": v for k, v in table.axes.items()})
    post.constant_data["variance_inflation"] = np.asarray(table.info["variance_inflation"])
    post.settings.update(
        {"engine": engine, "model": model, "tempering": table.tempering}
        | {"observation_site": OBSERVATION_NAMES[model]}
        | {k: v for k, v in table.info.items() if k != "variance_inflation"}
    )
    tm = float(imitator.theta_min)
    post.infeasible = lambda v: np.asarray(v["G"]) < np.asarray(v.get("theta_min", tm)) - 1e-9
    if list(table.axes) == ["G"]:  # can this recording tell the sides apart? (sensor.py)
        check = recording_check(
            table.concentration, table.axes["G"], tm, table.observation_counts, seed=seed
        )
        post.settings["recording_check"] = check
        prior_below = float(post.prior_weights[post.infeasible(post.prior_values)].sum())
        warn_if_cannot_tell(post.prob_infeasible(), check, table.info.get("sensor"), prior_below)
    counts = table.observation_counts
    post.observed = {
        OBSERVATION_SITE: counts,
        "changes": counts.sum((-1, -2)) - np.trace(counts, axis1=-2, axis2=-1),
        **{k: v.reshape(1) for k, v in observables(demonstration).items()},
    }
    if model != "dof":
        post.observed |= {"apex": table.kinematic.apex, "hit": table.kinematic.hit.astype(np.int64)}
    post.predictive = _predictive_fn(demonstration, table, imitator)
    return post


def _infer_body_goal(
    demonstration: Any,
    body: Body,
    model: str | Callable[..., Any],
    prior: Any,
    engine: str,
    grid: Mapping[str, Sequence[float]] | Sequence[float] | None,
    num_samples: int,
    svi_steps: int,
    seed: int,
    table: LikelihoodTable | None,
    trial: int | None,
    refine: int | None,
    table_kwargs: Mapping[str, Any],
) -> GoalPosterior:
    """The DoF goal model of any :class:`~goalbayes.sim.Body` (see :func:`infer_goal`).

    The table is :func:`~goalbayes.models.body_table.build_body_table`'s (candidates from
    the body's batched simulation over its goal grid); the programs are the pendulum's
    (:func:`goal_model_grid`, :func:`goal_model`); ``prob_infeasible()`` is the posterior
    mass of the goals :meth:`Body.is_infeasible` flags.
    """
    if not isinstance(body, Body):
        raise ValueError(
            f"body must be a Pendulum or follow goalbayes.sim.Body; got {type(body).__name__}"
        )
    name = model if isinstance(model, str) else getattr(model, "__name__", "user model")
    if name != "dof":
        raise ValueError(
            f"model {name!r} is written for the pendulum; a {type(body).__name__} takes model='dof'"
        )
    if refine not in (None, 1):
        raise ValueError("refine is for the pendulum's turning-point models; use refine=None")
    if isinstance(grid, Mapping):
        if set(grid) - {"G"}:
            raise ValueError(f"a {type(body).__name__} has only the latent axis G")
        grid = grid.get("G")
    prior_g = prior.get("G") if isinstance(prior, Mapping) else prior
    if isinstance(prior, Mapping) and set(prior) - {"G"}:
        raise ValueError(f"a {type(body).__name__} has only the latent axis G")
    demonstration = one_movement(demonstration, trial)
    if table is None:
        table = build_body_table(demonstration, body, goals=grid, seed=seed, **table_kwargs)
    elif list(table.axes) != ["G"]:
        raise ValueError("the table of a body must have the one axis G")
    g = table.axes["G"]
    p = check_prior(prior_g, "G", g)
    if engine == "grid":
        post = enumerate_posterior(
            goal_model_grid, table, {"G": grid_prior_probs(p, "G", g)}, target="G"
        )
        post.site_log_lik = {OBSERVATION_SITE: table.tempered().reshape(-1, table.n_obs)}
        post.log_lik = post.site_log_lik[OBSERVATION_SITE]
    else:
        if isinstance(p, torch.distributions.Categorical):
            raise ValueError(f"engine {engine!r} needs a continuous prior of G")
        run = svi_posterior if engine == "svi" else importance_posterior
        extra = {"num_steps": svi_steps} if engine == "svi" else {}
        post = run(
            goal_model, table, {"G": p}, num_samples=num_samples, seed=seed, target="G", **extra
        )
    post.constant_data.update({"grid_G": g})
    post.constant_data["variance_inflation"] = np.asarray(table.info["variance_inflation"])
    post.settings.update(
        {"engine": engine, "model": "dof", "tempering": table.tempering}
        | {"observation_site": OBSERVATION_NAMES["dof"]}
        | {k: v for k, v in table.info.items() if k != "variance_inflation"}
    )

    def infeasible(values: Mapping[str, np.ndarray]) -> np.ndarray:
        goals = torch.as_tensor(np.asarray(values["G"], dtype=np.float64))
        return np.asarray(body.is_infeasible(goals), dtype=bool)

    post.infeasible = infeasible
    post.observed = _count_variables(table.observation_counts)
    post.predictive = lambda draws, s: _count_variables(_predicted_counts(table, draws, s))
    return post


def _infer_user_model(
    program: Callable[..., Any],
    demonstration: Trajectory,
    body: Pendulum | None,
    engine: str,
    num_samples: int,
    svi_steps: int,
    seed: int,
    kwargs: Mapping[str, Any],
) -> GoalPosterior:
    """A user's Pyro program (see :func:`infer_goal`) through the requested engine."""
    if engine == "grid":
        post = enumerate_posterior(program, demonstration, target="G", **kwargs)
    elif engine == "svi":
        post = svi_posterior(
            program, demonstration, num_steps=svi_steps, num_samples=num_samples,
            seed=seed, target="G", **kwargs,
        )  # fmt: skip
    else:
        post = importance_posterior(
            program, demonstration, num_samples=num_samples, seed=seed, target="G", **kwargs
        )
    tm = float((demonstration.body if body is None else body).theta_min)
    post.infeasible = lambda v: np.asarray(v["G"]) < np.asarray(v.get("theta_min", tm)) - 1e-9
    post.settings.update(engine=engine, model=getattr(program, "__name__", "user model"))
    return post


def _goal_axes(grid, prior_g) -> dict[str, np.ndarray]:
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
        lo, hi = support_bounds(prior_g)
        g = axes["G"]
        keep = (g >= (-np.inf if lo is None else lo) - 1e-9) & (
            g <= (np.inf if hi is None else hi) + 1e-9
        )
        if keep.any():
            axes["G"] = axes["G"][keep]
    return axes


def with_barrier(goals: np.ndarray, theta_min: float) -> np.ndarray:
    """The goal grid with the barrier ``theta_min`` added (if inside it and not on it)."""
    g = np.asarray(goals, dtype=np.float64)
    if g[0] < theta_min < g[-1] and not np.isclose(g, theta_min, atol=1e-9).any():
        g = np.sort(np.append(g, theta_min))
    return g


def bound_probability(posterior: GoalPosterior, theta_min: float) -> float:
    """``P(G < theta_min | demo)`` (strict: a grid point at the bound counts as >=)."""
    return posterior.prob_below(theta_min - 1e-9)
