"""Bayesian inverse reinforcement learning over a goal angle (the comparison model).

A Boltzmann-rational demonstrator on the tile-coded pendulum MDP of
:mod:`goalbayes.irl.pendulum_mdp` (the barrier included in the dynamics), whose reward is one of a
family parameterised by a goal angle ``G``::

    G            ~ Categorical(prior over the grid)           site "G"
    beta         ~ Categorical(uniform over rationalities)    site "rationality"
    lambda       ~ Categorical(uniform over action priors)    site "action_prior"
    for each observed pair (s_k, a_k):
        a_k | s_k ~ pi(a | s) propto exp(beta Q*_G(s, a) - lambda u(a))
                                                               factor "policy_likelihood"

* Reward ``r_G(theta, omega) = exp(kappa (cos(|theta| - G) - 1)) exp(-omega^2 / (2 s^2))``
  at the tile centres: peaked at rest (``omega = 0``) at ``|theta| = G``; symmetric in the
  sign of the angle because the energy controller behind the demonstrations is. Each
  column is scaled so that its maximum over the feasible tiles (centre outside
  ``[-theta_min, theta_min]``) is 1: a goal inside the infeasible region is represented by
  its attainable part, like the agent would experience it.
* ``Q*_G`` is the optimal discounted action value of ``r_G`` on the MDP
  (:func:`goalbayes.irl.boltzmann_log_policy`), ``u(a) = (a / max|a|)^2``. The term
  ``-lambda u(a)`` is a zero-centred Gaussian prior on the torque (KL-regularised
  Boltzmann rationality); ``lambda = 0`` is the classic Boltzmann model of Ramachandran &
  Amir (2007).
* ``beta`` and ``lambda`` are nuisance parameters marginalised on grids (a float fixes
  one). The reward scale and ``beta`` are confounded, and the demonstrator's small
  proportional torques are far from bang-bang, so fixing them lets arbitrary choices
  decide the answer; marginalising them makes the posterior over ``G`` depend only on
  how well each goal's *action preferences* explain the observed actions.
* Observations: the sampled states (every ``every`` simulator steps) in their tiles and
  the control torque averaged over the following ``every`` steps, rounded to the nearest
  action level (:func:`goalbayes.irl.observed_state_actions`).

The posterior is exact: every latent is a finite grid. ``infer_goal(demo, model="irl")``
(the registry's declaration, :mod:`goalbayes.models.registry`, with :func:`irl_inputs`)
enumerates the Pyro program :func:`irl_model_grid`, whose factor sits in the observation
plate (one term per state-action pair, for exact LOO), and returns the one posterior class
of every model, :class:`~goalbayes.inference.GoalPosterior`.

Deprecated (a ``FutureWarning``; use ``infer_goal(demo, model="irl")``):
:func:`irl_goal_posterior`, which sums the table of log-likelihoods directly into the older
:class:`IRLGoalPosterior`, and :func:`enumerated_goal_posterior`, which enumerates
:func:`bayesian_irl_model`; both remain independent routes to the same numbers (tested).

Pure: no I/O; imports only the engine.
"""

from __future__ import annotations

import warnings
from collections.abc import Mapping
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
import pyro
import pyro.distributions as dist
import torch
from pyro import poutine
from pyro.infer import config_enumerate
from pyro.ops.indexing import Vindex

from goalbayes._validation import check_real
from goalbayes.inference import OBS_PLATE, InfeasibleGoals
from goalbayes.irl import (
    TabularMDP,
    TileCoding,
    boltzmann_log_policy,
    demonstration_mdp,
    observed_state_actions,
)
from goalbayes.models.inputs import ModelInputs, Request, goal_axes
from goalbayes.models.priors import check_prior, grid_prior_probs
from goalbayes.sim import Trajectory

if TYPE_CHECKING:
    from goalbayes.models.registry import GoalModel

__all__ = [
    "DEFAULT_ACTION_PRIOR",
    "DEFAULT_GRID",
    "DEFAULT_RATIONALITY",
    "IRLGoalPosterior",
    "IRLEvidence",
    "bayesian_irl_model",
    "enumerated_goal_posterior",
    "goal_log_likelihood",
    "goal_reward",
    "irl_goal_posterior",
    "irl_inputs",
    "irl_model_grid",
    "pairs_log_likelihood",
    "policy_log_probs",
]

