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
    DEFAULT_DISPERSION,
    DEFAULT_GOAL_MAX,
    LikelihoodTable,
    TransitionRows,
    build_likelihood_table,
    chain_concentration,
    swing_observations,
)
from goalbayes.models.inputs import Request, observables, with_barrier
from goalbayes.models.priors import ScaledBeta, check_prior
from goalbayes.models.programs import goal_model, goal_model_grid
from goalbayes.models.registry import GOAL_MODELS, MODELS, GoalModel, user_model
from goalbayes.names import ENGINES
from goalbayes.sim import Body, Pendulum, Trajectory, one_trial
from goalbayes.sim.io import check_infer_arguments
from goalbayes.sim.sensor import CONFIDENT, dm_scores, recording_check, warn_if_cannot_tell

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
    sensor: Any = "estimate",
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
        sensor: The demonstration's sensor, through which the candidates are observed
            (:mod:`goalbayes.sim.sensor`): ``"estimate"`` (the default: estimated from the
            demonstration, :func:`~goalbayes.sim.sensor.estimate_sensor`), ``None`` (the
            identity) or a :class:`~goalbayes.sim.sensor.Sensor`. The pendulum's table
            models only (ignored with ``table``, which was built with its own; a body of
            another kind takes ``"estimate"``/``None``, both the identity). Recorded in
            ``posterior.settings["sensor"]``; a recording whose sides the sensor leaves
            indistinguishable warns (:class:`~goalbayes.sim.sensor.SensorWarning`).
        progress: tqdm bars for the table build (its stages) and the SVI steps; ``None``:
            on when stderr is a terminal, ``False``: off.
        **table_kwargs: Passed to :func:`build_likelihood_table` (num_trials,
            embedding_lags, duration, tempering, ...), e.g. ``body_invariance="none"``:
            the plain method for an imitator whose body differs from the demonstrator's,
            which by default uses the different-body measures
            (:mod:`goalbayes.models.other_body`; ``settings["body_invariance"]``); a keyword
            it does not take is refused here, with the closest valid one.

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
        sensor=sensor,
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
    post = GoalPosterior.from_engine(
        result,
        site_log_lik=inputs.site_log_lik,
        observed=inputs.observed,
        predictive=inputs.predictive,
        infeasible=inputs.infeasible,
        settings=declared | dict(inputs.settings),
        constant_data=inputs.constant_data,
    )
    if kind == "pendulum" and inputs.args and isinstance(inputs.args[0], LikelihoodTable):
        _check_recording(post, inputs.args[0], seed)
    return post


def _check_recording(post: GoalPosterior, table: LikelihoodTable, seed: int) -> None:
    """Can this recording tell the sides apart? Records the check and warns if not
    (:func:`table_check`, docs/science.md §4.6)."""
    if list(table.axes) != ["G"]:
        return
    check = table_check(table, seed)
    post.settings["recording_check"] = check
    prior_below = float(post.prior_weights[post.infeasible(post.prior_values)].sum())
    warn_if_cannot_tell(post.prob_infeasible(), check, table.info.get("sensor"), prior_below)


def table_check(table: LikelihoodTable, seed: int) -> dict[str, float]:
    """The recording check of a pendulum's table over ``G``: both checks, ``power`` the least.

    :func:`~goalbayes.sim.sensor.recording_check` (synthetic demonstrations from the
    table's own model: the sensor and the recording's length) and :func:`holdout_check`
    (held-out candidate trials: also the table's own sampling error). ``power`` is the
    smaller of the two checks' powers; an empty dict when the grid has goals on one side
    of the barrier only.
    """
    tm = float(table.info.get("body", {}).get("theta_min", 0.0))
    check = recording_check(
        table.concentration, table.axes["G"], tm, table.observation_counts, seed=seed
    )
    if check:
        held = holdout_check(table, tm)
        check |= held
        if held:
            check["power"] = min(check["power"], held["holdout_power"])
    return check


def holdout_check(table: LikelihoodTable, theta_min: float) -> dict[str, float]:
    """The recording check with the table's own sampling error: candidates held out.

    :func:`~goalbayes.sim.sensor.recording_check` draws its synthetic demonstrations from
    the table's concentrations, so it takes the table's chains for the truth: with few
    candidates per goal, differences between the sides that are only the candidates'
    Monte-Carlo noise look like evidence, and its power is optimistic. Here each candidate
    trial ``t`` in turn is a demonstration of known goal: the table is made again from
    the other trials (the same effective counts, pooling over goals and pseudocount as
    :func:`~goalbayes.models.goal_table.assemble_table`), and trial ``t``'s counts at the
    grid's smallest goal (goal-failed) and at its first goal at or above the barrier
    (goal-achieved) are scored on it (uniform prior, the shared-chain likelihood of their
    totals). Nothing is simulated; a held-out trial is a real draw of the imitator's
    movement, so the table's sampling error enters as it does for the demonstration.

    Args:
        table: A pendulum's table over ``G`` alone, with its ``trial_counts``.
        theta_min: The barrier.

    Returns:
        ``{"holdout_power_failed", "holdout_power_achieved", "holdout_power",
        "holdout_wrong", "holdout_trials"}``: the fractions of held-out trials with a
        confident right side (P >= :data:`~goalbayes.sim.sensor.CONFIDENT`), the smaller
        of the two, the fraction with a confident wrong side, and the number of trials;
        an empty dict without trial counts, with fewer than 2 trials or goals on one side
        only.
    """
    c = table.trial_counts
    g = np.asarray(table.axes["G"], dtype=np.float64)
    below = g < theta_min - 1e-9
    if c is None or c.ndim != 4 or c.shape[1] < 2 or not below.any() or below.all():
        return {}
    pseudo = float(table.info["pseudocount"])
    bandwidth = table.info.get("goal_bandwidth")
    dispersion = table.info.get("dispersion_model", DEFAULT_DISPERSION)
    kinds = np.array([0, int(np.flatnonzero(~below)[0])])
    p_below = np.empty((c.shape[1], 2))
    for t in range(c.shape[1]):
        conc = chain_concentration(
            np.delete(c, t, axis=1), g, below, pseudo,
            goal_bandwidth=bandwidth, dispersion=dispersion,
        )[0]  # fmt: skip
        ll = dm_scores(conc, c[kinds, t])  # (2, n_G)
        w = np.exp(ll - ll.max(-1, keepdims=True))
        p_below[t] = (w * below).sum(-1) / w.sum(-1)
    right = np.stack([p_below[:, 0] >= CONFIDENT, p_below[:, 1] <= 1 - CONFIDENT], 1)
    wrong = np.stack([p_below[:, 0] <= 1 - CONFIDENT, p_below[:, 1] >= CONFIDENT], 1)
    out = {
        "holdout_power_failed": float(right[:, 0].mean()),
        "holdout_power_achieved": float(right[:, 1].mean()),
        "holdout_wrong": float(wrong.mean()),
        "holdout_trials": int(c.shape[1]),
    }
    out["holdout_power"] = min(out["holdout_power_failed"], out["holdout_power_achieved"])
    return out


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
