"""Goal inference: :func:`infer_goal`, the one path through every model (docs/design.md §1).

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

The programs (:mod:`goalbayes.models.programs`: :func:`goal_model_grid` enumerates the
grid, :func:`goal_model` makes the axes continuous and interpolates the concentrations)
are ordinary Pyro models: ``pyro.infer.Predictive`` draws the transition counts of the
prior and posterior predictive from them. Every model, named or a user's program, is one
declaration of :mod:`goalbayes.models.registry`; :func:`infer_goal` looks it up, asks its
builder for the inputs of the body at hand (:mod:`goalbayes.models.inputs`), runs the
engine once (:func:`~goalbayes.inference.run_engine`) and assembles the complete
:class:`~goalbayes.inference.GoalPosterior` once
(:meth:`~goalbayes.inference.GoalPosterior.from_engine`).

Pure: no I/O; imports only the engine.
"""

from __future__ import annotations

import difflib
import inspect
import sys
import warnings
from collections.abc import Callable, Mapping, Sequence
from typing import Any

import numpy as np

from goalbayes._validation import check_choice, check_int
from goalbayes.diagnostics import OBSERVATION_HASH, series_hash
from goalbayes.inference import GoalPosterior, run_engine
from goalbayes.models.body_table import build_body_table, one_movement
from goalbayes.models.goal_table import (
    DEFAULT_GOAL_MAX,
    LikelihoodTable,
    TransitionRows,
    build_likelihood_table,
    swing_observations,
)
from goalbayes.models.inputs import Request, observables, with_barrier
from goalbayes.models.priors import ScaledBeta, check_prior
from goalbayes.models.programs import goal_model, goal_model_grid
from goalbayes.models.registry import GOAL_MODELS, MODELS, GoalModel, user_model
from goalbayes.names import ENGINES
from goalbayes.sim import Body, Pendulum, Trajectory, one_trial
from goalbayes.sim.io import check_infer_arguments

__all__ = [
    "DEFAULT_GOAL_MAX",
    "ENGINES",
    "MODELS",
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
    "with_barrier",
]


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
    progress: bool | None = None,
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
        model: A name of :data:`~goalbayes.models.registry.MODELS`: ``"dof"`` (the
            DoF-dynamics goal model of this module, the default; the old name
            ``"default"`` still works with a ``FutureWarning``), ``"kinematic"`` (turning points of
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
            the continuous model). ``None``: the model's declared ``refine``
            (:class:`~goalbayes.models.registry.GoalModel`): 10 for ``"kinematic"`` /
            ``"composite"`` (a swing's turning point locates G to a few mrad, so on the
            0.05-rad grid an off-grid goal collapsed onto its nearest grid point, its 90 %
            interval one point wide) and 1 for ``"dof"``.
        progress: tqdm bars for the table build (its stages) and the SVI steps; ``None``:
            on when stderr is a terminal, ``False``: off.
        **table_kwargs: Passed to :func:`build_likelihood_table` (num_trials,
            embedding_lags, duration, tempering, ...); a keyword it does not take is
            refused here, with the closest valid one.

    Returns:
        A :class:`~goalbayes.inference.GoalPosterior` over G (and the other axes), with
        ``prob_infeasible()`` = P(G < theta_min) and a predictive simulator for arviz.

    Raises:
        ValueError: for an unknown engine, model or prior name, a bad prior or grid, a
            multi-trial or NaN demonstration, non-positive sample/step counts, or a model
            that does not support the body or the engine.
    """
    check_infer_arguments(
        demonstration, engine=engine, grid=grid, num_samples=num_samples, svi_steps=svi_steps,
        seed=seed, table_kwargs=table_kwargs, engines=ENGINES, body=body,
    )  # fmt: skip
    spec = _declaration(model)
    check_choice("engine", engine, ENGINES, caller="infer_goal")
    num_samples = check_int("num_samples", num_samples, min=1, caller="infer_goal")
    svi_steps = check_int("svi_steps", svi_steps, min=1, caller="infer_goal")
    kind = _body_kind(body)
    _check_keywords(table_kwargs, spec.name, kind)
    pick = one_trial if kind == "pendulum" else one_movement  # a pendulum's: a Trajectory
    request = Request(
        demonstration=pick(demonstration, trial, what="demonstration"),
        body=body,
        prior=prior,
        grid=grid,
        table=table,
        seed=seed,
        engine=engine,
        refine=refine,
        options=table_kwargs,
        progress=progress,
    )
    program = spec.program(engine)
    inputs = spec.inputs(kind, request)
    result = run_engine(
        engine,
        program,
        inputs.args,
        inputs.kwargs,
        target="G",
        num_samples=num_samples,
        num_steps=svi_steps,
        seed=seed,
        progress=_on(progress),
    )
    declared = {"engine": engine, "model": spec.name}
    declared[OBSERVATION_HASH] = _series_hash(request.demonstration)
    if spec.observation is not None:
        declared["observation_site"] = spec.observation
    return GoalPosterior.from_engine(
        result,
        site_log_lik=inputs.site_log_lik,
        observed=inputs.observed,
        predictive=inputs.predictive,
        infeasible=inputs.infeasible,
        settings=declared | dict(inputs.settings),
        constant_data=inputs.constant_data,
    )


def _declaration(model: str | Callable[..., Any]) -> GoalModel:
    """The registry's declaration of a model name, or a user's program's."""
    if callable(model):
        return user_model(model)
    if model == "default":
        warnings.warn(
            "infer_goal(model='default') is deprecated; use model='dof'",
            FutureWarning,
            stacklevel=3,
        )
        model = "dof"
    check_choice("model", model, MODELS, caller="infer_goal")
    return GOAL_MODELS[model]