#: The paper's candidate goals ``0, 0.05, ..., 0.9`` (Fig. 10).
DEFAULT_GRID: tuple[float, ...] = tuple(round(0.05 * i, 2) for i in range(19))
#: Rationalities ``beta`` (per unit of the normalised reward), log-spaced.
DEFAULT_RATIONALITY: tuple[float, ...] = tuple(float(b) for b in np.geomspace(0.1, 1000.0, 9))
#: Action-prior strengths ``lambda`` (0: none), log-spaced otherwise.
DEFAULT_ACTION_PRIOR: tuple[float, ...] = (0.0,) + tuple(
    float(x) for x in np.geomspace(0.1, 100.0, 7)
)


# --------------------------------------------------------------------------- helpers
def _deprecated(name: str) -> None:
    warnings.warn(
        f"{name} is deprecated; use goalbayes.infer_goal(demo, model='irl'), a GoalPosterior",
        FutureWarning,
        stacklevel=3,
    )


def _grid(name: str, values: Any, *, positive: bool = False) -> np.ndarray:
    v = np.atleast_1d(np.asarray(values, dtype=np.float64))
    if v.ndim != 1 or v.size == 0 or not np.isfinite(v).all():
        raise ValueError(f"{name} must be a finite number or a non-empty 1-D sequence")
    if positive and (v <= 0).any():
        raise ValueError(f"{name} must be > 0, got {values!r}")
    if not positive and (v < 0).any():
        raise ValueError(f"{name} must be >= 0, got {values!r}")
    if np.unique(v).size != v.size:
        raise ValueError(f"{name} must not repeat values")
    return v


def _prior(prior: Any, k: int) -> np.ndarray:
    if prior is None:
        return np.full(k, 1.0 / k)
    p = np.asarray(prior, dtype=np.float64)
    if p.shape != (k,) or not np.isfinite(p).all() or (p < 0).any() or p.sum() <= 0:
        raise ValueError(f"prior must be {k} finite non-negative weights, not all zero")
    return p / p.sum()


def goal_reward(
    tiling: TileCoding,
    goals: Any,
    *,
    theta_min: float = 0.0,
    concentration: float = 4.0,
    velocity_scale: float | None = 1.0,
) -> np.ndarray:
    """The reward family ``r_G`` on the tile centres, one column per goal.

    Args:
        tiling: The :class:`~goalbayes.irl.TileCoding`.
        goals: ``(K,)`` goal angles ``G >= 0`` (rad).
        theta_min: Half-width of the infeasible region; each column is scaled to a
            maximum of 1 over the tiles whose centre lies outside it.
        concentration: ``kappa > 0``, the sharpness of the angular peak.
        velocity_scale: ``s > 0`` (rad/s) of the rest factor ``exp(-omega^2 / 2 s^2)``;
            None drops the factor (a reward of the angle only).

    Returns:
        ``(S, K)`` non-negative array, at most 1 on the feasible tiles (a goal inside the
        infeasible region keeps its larger, unattainable values there).
    """
    g = _grid("goals", goals)
    kappa = check_real("concentration", concentration, min=0.0, closed="neither")
    ang, vel = np.meshgrid(tiling.angle_centers, tiling.velocity_centers, indexing="ij")
    ang, vel = np.abs(ang.ravel()), vel.ravel()
    r = np.exp(kappa * (np.cos(ang[:, None] - g[None, :]) - 1.0))
    if velocity_scale is not None:
        s = check_real("velocity_scale", velocity_scale, min=0.0, closed="neither")
        r = r * np.exp(-0.5 * (vel / s) ** 2)[:, None]
    feasible = ang > float(theta_min)
    if not feasible.any():
        raise ValueError(f"theta_min={theta_min} leaves no feasible tile")
    return r / r[feasible].max(axis=0, keepdims=True)


# --------------------------------------------------------------------------- evidence
@dataclass(frozen=True, eq=False)
class IRLEvidence:
    """Log-likelihood table of a demonstration's state-action pairs.

    Attributes:
        grid: ``(K,)`` candidate goals.
        rationality: ``(B,)`` rationality grid.
        action_prior: ``(L,)`` action-prior strength grid.
        log_likelihood: ``(K, B, L)`` ``sum_k log pi(a_k | s_k)`` for every combination.
        num_pairs: Number of observed state-action pairs.
        theta_min: The demonstration body's bound.
        mdp: The :class:`~goalbayes.irl.TabularMDP` used.
        sweeps: Value-iteration sweeps.
        pair_log_likelihood: ``(K, B, L, N)`` per-pair ``log pi(a_k | s_k)`` (when asked
            for with ``pointwise=True``; None otherwise).
        states, actions: ``(N,)`` the observed tile and action indices.
    """

    grid: np.ndarray
    rationality: np.ndarray
    action_prior: np.ndarray
    log_likelihood: np.ndarray
    num_pairs: int
    theta_min: float
    mdp: TabularMDP
    sweeps: int
    pair_log_likelihood: np.ndarray | None = None
    states: np.ndarray | None = None
    actions: np.ndarray | None = None


