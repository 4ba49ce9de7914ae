"""Pyro programs for goal inference, and :func:`infer_goal` (docs/design.md §1).

Generative story (model direction of docs/science.md §4.3). An actor with goal ``G``
(and, optionally latent, an imitator's hypothetical body: ``theta_min``, ``mass``,
``length``) produces a movement. The observer cuts the demonstration into its swings
(bottom passage to bottom passage) and treats each swing's transition counts ``H_n``
(``M x M``, symbols of the Weibull-gamma mixture fitted on the demonstration) as one
independent observation::

    G          ~ prior_G                          default Uniform(0, 0.9) / uniform grid
    [theta_min ~ prior_theta_min, mass ~ ..., length ~ ...]        optional latent axes
    for n in plate("observations", n_swings):
        factor("dof", tau * sum_ij H_n[i, j] log P'_ij(G, body))

where ``P'(G, body)`` is the Markov chain of the imitator's mental simulations of goal
``G`` on ``body`` (candidates pooled over trials, Dirichlet-smoothed) and ``tau`` a
tempering exponent (see below).

The simulator-based likelihood is *precomputed* on a grid (:class:`LikelihoodTable`): one
batched call of :func:`~goalbayes.likelihood.simulate_candidates` with common random numbers
for all grid points (so the table is reproducible and smooth in the parameters), every
candidate symbolised by the demonstration's mixture. The grid model
(:func:`goal_model_grid`) enumerates grid indices exactly; the continuous model
(:func:`goal_model`) uses the multilinear interpolation of the table between grid points,
a documented differentiable relaxation of the (non-differentiable) simulate-and-symbolise
likelihood, which SVI differentiates by reparameterisation.

Tempering ``tau``: consecutive symbols are strongly dependent (a symbol persists for
``L ~ 10-20`` samples), so a first-order Markov chain counts ``L - 1`` nearly
deterministic self-transitions per symbol as independent evidence and is overconfident
(hundreds of nats over one demonstration). ``tempering="auto"`` sets ``tau = 1 / L`` with
``L`` the demonstration's mean symbol run length (an effective-sample-size correction:
only symbol changes count as evidence); a float fixes it. The choice is checked by
simulation-based calibration (``experiments/sbc_goal.py``).

Pure: no I/O; imports only the engine.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import pyro
import pyro.distributions as dist
import torch
from pyro.distributions import constraints
from pyro.ops.indexing import Vindex

from goalbayes.features import bottom_passages
from goalbayes.inference.engines import (
    GoalPosterior,
    enumerate_posterior,
    importance_posterior,
    svi_posterior,
)
from goalbayes.sim.pendulum import Pendulum, Trajectory
from goalbayes.symbols.likelihood import DoFLikelihood, simulate_candidates
from goalbayes.symbols.transitions import transition_counts

__all__ = [
    "DEFAULT_GOAL_MAX",
    "LikelihoodTable",
    "ScaledBeta",
    "build_likelihood_table",
    "check_prior",
    "goal_model",
    "goal_model_grid",
    "infer_goal",
    "swing_observations",
]

DTYPE = torch.float64
DEFAULT_GOAL_MAX = 0.9
DEFAULT_GOAL_STEP = 0.05
BODY_AXES = ("theta_min", "mass", "length")
ENGINES = ("grid", "svi", "importance")


class ScaledBeta(dist.TransformedDistribution):
    """``low + (high - low) * Beta(a, b)`` with its support declared as ``[low, high]``.

    (A plain affine-transformed Beta reports the real line as its support, which the prior
    check would reject.)
    """

    arg_constraints: dict = {}

    def __init__(self, concentration1: float, concentration0: float, low: float, high: float):
        self.low, self.high = float(low), float(high)
        base = dist.Beta(
            torch.tensor(float(concentration1), dtype=DTYPE),
            torch.tensor(float(concentration0), dtype=DTYPE),
        )
        super().__init__(base, [dist.transforms.AffineTransform(self.low, self.high - self.low)])

    @constraints.dependent_property
    def support(self):  # noqa: D102
        return constraints.interval(self.low, self.high)


# --------------------------------------------------------------------------- observations
def swing_observations(
    likelihood: DoFLikelihood, demonstration: Trajectory | np.ndarray
) -> np.ndarray:
    """Transition counts of each complete swing of the demonstration.

    Args:
        likelihood: Fitted on the demonstration (one movement).
        demonstration: The same demonstration: a one-trial Trajectory or the ``(T,)``
            unwrapped angle series.

    Returns:
        ``(n_swings, M, M)`` int counts; symbol ``i`` belongs to sample ``i`` (the start
        of its embedding window); the partial first and last swings are dropped.

    Raises:
        ValueError: if the demonstration has fewer than two complete swings.
    """
    if isinstance(demonstration, Trajectory):
        theta = demonstration.theta.reshape(-1, demonstration.num_steps)[0].numpy()
    else:
        theta = np.asarray(demonstration, dtype=np.float64).reshape(-1)
    symbols = likelihood.demo_symbols[0]
    edges = bottom_passages(theta)
    edges = edges[(edges > 0) & (edges < len(symbols))]
    segments = [s for s in np.split(symbols, edges)[1:-1] if len(s) >= 2]
    if len(segments) < 2:
        raise ValueError(
            f"the demonstration has {len(segments)} complete swing(s); at least 2 are needed"
        )
    return np.stack([transition_counts(s, likelihood.n_symbols) for s in segments])


def mean_run_length(likelihood: DoFLikelihood) -> float:
    """Mean number of samples a symbol persists in the demonstration."""
    sym = np.concatenate(likelihood.demo_symbols)
    changes = int(np.count_nonzero(np.diff(sym)))
    return float(len(sym) / max(changes, 1))


# --------------------------------------------------------------------------- table
@dataclass
class LikelihoodTable:
    """Per-observation log-likelihoods on a parameter grid (untempered).

    Attributes:
        axes: Ordered ``name -> (n_a,)`` grid values (``"G"`` first, then body axes).
        log_lik: ``(*[n_a for each axis], n_obs)`` model-direction log-likelihoods.
        observation_counts: ``(n_obs, M, M)`` the observed swings' counts.
        tempering: The exponent ``tau`` the models apply (resolved from ``"auto"``).
        info: Settings (body, seeds, lags, timings) recorded in ``constant_data``.
    """

    axes: dict[str, np.ndarray]
    log_lik: np.ndarray
    observation_counts: np.ndarray
    tempering: float
    info: dict[str, Any] = field(default_factory=dict)

    @property
    def n_obs(self) -> int:
        return int(self.log_lik.shape[-1])

    @property
    def shape(self) -> tuple[int, ...]:
        return tuple(len(v) for v in self.axes.values())

    def tempered(self) -> np.ndarray:
        """``tau * log_lik``, the table the models enter."""
        return self.tempering * self.log_lik

    def refine(self, factor: int = 10, axis: str = "G") -> LikelihoodTable:
        """The table linearly interpolated onto a grid ``factor`` times finer along ``axis``.

        The grid engine on the refined table is a quadrature of the continuous model
        (:func:`goal_model`), the reference for the SVI/importance engines.
        """
        if factor < 1:
            raise ValueError(f"factor must be >= 1, got {factor}")
        g = self.axes[axis]
        fine = (
            np.unique(
                np.concatenate(
                    [np.linspace(a, b, factor + 1) for a, b in zip(g[:-1], g[1:], strict=True)]
                )
            )
            if len(g) > 1
            else g
        )
        a = list(self.axes).index(axis)
        moved = np.moveaxis(self.log_lik, a, -1)  # (..., n_obs, n_a)
        out = np.empty(moved.shape[:-1] + (len(fine),))
        flat = moved.reshape(-1, len(g))
        out = np.stack([np.interp(fine, g, row) for row in flat]).reshape(out.shape)
        axes = dict(self.axes)
        axes[axis] = fine
        return LikelihoodTable(
            axes, np.moveaxis(out, -1, a), self.observation_counts, self.tempering, dict(self.info)
        )

    def interpolate(self, values: Mapping[str, torch.Tensor]) -> torch.Tensor:
        """Multilinear interpolation of the tempered table at continuous parameter values.

        Args:
            values: ``name -> tensor`` for every axis, all of one shape: a scalar or
                ``(*S, 1)`` (the trailing singleton is the observation plate, Pyro's
                broadcasting convention); values outside an axis' grid are clamped to
                its end points.

        Returns:
            ``(n_obs,)`` or ``(*S, n_obs)`` tempered log-likelihoods, differentiable in
            the values.
        """
        table = torch.as_tensor(self.tempered(), dtype=DTYPE)
        corners: list[tuple[torch.Tensor, torch.Tensor, torch.Tensor]] = []
        for name, grid in self.axes.items():
            g = torch.as_tensor(grid, dtype=DTYPE)
            v = torch.as_tensor(values[name], dtype=DTYPE)
            if len(g) == 1:
                i0 = torch.zeros_like(v, dtype=torch.long)
                corners.append((i0, i0, torch.zeros_like(v)))
                continue
            v = v.clamp(g[0], g[-1])
            i0 = (torch.searchsorted(g, v.detach(), right=True) - 1).clamp(0, len(g) - 2)
            w = (v - g[i0]) / (g[i0 + 1] - g[i0])
            corners.append((i0, i0 + 1, w))
        obs = torch.arange(self.n_obs)
        out = 0.0
        for bits in range(2 ** len(corners)):
            idx, weight = [], 1.0
            for a, (i0, i1, w) in enumerate(corners):
                hi = (bits >> a) & 1
                idx.append(i1 if hi else i0)
                weight = weight * (w if hi else 1.0 - w)
            out = out + weight * Vindex(table)[(*idx, obs)]
        return out


def build_likelihood_table(
    demonstration: Trajectory,
    *,
    body: Pendulum | None = None,
    axes: Mapping[str, Sequence[float]] | None = None,
    likelihood: DoFLikelihood | None = None,
    num_trials: int = 8,
    duration: float = 60.0,
    transient: float = 10.0,
    embedding_lags: int = 5,
    n_neighbors: int = 10,
    max_components: int = 8,
    pseudocount: float = 0.5,
    tempering: float | str = "auto",
    seed: int = 0,
    backend: str = "numba",
) -> LikelihoodTable:
    """Simulate candidates on a grid (common random numbers) and score the demo's swings.

    Args:
        demonstration: One observed movement (a one-trial Trajectory, transient dropped).
        body: The imitator's pendulum (scalar parameters); ``None``: the demonstration's
            own body (the same-pendulum condition).
        axes: ``name -> grid`` for ``"G"`` (default ``0, 0.05, ..., 0.9``) and optionally
            ``"theta_min"``, ``"mass"``, ``"length"`` (latent body axes; the others are
            taken from ``body``).
        likelihood: A DoFLikelihood already fitted on the demonstration (reused so that
            alternative models score the *same* observations).
        num_trials: Mental simulations per grid point.
        duration, transient: Seconds per simulated action and seconds dropped.
        embedding_lags, n_neighbors, max_components, pseudocount: Likelihood settings.
            ``embedding_lags = 5`` by default: over demonstration seeds 100-109 it met both
            targets (goal-failed P(G < theta_min) >= 0.95 and goal-achieved <= 0.2 on 10/10
            seeds each, against 9/10 and 9/10 at 10 lags) and passed SBC (p = 0.27).
        tempering: ``"auto"`` (``1 / mean symbol run length``) or a float in (0, 1].
        seed: Seed of the candidates (all grid points share trial ``j``'s noise).
        backend: Simulator backend.

    Returns:
        The table, ``log_lik`` of shape ``(*grid, n_swings)``.

    Raises:
        ValueError: for an unknown axis, an empty or non-finite grid, a NaN
            demonstration, or a bad tempering value.
    """
    if not isinstance(demonstration, Trajectory):
        raise ValueError(f"demonstration must be a Trajectory, got {type(demonstration).__name__}")
    if not torch.isfinite(demonstration.theta).all():
        raise ValueError("the demonstration contains NaN or inf")
    body = demonstration.body if body is None else body
    if body.batch_size is not None:
        raise ValueError("body must have scalar parameters")
    axes = {"G": _default_goal_grid()} if axes is None else dict(axes)
    if "G" not in axes:
        axes = {"G": _default_goal_grid(), **axes}
    unknown = sorted(set(axes) - {"G", *BODY_AXES})
    if unknown:
        raise ValueError(f"unknown latent axes {unknown}; allowed: G, {', '.join(BODY_AXES)}")
    axes = {
        k: np.asarray(axes[k], dtype=np.float64).reshape(-1) for k in ("G", *BODY_AXES) if k in axes
    }
    for k, v in axes.items():
        if v.size == 0 or not np.isfinite(v).all():
            raise ValueError(f"grid of {k} must be non-empty and finite")
        if np.any(np.diff(v) <= 0):
            raise ValueError(f"grid of {k} must be strictly increasing")
    if likelihood is None:
        likelihood = DoFLikelihood.fit(
            demonstration,
            embedding_lags=embedding_lags,
            n_neighbors=n_neighbors,
            max_components=max_components,
            pseudocount=pseudocount,
            random_state=0,
        )
    obs = swing_observations(likelihood, demonstration)
    if tempering == "auto":
        tau = 1.0 / mean_run_length(likelihood)
    elif isinstance(tempering, (int, float)) and 0 < float(tempering) <= 1:
        tau = float(tempering)
    else:
        raise ValueError(f"tempering must be 'auto' or a float in (0, 1], got {tempering!r}")
    mesh = np.meshgrid(*axes.values(), indexing="ij")
    flat = {k: m.reshape(-1) for k, m in zip(axes, mesh, strict=True)}
    params = {
        k: (torch.tensor(flat[k], dtype=DTYPE) if k in flat else getattr(body, k))
        for k in BODY_AXES
    }
    imitator = body.replace(**params)
    cand = simulate_candidates(
        imitator,
        flat["G"],
        num_trials=num_trials,
        seed=seed,
        duration=duration,
        transient=transient,
        dt=demonstration.dt,
        common_random_numbers=True,
        backend=backend,
    )
    counts = likelihood.counts(cand)  # (B, n, M, M)
    ll = likelihood.model_from_counts(counts, observation_counts=obs)  # (B, n_obs)
    shape = tuple(len(v) for v in axes.values())
    info = {
        "body": {
            k: float(getattr(body, k))
            for k in ("mass", "length", "gravity", "theta_min", "noise_std")
        },
        "demo_body": {
            k: float(getattr(demonstration.body, k))
            for k in ("mass", "length", "gravity", "theta_min", "noise_std")
        },
        "num_trials": int(num_trials),
        "duration": float(duration),
        "transient": float(transient),
        "embedding_lags": int(likelihood.embedding_lags),
        "n_symbols": int(likelihood.n_symbols),
        "pseudocount": float(likelihood.pseudocount),
        "candidate_seed": int(seed),
        "mean_run_length": mean_run_length(likelihood),
        "tempering_rule": "auto (1/mean run length)" if tempering == "auto" else "fixed",
    }
    return LikelihoodTable(axes, ll.reshape(*shape, obs.shape[0]), obs, tau, info)


def _default_goal_grid() -> np.ndarray:
    n = int(round(DEFAULT_GOAL_MAX / DEFAULT_GOAL_STEP)) + 1
    return np.round(np.arange(n) * DEFAULT_GOAL_STEP, 10)


# --------------------------------------------------------------------------- priors
def check_prior(prior: Any, name: str, grid: np.ndarray) -> dist.Distribution:
    """Validate a user's prior for axis ``name`` against its grid.

    Accepted: a continuous distribution whose support is an interval inside
    ``[grid[0], grid[-1]]`` (the range the likelihood table covers) and contains every grid
    point; or a Categorical with one probability per grid point (a prior on the grid).

    Raises:
        ValueError: naming the axis, when the prior is not a distribution, is not scalar,
            its support does not fit the parameter's range, or a grid point lies outside it.
    """
    if not isinstance(prior, torch.distributions.Distribution):
        raise ValueError(
            f"prior of {name} must be a torch/Pyro distribution, got {type(prior).__name__}"
        )
    if prior.batch_shape != torch.Size() or prior.event_shape != torch.Size():
        raise ValueError(f"prior of {name} must be scalar, got batch {tuple(prior.batch_shape)}")
    lo, hi = float(grid[0]), float(grid[-1])
    if isinstance(prior, torch.distributions.Categorical):
        if prior.probs.shape[-1] != len(grid):
            raise ValueError(
                f"a Categorical prior of {name} must have one probability per grid point "
                f"({len(grid)}), got {prior.probs.shape[-1]}"
            )
        return prior
    support = prior.support
    base = getattr(support, "base_constraint", support)
    lower = getattr(base, "lower_bound", None)
    upper = getattr(base, "upper_bound", None)
    if prior.has_enumerate_support or lower is None or upper is None:
        raise ValueError(
            f"prior of {name} has support {support}, which does not fit the parameter's range "
            f"[{lo:g}, {hi:g}]; use a bounded continuous prior (e.g. Uniform, ScaledBeta) or a "
            f"Categorical on the grid"
        )
    lower, upper = float(lower), float(upper)
    if lower < lo - 1e-9 or upper > hi + 1e-9:
        raise ValueError(
            f"prior of {name} has support [{lower:g}, {upper:g}], outside the parameter's range "
            f"[{lo:g}, {hi:g}] covered by the likelihood"
        )
    return prior


def grid_prior_probs(prior: dist.Distribution, name: str, grid: np.ndarray) -> torch.Tensor:
    """Prior probabilities of the grid points (a density is evaluated and normalised).

    Raises:
        ValueError: if a grid point lies outside the prior's support or all have zero mass.
    """
    if isinstance(prior, torch.distributions.Categorical):
        return prior.probs.to(DTYPE) / prior.probs.sum()
    g = torch.as_tensor(grid, dtype=DTYPE)
    inside = prior.support.check(g)
    if not bool(inside.all()):
        bad = grid[~inside.numpy()]
        raise ValueError(f"grid points of {name} outside the prior's support: {bad.tolist()}")
    logp = prior.log_prob(g).to(DTYPE)
    if not torch.isfinite(logp).any():
        raise ValueError(f"the prior of {name} gives zero mass to every grid point")
    return torch.softmax(logp, 0)


# --------------------------------------------------------------------------- models
def goal_model_grid(table: LikelihoodTable, priors: Mapping[str, torch.Tensor]) -> None:
    """Grid model: each latent axis an enumerated Categorical over its grid indices.

    Sites: one ``pyro.sample(name, Categorical(priors[name]))`` per axis (``infer`` carries
    ``enumerate="parallel"`` and the axis' grid ``values``); inside
    ``pyro.plate("observations", n_obs)`` the factor ``"dof"`` = tempered table entry.

    Args:
        table: The likelihood table.
        priors: ``name -> (n_a,)`` prior probabilities of every axis.
    """
    tab = torch.as_tensor(table.tempered(), dtype=DTYPE)
    idx = []
    for name, grid in table.axes.items():
        idx.append(
            pyro.sample(
                name,
                dist.Categorical(priors[name]),
                infer={"enumerate": "parallel", "values": torch.as_tensor(grid, dtype=DTYPE)},
            )
        )
    with pyro.plate("observations", table.n_obs) as n:
        pyro.factor("dof", Vindex(tab)[(*idx, n)])


def goal_model(table: LikelihoodTable, priors: Mapping[str, dist.Distribution]) -> None:
    """Continuous model: every axis a continuous latent, the table interpolated.

    Sites: ``pyro.sample(name, priors[name])`` per axis; inside
    ``pyro.plate("observations", n_obs)`` the factor ``"dof"`` = multilinear interpolation
    of the tempered table (a differentiable relaxation of the simulator likelihood).
    """
    values = {name: pyro.sample(name, priors[name]) for name in table.axes}
    with pyro.plate("observations", table.n_obs):
        pyro.factor("dof", table.interpolate(values))


# --------------------------------------------------------------------------- infer_goal
def infer_goal(
    demonstration: Trajectory,
    *,
    body: Pendulum | None = None,
    model: str = "default",
    prior: dist.Distribution | Mapping[str, dist.Distribution] | None = None,
    engine: str = "grid",
    grid: Mapping[str, Sequence[float]] | Sequence[float] | None = None,
    num_samples: int = 2000,
    seed: int = 0,
    table: LikelihoodTable | None = None,
    svi_steps: int = 600,
    **table_kwargs: Any,
) -> GoalPosterior:
    """Posterior over the goal G (and latent body axes) behind a demonstration.

    Args:
        demonstration: One observed movement (a one-trial Trajectory, transient dropped;
            see :mod:`goalbayes.sim.io` for a user's angle series).
        body: The imitator's pendulum; ``None``: the demonstration's own (same-pendulum
            condition).
        model: ``"default"`` (the DoF-dynamics goal model of this module).
        prior: Prior of G (a distribution, see :func:`check_prior`), or ``name ->
            distribution`` for several axes; default uniform over each axis' range.
        engine: ``"grid"`` (exact enumeration), ``"svi"`` or ``"importance"``.
        grid: The grid of G, or ``name -> grid`` (e.g. ``{"G": ..., "theta_min": ...}``
            makes theta_min latent too); default ``0, 0.05, ..., 0.9``. With a prior and
            no grid, the default grid is restricted to the prior's support.
        num_samples: Posterior samples of the svi/importance engines.
        seed: Seed of the candidates and of the sampling engines.
        table: A precomputed :class:`LikelihoodTable` (skips simulation).
        svi_steps: SVI optimisation steps.
        **table_kwargs: Passed to :func:`build_likelihood_table` (num_trials,
            embedding_lags, tempering, duration, ...).

    Returns:
        A :class:`~goalbayes.inference.GoalPosterior` over G (and the other axes).

    Raises:
        ValueError: for an unknown engine or model, a bad prior or grid, a NaN demonstration.
    """
    if engine not in ENGINES:
        raise ValueError(f"unknown engine {engine!r}; choose one of {', '.join(ENGINES)}")
    if model != "default":
        raise ValueError(f"unknown model {model!r}; the only goal model is 'default'")
    priors_in: dict[str, dist.Distribution] = {}
    if isinstance(prior, Mapping):
        priors_in = dict(prior)
    elif prior is not None:
        priors_in = {"G": prior}
    if grid is None:
        axes: dict[str, np.ndarray] = {"G": _default_goal_grid()}
    elif isinstance(grid, Mapping):
        axes = {k: np.asarray(v, dtype=np.float64) for k, v in grid.items()}
    else:
        axes = {"G": np.asarray(grid, dtype=np.float64)}
    if (
        grid is None
        and "G" in priors_in
        and not isinstance(priors_in["G"], torch.distributions.Categorical)
    ):
        sup = priors_in["G"].support
        keep = sup.check(torch.as_tensor(axes["G"], dtype=DTYPE)).numpy()
        if keep.any():
            axes["G"] = axes["G"][keep]
    unknown = sorted(set(priors_in) - set(axes) - set(BODY_AXES))
    if unknown:
        raise ValueError(f"priors given for unknown axes {unknown}")
    for k in priors_in:
        if k not in axes:
            raise ValueError(f"a prior of {k} needs a grid for {k} (grid={{'{k}': ...}})")
    if table is None:
        table = build_likelihood_table(
            demonstration, body=body, axes=axes, seed=seed, **table_kwargs
        )
    priors = {}
    for name, g in table.axes.items():
        p = priors_in.get(name)
        if p is None:
            if len(g) == 1:
                p = dist.Categorical(torch.ones(1, dtype=DTYPE))
            else:
                p = dist.Uniform(torch.tensor(g[0], dtype=DTYPE), torch.tensor(g[-1], dtype=DTYPE))
        priors[name] = check_prior(p, name, g)
    settings = {"engine": engine, "tempering": table.tempering, **table.info}
    if engine == "grid":
        probs = {name: grid_prior_probs(priors[name], name, g) for name, g in table.axes.items()}
        post = enumerate_posterior(goal_model_grid, table, probs, target="G")
    else:
        cont = {}
        for name, p in priors.items():
            if isinstance(p, torch.distributions.Categorical):
                raise ValueError(
                    f"engine {engine!r} needs continuous priors; {name} has a Categorical one "
                    f"(use engine='grid')"
                )
            cont[name] = p
        if engine == "svi":
            post = svi_posterior(
                goal_model,
                table,
                cont,
                num_samples=num_samples,
                num_steps=svi_steps,
                seed=seed,
                target="G",
            )
        else:
            post = importance_posterior(
                goal_model, table, cont, num_samples=num_samples, seed=seed, target="G"
            )
    post.constant_data.update(
        {f"grid_{k}": v for k, v in table.axes.items()}
        | {"observation_counts": table.observation_counts}
    )
    post.settings.update(settings)
    return post


def bound_probability(posterior: GoalPosterior, theta_min: float) -> float:
    """``P(G < theta_min | demo)`` (strict: a grid point at the bound counts as >=)."""
    return posterior.prob_below(theta_min - 1e-9)