def _body_kind(body: Any) -> str:
    """``"pendulum"`` for ``None`` or a :class:`Pendulum`, ``"body"`` for any other
    :class:`~goalbayes.sim.Body` (see :data:`~goalbayes.models.registry.BODY_KINDS`)."""
    if body is None or isinstance(body, Pendulum):
        return "pendulum"
    if not isinstance(body, Body):
        raise ValueError(
            f"body must be a Pendulum or follow goalbayes.sim.Body; got {type(body).__name__}"
        )
    return "body"


def _on(progress: bool | None) -> bool:
    """``progress``, its default (``None``) meaning: stderr is a terminal."""
    if progress is None:
        return bool(getattr(sys.stderr, "isatty", None) and sys.stderr.isatty())
    return bool(progress)


def _series_hash(demonstration: Any) -> str:
    """The hash of the raw observed series (times and angles, or joint angles)."""
    states = getattr(demonstration, "theta", None)
    if states is None:
        states = getattr(demonstration, "q", None)
    return series_hash(np.asarray(demonstration.time), np.asarray(states))


#: infer_goal's own keywords (beside the demonstration), for the misspelling message.
_OWN_KEYWORDS = (
    "body", "model", "prior", "engine", "grid", "num_samples", "seed", "table", "svi_steps",
    "trial", "refine", "progress",
)  # fmt: skip


def _check_keywords(kwargs: Mapping[str, Any], model: str, kind: str) -> None:
    """Refuse a keyword that neither infer_goal nor the table builder it goes to takes,
    naming infer_goal and the closest valid keyword (``num_trail`` -> ``num_trials``)."""
    if not kwargs or model not in MODELS or model == "irl":
        return  # a user's program and the IRL model take their own keywords
    builder = build_likelihood_table if kind == "pendulum" else build_body_table
    params = inspect.signature(builder).parameters
    taken = [k for k, p in params.items() if p.kind is p.KEYWORD_ONLY]
    fixed = {"body", "axes", "seed", "progress", "goals"}
    valid = [*_OWN_KEYWORDS, *(k for k in taken if k not in fixed)]
    for key in kwargs:
        if key in valid:
            continue
        close = difflib.get_close_matches(key, valid, n=1)
        hint = f"did you mean {close[0]!r}? " if close else ""
        table_keys = ", ".join(valid[len(_OWN_KEYWORDS) :])
        raise TypeError(
            f"infer_goal() got an unexpected keyword {key!r}; {hint}it takes "
            f"{', '.join(_OWN_KEYWORDS)} and the table's {table_keys}"
        )