def goal_log_likelihood(
    trajectory: Trajectory,
    grid: Any = DEFAULT_GRID,
    *,
    rationality: Any = DEFAULT_RATIONALITY,
    action_prior: Any = DEFAULT_ACTION_PRIOR,
    discount: float = 0.98,
    concentration: float = 4.0,
    velocity_scale: float | None = 1.0,
    every: int = 3,
    pointwise: bool = False,
    **mdp_options: Any,
) -> IRLEvidence:
    """The Boltzmann policy log-likelihood of a demonstration for every goal and nuisance.

    Args:
        trajectory: Unbatched demonstration ``(num_trials, steps)``; its body gives the
            dynamics and the bound ``theta_min``.
        grid: ``(K,)`` candidate goals ``G >= 0``.
        rationality: ``beta > 0``, a float or a grid.
        action_prior: ``lambda >= 0``, a float or a grid.
        discount: Discount of the value iteration, in ``[0, 1)``; 0.98 per MDP step
            (0.03 s) is a horizon of about 1.5 s, one swing.
        concentration: ``kappa`` of :func:`goal_reward`.
        velocity_scale: ``s`` of :func:`goal_reward` (None: no velocity factor).
        every: Observation subsampling and MDP step (simulator steps).
        pointwise: Also keep the ``(K, B, L, N)`` per-pair table (for the observation
            plate of :func:`irl_model_grid` and exact LOO).
        **mdp_options: Passed to :func:`goalbayes.irl.demonstration_mdp`: ``tiles``
            (default ``(64, 64)``), ``actions`` (default ``num_actions`` levels over the
            observed torque range), ``num_actions`` (9), ``samples_per_tile`` (32),
            ``start_states`` (``"uniform"``), ``seed`` (0, the simulated transitions) and
            ``mdp`` (a prebuilt MDP with ``tiling`` and ``action_values`` to reuse).

    Returns:
        An :class:`IRLEvidence`.
    """
    g = _grid("grid", grid)
    betas = _grid("rationality", rationality, positive=True)
    lambdas = _grid("action_prior", action_prior)
    if not isinstance(trajectory, Trajectory) or trajectory.batched:
        raise ValueError("trajectory must be an unbatched Trajectory (num_trials, steps)")
    theta_min = float(trajectory.body.theta_min)
    mdp = demonstration_mdp(trajectory, every=every, **mdp_options)
    if mdp.action_values is None:
        raise ValueError("mdp must carry a tiling and action_values")
    acts = np.asarray(mdp.action_values)
    states, act_idx = observed_state_actions(trajectory, mdp.tiling, acts, every=every)
    return pairs_log_likelihood(
        mdp,
        states.ravel(),
        act_idx.ravel(),
        g,
        theta_min=theta_min,
        rationality=betas,
        action_prior=lambdas,
        discount=discount,
        concentration=concentration,
        velocity_scale=velocity_scale,
        pointwise=pointwise,
    )


def policy_log_probs(q: np.ndarray, actions: np.ndarray, beta: float, lam: float) -> np.ndarray:
    """``log pi(a | s) = beta Q(s, a) - lambda u(a) - log Z(s)`` for action values ``q``.

    Args:
        q: ``(..., A)`` action values.
        actions: ``(A,)`` torque levels (``u(a) = (a / max|a|)^2``).
        beta: Rationality ``> 0``.
        lam: Action-prior strength ``>= 0``.

    Returns:
        Array of the shape of ``q``; ``exp`` sums to 1 over the last axis.
    """
    u = (actions / np.abs(actions).max()) ** 2
    z = beta * q - lam * u
    zmax = z.max(axis=-1, keepdims=True)
    return z - (np.log(np.exp(z - zmax).sum(axis=-1, keepdims=True)) + zmax)


def pairs_log_likelihood(
    mdp: TabularMDP,
    states: Any,
    actions: Any,
    grid: Any = DEFAULT_GRID,
    *,
    theta_min: float,
    rationality: Any = DEFAULT_RATIONALITY,
    action_prior: Any = DEFAULT_ACTION_PRIOR,
    discount: float = 0.98,
    concentration: float = 4.0,
    velocity_scale: float | None = 1.0,
    pointwise: bool = False,
) -> IRLEvidence:
    """The log-likelihood table of given (tile, action index) pairs on a pendulum MDP.

    Args:
        mdp: A :class:`~goalbayes.irl.TabularMDP` with ``tiling`` and ``action_values``.
        states: ``(N,)`` tile indices.
        actions: ``(N,)`` action indices.
        grid, rationality, action_prior, discount, concentration, velocity_scale: As in
            :func:`goal_log_likelihood`.
        theta_min: The bound used to normalise the rewards.
        pointwise: Also keep the ``(K, B, L, N)`` per-pair log-likelihoods.

    Returns:
        An :class:`IRLEvidence`.
    """
    if mdp.tiling is None or mdp.action_values is None:
        raise ValueError("mdp must carry a tiling and action_values")
    g = _grid("grid", grid)
    betas = _grid("rationality", rationality, positive=True)
    lambdas = _grid("action_prior", action_prior)
    s_obs = np.asarray(states).ravel()
    a_obs = np.asarray(actions).ravel()
    if s_obs.shape != a_obs.shape or s_obs.size == 0:
        raise ValueError("states and actions must be non-empty and of the same length")
    if not (np.issubdtype(s_obs.dtype, np.integer) and np.issubdtype(a_obs.dtype, np.integer)):
        raise ValueError("states and actions must be integer indices")
    if s_obs.min() < 0 or s_obs.max() >= mdp.num_states:
        raise ValueError(f"states must lie in [0, {mdp.num_states})")
    if a_obs.min() < 0 or a_obs.max() >= mdp.num_actions:
        raise ValueError(f"actions must lie in [0, {mdp.num_actions})")
    acts = np.asarray(mdp.action_values)
    rewards = goal_reward(
        mdp.tiling,
        g,
        theta_min=theta_min,
        concentration=concentration,
        velocity_scale=velocity_scale,
    )
    _, q, sweeps = boltzmann_log_policy(mdp, rewards, discount=discount)
    qs = q[:, s_obs, :]  # (K, N, A)
    n = s_obs.size
    table = np.empty((g.size, betas.size, lambdas.size))
    pairs = np.empty((g.size, betas.size, lambdas.size, n)) if pointwise else None
    for i, beta in enumerate(betas):
        for j, lam in enumerate(lambdas):
            logp = policy_log_probs(qs, acts, float(beta), float(lam))[:, np.arange(n), a_obs]
            table[:, i, j] = logp.sum(axis=1)
            if pairs is not None:
                pairs[:, i, j] = logp
    return IRLEvidence(
        grid=g,
        rationality=betas,
        action_prior=lambdas,
        log_likelihood=table,
        num_pairs=int(n),
        theta_min=float(theta_min),
        mdp=mdp,
        sweeps=int(sweeps),
        pair_log_likelihood=pairs,
        states=s_obs,
        actions=a_obs,
    )


# --------------------------------------------------------------------------- Pyro model
def bayesian_irl_model(evidence: IRLEvidence, prior: Any = None) -> torch.Tensor:
    """Pyro program of Bayesian IRL over the goal grid (all sites enumerable).

    Sites: ``"G"`` (index into ``evidence.grid``, ``Categorical(prior)``),
    ``"rationality"`` and ``"action_prior"`` (indices into their grids, uniform) and the
    factor ``"policy_likelihood"`` (``evidence.log_likelihood[G, rationality,
    action_prior]``). Marginalise with parallel enumeration, e.g.
    :func:`enumerated_goal_posterior`.

    Args:
        evidence: An :class:`IRLEvidence`.
        prior: ``(K,)`` prior weights over the goals (default uniform).

    Returns:
        The sampled (or enumerated) goal index.
    """
    k, b, l_ = evidence.log_likelihood.shape
    table = torch.as_tensor(evidence.log_likelihood, dtype=torch.float64)
    probs = torch.as_tensor(_prior(prior, k), dtype=torch.float64)
    g = pyro.sample("G", dist.Categorical(logits=torch.log(probs)))  # zero mass stays zero
    beta = pyro.sample("rationality", dist.Categorical(logits=torch.zeros(b, dtype=torch.float64)))
    lam = pyro.sample("action_prior", dist.Categorical(logits=torch.zeros(l_, dtype=torch.float64)))
    pyro.factor("policy_likelihood", table[g, beta, lam])
    return g


def irl_model_grid(evidence: IRLEvidence, priors: Mapping[str, torch.Tensor]) -> None:
    """Bayesian IRL as a grid program with an observation plate (``infer_goal(model="irl")``).

    Sites: ``"G"``, ``"rationality"`` and ``"action_prior"``, enumerated ``Categorical``
    sites (``infer`` carries their grid values; ``priors[name]`` their probabilities); in
    ``pyro.plate(OBS_PLATE, N)`` the factor ``"policy_likelihood"``, ``log pi(a_k | s_k)``
    of every observed state-action pair (the per-observation terms of exact LOO).

    Args:
        evidence: An :class:`IRLEvidence` with ``pair_log_likelihood`` (``pointwise=True``).
        priors: ``name -> (n,)`` probabilities of the three axes.
    """
    if evidence.pair_log_likelihood is None:
        raise ValueError("the evidence has no per-pair table; build it with pointwise=True")
    table = torch.as_tensor(evidence.pair_log_likelihood, dtype=torch.float64)
    grids = {"G": evidence.grid, "rationality": evidence.rationality}
    grids["action_prior"] = evidence.action_prior
    idx = [
        pyro.sample(
            name,
            dist.Categorical(logits=torch.log(priors[name])),  # zero prior mass stays zero
            infer={"enumerate": "parallel", "values": torch.as_tensor(grid)},
        )
        for name, grid in grids.items()
    ]
    n = table.shape[-1]
    with pyro.plate(OBS_PLATE, n):
        pyro.factor("policy_likelihood", Vindex(table)[(*idx, torch.arange(n))])


def irl_inputs(spec: GoalModel, req: Request) -> ModelInputs:
    """The IRL model's inputs for :func:`~goalbayes.models.goal.infer_goal` (``model="irl"``).

    The evidence is :func:`goal_log_likelihood` of the demonstration with the per-pair
    table (``req.options`` go there; its ``seed``, the MDP's simulated transitions,
    defaults to ``req.seed``); the program :func:`irl_model_grid` has the axes ``G`` (the
    target, ``req.prior`` on ``req.grid``), ``rationality`` and ``action_prior`` (uniform);
    ``prob_infeasible()`` is ``P(G < theta_min)`` of the demonstration's body.
    """
    req.refuse(spec.name, "table", "body")
    if isinstance(req.grid, Mapping) and set(req.grid) - {"G"}:
        raise ValueError("model 'irl' has only the latent axis G")
    g = goal_axes(req.grid, req.prior)["G"]
    p = None if req.prior is None else grid_prior_probs(check_prior(req.prior, "G", g), "G", g)
    options = dict(req.options)
    options.setdefault("seed", req.seed)
    ev = goal_log_likelihood(req.demonstration, g, pointwise=True, **options)
    priors = {
        "G": torch.as_tensor(_prior(p, ev.grid.size)),
        "rationality": torch.full((ev.rationality.size,), 1.0 / ev.rationality.size),
        "action_prior": torch.full((ev.action_prior.size,), 1.0 / ev.action_prior.size),
    }
    return ModelInputs(
        args=(ev, priors),
        observed={"states": ev.states, "actions": ev.actions},
        infeasible=InfeasibleGoals(req.demonstration.body),
        settings={"num_pairs": ev.num_pairs, "theta_min": ev.theta_min, "sweeps": ev.sweeps},
        constant_data={"grid_G": ev.grid},
    )


def enumerated_goal_posterior(evidence: IRLEvidence, prior: Any = None) -> np.ndarray:
    """The posterior over the goal grid by Pyro's parallel enumeration of
    :func:`bayesian_irl_model` (an independent route to :func:`irl_goal_posterior`;
    deprecated, a ``FutureWarning``: use ``infer_goal(demo, model="irl")``).

    Returns:
        ``(K,)`` normalised posterior probabilities.
    """
    _deprecated("enumerated_goal_posterior")
    model = config_enumerate(bayesian_irl_model, "parallel")
    tr = poutine.trace(poutine.enum(model, first_available_dim=-1)).get_trace(evidence, prior)
    tr.compute_log_prob()
    joint = sum(site["log_prob"] for site in tr.nodes.values() if site["type"] == "sample")
    # enumerated dims: G -> -1, rationality -> -2, action_prior -> -3
    k = evidence.grid.size
    joint = joint.expand(*joint.shape[:-1], k) if joint.shape[-1] != k else joint
    log_g = torch.logsumexp(joint.reshape(-1, k), dim=0)
    return torch.softmax(log_g, dim=0).numpy()


# --------------------------------------------------------------------------- posterior
@dataclass(frozen=True, eq=False)
class IRLGoalPosterior:
    """Normalised posterior over the goal grid (the direct summation's result).

    Deprecated with :func:`irl_goal_posterior`: ``infer_goal(demo, model="irl")`` returns the
    same posterior as a :class:`~goalbayes.inference.GoalPosterior`.

    Attributes:
        grid: ``(K,)`` candidate goals.
        probs: ``(K,)`` posterior probabilities (sum to 1).
        log_marginal: ``(K,)`` ``log p(data | G)`` with the nuisances marginalised.
        prior: ``(K,)`` the prior used.
        theta_min: The demonstration's bound.
        evidence: The :class:`IRLEvidence` behind it.
    """

    grid: np.ndarray
    probs: np.ndarray
    log_marginal: np.ndarray
    prior: np.ndarray
    theta_min: float
    evidence: IRLEvidence

    @property
    def mean(self) -> float:
        """Posterior mean of ``G``."""
        return float(self.probs @ self.grid)

    @property
    def map(self) -> float:
        """The grid value of highest posterior probability."""
        return float(self.grid[int(np.argmax(self.probs))])

    def prob_below(self, value: float) -> float:
        """``P(G < value)``."""
        return float(self.probs[self.grid < value].sum())

    @property
    def prob_below_theta_min(self) -> float:
        """``P(G < theta_min)``: the goal lies inside the infeasible region."""
        return self.prob_below(self.theta_min)

    def rationality_posterior(self) -> np.ndarray:
        """``(B,)`` posterior over the rationality grid."""
        return self._nuisance(axis=(0, 2))

    def action_prior_posterior(self) -> np.ndarray:
        """``(L,)`` posterior over the action-prior grid."""
        return self._nuisance(axis=(0, 1))

    def _nuisance(self, axis: tuple[int, int]) -> np.ndarray:
        ll = self.evidence.log_likelihood + np.log(np.maximum(self.prior, 1e-300))[:, None, None]
        w = np.exp(ll - ll.max())
        out = w.sum(axis=axis)
        return out / out.sum()


def irl_goal_posterior(
    trajectory: Trajectory | None,
    grid: Any = DEFAULT_GRID,
    *,
    prior: Any = None,
    evidence: IRLEvidence | None = None,
    **kwargs: Any,
) -> IRLGoalPosterior:
    """Bayesian-IRL posterior over the goal grid, by exact summation (deprecated).

    Emits a ``FutureWarning``: use ``infer_goal(trajectory, model="irl", grid=grid)``, a
    :class:`~goalbayes.inference.GoalPosterior` (``prob_below(theta_min)``, ``mean()``,
    ``marginal("G")`` for ``probs``).

    ``p(G | D) propto p(G) * mean_{beta, lambda} prod_k pi_{G, beta, lambda}(a_k | s_k)``
    (uniform priors on the nuisance grids).

    Args:
        trajectory: The demonstration (ignored when ``evidence`` is given).
        grid: ``(K,)`` candidate goals.
        prior: ``(K,)`` prior weights (default uniform).
        evidence: A precomputed :class:`IRLEvidence` (its grid is used).
        **kwargs: Passed to :func:`goal_log_likelihood` (``rationality``,
            ``action_prior``, ``discount``, ``concentration``, ``velocity_scale``,
            ``tiles``, ``every``, ``actions``, ``samples_per_tile``, ``seed``, ``mdp``).

    Returns:
        A :class:`IRLGoalPosterior`; ``.probs`` is the normalised posterior over the grid.
    """
    _deprecated("irl_goal_posterior")
    if evidence is None:
        if trajectory is None:
            raise ValueError("give a trajectory or an evidence table")
        evidence = goal_log_likelihood(trajectory, grid, **kwargs)
    elif kwargs:
        raise ValueError(f"options {sorted(kwargs)} cannot be used with a given evidence")
    k = evidence.grid.size
    p = _prior(prior, k)
    ll = evidence.log_likelihood.reshape(k, -1)
    m = ll.max()
    log_marginal = np.log(np.exp(ll - m).mean(axis=1)) + m
    with np.errstate(divide="ignore"):
        log_post = log_marginal + np.log(p)
    post = np.exp(log_post - log_post.max())
    return IRLGoalPosterior(
        grid=evidence.grid,
        probs=post / post.sum(),
        log_marginal=log_marginal,
        prior=p,
        theta_min=evidence.theta_min,
        evidence=evidence,
    )
