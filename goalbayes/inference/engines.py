"""Inference engines that take any Pyro model (docs/design.md §1-2).

Each engine finds a weighted set of atoms over the latent sites, with the per-observation
log-likelihood of every atom (an :class:`~goalbayes.inference.posterior.EngineResult`);
:func:`run_engine` runs one by name (:data:`goalbayes.names.ENGINES`), the one dispatch of
``infer_goal``. The functions below return the result as a
:class:`~goalbayes.inference.posterior.GoalPosterior` (``GoalPosterior.from_engine``):

* :func:`enumerate_posterior` -- exact marginalisation over discrete latent sites by Pyro
  parallel enumeration (``poutine.enum``): every enumerated site is one axis, the joint
  over all axes is the sum of the enumerated trace's log-probabilities, marginals per axis
  follow; :func:`enumeration_marginals` gives Pyro's own ``TraceEnum_ELBO
  .compute_marginals`` for cross-checking.
* :func:`svi_posterior` -- SVI with an ``AutoNormal`` guide (mean-field normal in the
  unconstrained space) and ``Trace_ELBO`` with reparameterised gradients. This needs a
  likelihood differentiable in the latents (the goal models interpolate their table
  between grid points, see :mod:`goalbayes.models.goal`). The user's global Pyro parameter
  store is left untouched (the fit runs in a scope of its own).
* :func:`importance_posterior` -- self-normalised importance sampling with the prior as the
  proposal, vectorised over particles by ``pyro.infer.importance
  .vectorized_importance_weights``; reports the effective sample size and the log
  evidence ``log mean_s w_s``.

Prior draws come from ``pyro.infer.Predictive``. Conventions: observations live in
``pyro.plate("observations", n_obs)``; every site in that plate contributes to the
per-observation log-likelihood; the target latent is the caller's or the model's first
latent site, never a fixed name. Pure: no I/O; imports no model or experiment.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np
import pyro
import torch
from pyro import poutine
from pyro.infer import SVI, Predictive, Trace_ELBO, TraceEnum_ELBO, config_enumerate
from pyro.infer.autoguide import AutoNormal
from pyro.infer.importance import vectorized_importance_weights
from pyro.poutine.util import site_is_subsample
from tqdm.auto import tqdm

from goalbayes._validation import check_choice, check_int, check_real
from goalbayes.inference.posterior import EngineResult, GoalPosterior
from goalbayes.names import ENGINES

__all__ = [
    "OBS_PLATE",
    "enumerate_posterior",
    "enumeration_marginals",
    "importance_posterior",
    "run_engine",
    "svi_posterior",
]

OBS_PLATE = "observations"
#: SVI's default ClippedAdam learning rate and ELBO particles per step.
SVI_LR, SVI_PARTICLES = 0.05, 16


# --------------------------------------------------------------------------- helpers
def _max_plate_nesting(model: Callable, args, kwargs) -> int:
    with poutine.block():
        tr = poutine.trace(model).get_trace(*args, **kwargs)
    dims = [
        f.dim
        for site in tr.nodes.values()
        for f in site.get("cond_indep_stack", ())
        if f.dim is not None
    ]
    return max([-d for d in dims], default=0)


def _plate_reduce(site: dict, keep_obs: bool) -> torch.Tensor | None:
    """Sum a site's log_prob over its plate dims (keeping the observation plate if asked)."""
    lp = site["log_prob"]
    obs_dim = None
    for f in site["cond_indep_stack"]:
        if f.dim is None:
            continue
        if f.name == OBS_PLATE and keep_obs:
            obs_dim = f.dim
            continue
        lp = lp.sum(f.dim, keepdim=True) if lp.dim() >= -f.dim else lp
    if keep_obs and obs_dim is None:
        return None
    return lp


def _in_obs_plate(site: dict) -> bool:
    return any(f.name == OBS_PLATE for f in site["cond_indep_stack"])


# --------------------------------------------------------------------------- grid engine
def enumerate_posterior(
    model: Callable, *args: Any, target: str | None = None, **kwargs: Any
) -> GoalPosterior:
    """Exact posterior over all discrete latent sites by parallel enumeration.

    Every enumerated site is an axis; a site may carry ``infer={"values": tensor}`` giving
    the value of each category (else the category index is the value). The model's
    observations must sit in ``pyro.plate("observations", n_obs)``.

    Args:
        model: A Pyro model with discrete latent sites and an observation plate.
        *args, **kwargs: Passed to the model.
        target: The main latent (default: the model's first latent site).

    Returns:
        A grid :class:`GoalPosterior`: atoms are all grid combinations (C order over the
        sites in program order), with exact log evidence.
    """
    return GoalPosterior.from_engine(_enumerate(model, args, kwargs, target))


def _enumerate(model: Callable, args: tuple, kwargs: dict, target: str | None) -> EngineResult:
    """The grid engine's :class:`EngineResult` (see :func:`enumerate_posterior`)."""
    nest = _max_plate_nesting(model, args, kwargs)
    enum_model = poutine.enum(config_enumerate(model, "parallel"), first_available_dim=-(nest + 1))
    tr = poutine.trace(enum_model).get_trace(*args, **kwargs)
    tr.compute_log_prob()
    latent, dims, grids = [], [], []
    for name, site in tr.nodes.items():
        if site["type"] != "sample" or site["is_observed"] or site_is_subsample(site):
            continue
        if "_enumerate_dim" not in site["infer"]:
            raise ValueError(
                f"latent site {name!r} is not enumerable; the grid engine needs discrete latents"
            )
        latent.append(name)
        dims.append(site["infer"]["_enumerate_dim"])
        vals = site["infer"].get("values")
        n = site["value"].numel()
        grids.append(
            np.asarray(vals, dtype=np.float64)
            if vals is not None
            else np.arange(n, dtype=np.float64)
        )
    if not latent:
        raise ValueError("the model has no latent site to enumerate")
    ndim = nest + len(latent)
    full = [1] * ndim
    for d, g in zip(dims, grids, strict=True):
        full[ndim + d] = len(g)
    joint = torch.zeros(full, dtype=torch.float64)
    prior = torch.zeros(full, dtype=torch.float64)
    pointwise = None
    per_site: dict[str, torch.Tensor] = {}
    for name, site in tr.nodes.items():
        if site["type"] != "sample" or site_is_subsample(site):
            continue
        lp = _plate_reduce(site, keep_obs=False).to(torch.float64)
        lp = lp.reshape((1,) * (ndim - lp.dim()) + tuple(lp.shape))
        joint = joint + lp
        if name in latent:
            prior = prior + lp
        if _in_obs_plate(site):
            pw = _plate_reduce(site, keep_obs=True).to(torch.float64)
            pointwise = pw if pointwise is None else pointwise + pw
            if site["is_observed"]:
                per_site[name] = pw
    perm = [ndim + d for d in dims]  # axes in site order

    def to_axes(t: torch.Tensor) -> np.ndarray:
        t = t.expand(full) if t.dim() == ndim else t
        return (
            t.permute(*perm, *[i for i in range(ndim) if i not in perm])
            .reshape([len(g) for g in grids] + [-1])
            .numpy()
        )

    log_joint = to_axes(joint)[..., 0]
    log_prior = to_axes(prior)[..., 0]
    if pointwise is None:
        raise ValueError(f"no site inside pyro.plate({OBS_PLATE!r}, ...)")
    n_obs = pointwise.shape[-1]  # the observation plate is dim -1 by convention

    def per_atom(t: torch.Tensor) -> np.ndarray:
        t = t.reshape((1,) * (ndim - t.dim()) + tuple(t.shape))
        t = t.expand(full[:-1] + [n_obs]) if nest >= 1 else t
        return (
            t.permute(*perm, *[i for i in range(ndim) if i not in perm])
            .reshape([len(g) for g in grids] + [-1])
            .numpy()
            .reshape(-1, n_obs)
        )

    pw_np = per_atom(pointwise)
    log_z = float(torch.logsumexp(torch.as_tensor(log_joint).reshape(-1), 0))
    weights = np.exp(log_joint - log_z).reshape(-1)
    mesh = np.meshgrid(*grids, indexing="ij")
    values = {n: m.reshape(-1) for n, m in zip(latent, mesh, strict=True)}
    pri = np.exp(log_prior - np.logaddexp.reduce(log_prior.reshape(-1))).reshape(-1)
    return EngineResult(
        values=values,
        weights=weights / weights.sum(),
        log_lik=pw_np,
        site_log_lik={k: per_atom(v) for k, v in per_site.items()},
        prior_values={k: v.copy() for k, v in values.items()},
        prior_weights=pri,
        engine="grid",
        target=target,
        log_evidence=log_z,
        constant_data={"grid_shape": np.array([len(g) for g in grids])},
        settings={"axes": latent},
    )


def enumeration_marginals(model: Callable, *args: Any, **kwargs: Any) -> dict[str, np.ndarray]:
    """Per-site posterior marginals from Pyro's ``TraceEnum_ELBO.compute_marginals``.

    Returns:
        ``name -> (n_categories,)`` probabilities.
    """
    nest = _max_plate_nesting(model, args, kwargs)
    elbo = TraceEnum_ELBO(max_plate_nesting=nest)
    marg = elbo.compute_marginals(
        config_enumerate(model, "parallel"), lambda *a, **k: None, *args, **kwargs
    )
    out = {}
    for name, d in marg.items():
        support = d.enumerate_support(expand=False).reshape(-1)
        out[name] = (
            d.log_prob(support.reshape((-1,) + (1,) * len(d.batch_shape)))
            .exp()
            .reshape(len(support), -1)[:, 0]
            .detach()
            .numpy()
        )
    return out


# --------------------------------------------------------------------------- sampling engines
def _latent_sites(model: Callable, args, kwargs) -> list[str]:
    with poutine.block():
        tr = poutine.trace(model).get_trace(*args, **kwargs)
    return [
        name
        for name, site in tr.nodes.items()
        if site["type"] == "sample" and not site["is_observed"] and not site_is_subsample(site)
    ]


def _pointwise(tr, n: int) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    """``(n, n_obs)`` per-observation log-likelihood of a trace vectorised over ``n`` draws,
    and the same per observed site (``name -> (n, n_obs)``)."""
    per_site = {}
    for name, site in tr.nodes.items():
        if site["type"] != "sample" or site_is_subsample(site) or not site["is_observed"]:
            continue
        if _in_obs_plate(site):
            per_site[name] = site["log_prob"].detach().to(torch.float64).reshape(n, -1).numpy()
    if not per_site:
        raise ValueError(f"no site inside pyro.plate({OBS_PLATE!r}, ...)")
    return sum(per_site.values()), per_site


def _conditioned_trace(model: Callable, draws: dict, n: int, nest: int, args, kwargs):
    """The model conditioned on ``draws`` (``name -> (n, ...)``), vectorised over draws."""

    def vectorised():
        with pyro.plate("_draws", n, dim=-(nest + 1)):
            return model(*args, **kwargs)

    data = {k: v.reshape((n,) + (1,) * nest) for k, v in draws.items()}
    tr = poutine.trace(poutine.condition(vectorised, data=data)).get_trace()
    tr.compute_log_prob()
    return tr


def _prior_draws(model: Callable, n: int, seed: int, latents: list[str], args, kwargs):
    pyro.set_rng_seed(seed)
    draws = Predictive(model, num_samples=n, return_sites=latents, parallel=True)(*args, **kwargs)
    return {k: draws[k].detach().reshape(n).numpy().astype(np.float64) for k in latents}


def importance_posterior(
    model: Callable,
    *args: Any,
    num_samples: int = 2000,
    seed: int = 0,
    target: str | None = None,
    **kwargs: Any,
) -> GoalPosterior:
    """Self-normalised importance sampling, the prior as the proposal.

    The proposal is the model with its observed sites hidden; Pyro's
    ``vectorized_importance_weights`` runs it once over ``num_samples`` particles, so
    ``log w_s`` is the sum of the observed/factor sites' log-probabilities of draw ``s``.

    Args:
        model: A Pyro model with an observation plate.
        *args, **kwargs: Passed to the model.
        num_samples: Particles (>= 1).
        seed: Seed of the proposal draws (prior draws use ``seed + 1``).
        target: The main latent (default: the model's first latent site).

    Returns:
        A posterior with ``ess = 1 / sum w^2`` and ``log_evidence = log mean_s w_s``.

    Raises:
        ValueError: if ``num_samples < 1``.
    """
    num_samples = check_int("num_samples", num_samples, min=1, caller="importance_posterior")
    return GoalPosterior.from_engine(_importance(model, args, kwargs, num_samples, seed, target))


def _importance(
    model: Callable, args: tuple, kwargs: dict, num_samples: int, seed: int, target: str | None
) -> EngineResult:
    """The importance engine's :class:`EngineResult` (see :func:`importance_posterior`)."""
    nest = _max_plate_nesting(model, args, kwargs)
    latents = _latent_sites(model, args, kwargs)
    proposal = poutine.block(model, hide_fn=lambda site: site["is_observed"])
    pyro.set_rng_seed(seed)
    logw, model_tr, _ = vectorized_importance_weights(
        model, proposal, *args, num_samples=num_samples, max_plate_nesting=nest, **kwargs
    )
    logw = logw.detach().to(torch.float64).reshape(num_samples).numpy()
    values = {
        k: model_tr.nodes[k]["value"].detach().reshape(num_samples).numpy().astype(np.float64)
        for k in latents
    }
    log_z = float(np.logaddexp.reduce(logw) - np.log(num_samples))
    w = np.exp(logw - logw.max())
    w = w / w.sum()
    return _draws_result(
        model, args, kwargs, model_tr, values, w, seed,
        engine="importance", target=target, log_evidence=log_z, ess=float(1.0 / np.sum(w**2)),
        settings={"num_samples": num_samples, "proposal": "prior"},
    )  # fmt: skip


def _draws_result(model, args, kwargs, tr, values, weights, seed, **fields) -> EngineResult:
    """``S`` weighted draws: per-observation terms from ``tr``, ``S`` prior draws."""
    n = len(weights)
    pointwise, per_site = _pointwise(tr, n)
    return EngineResult(
        values=values,
        weights=weights,
        log_lik=pointwise,
        site_log_lik=per_site,
        prior_values=_prior_draws(model, n, seed + 1, list(values), args, kwargs),
        prior_weights=np.full(n, 1.0 / n),
        **fields,
    )


def svi_posterior(
    model: Callable,
    *args: Any,
    num_steps: int = 600,
    lr: float = SVI_LR,
    num_particles: int = SVI_PARTICLES,
    num_samples: int = 2000,
    seed: int = 0,
    target: str | None = None,
    progress: bool = False,
    **kwargs: Any,
) -> GoalPosterior:
    """SVI with an ``AutoNormal`` guide; gradients by reparameterisation (``Trace_ELBO``).

    Valid only for a likelihood differentiable in the latents (e.g. the goal models'
    interpolated table). The fit runs in a parameter-store scope of its own, so the
    user's global Pyro parameters are neither used nor cleared.

    Args:
        model: A Pyro model with an observation plate.
        *args, **kwargs: Passed to the model.
        num_steps: Optimisation steps (>= 1).
        lr: ClippedAdam learning rate.
        num_particles: ELBO particles per step (vectorised).
        num_samples: Guide draws returned as equal-weight atoms (>= 1).
        seed: Seed of the fit and of the draws (prior draws use ``seed + 1``).
        target: The main latent (default: the model's first latent site).
        progress: Show a tqdm progress bar over the steps.

    Returns:
        ``num_samples`` guide draws with equal weights; ``log_evidence`` is the ELBO
        averaged over the last (up to) 50 steps.

    Raises:
        ValueError: for ``num_steps``, ``num_particles`` or ``num_samples`` below 1.
    """
    num_steps = check_int("num_steps", num_steps, min=1, caller="svi_posterior")
    num_particles = check_int("num_particles", num_particles, min=1, caller="svi_posterior")
    num_samples = check_int("num_samples", num_samples, min=1, caller="svi_posterior")
    lr = check_real("lr", lr, min=0.0, closed="neither", caller="svi_posterior")
    return GoalPosterior.from_engine(
        _svi(model, args, kwargs, num_steps, lr, num_particles, num_samples, seed, target, progress)
    )


def _svi(
    model: Callable,
    args: tuple,
    kwargs: dict,
    num_steps: int,
    lr: float,
    num_particles: int,
    num_samples: int,
    seed: int,
    target: str | None,
    progress: bool,
) -> EngineResult:
    """The SVI engine's :class:`EngineResult` (see :func:`svi_posterior`)."""
    nest = _max_plate_nesting(model, args, kwargs)
    latents = _latent_sites(model, args, kwargs)

    def bound_model():
        return model(*args, **kwargs)

    with pyro.get_param_store().scope():
        pyro.set_rng_seed(seed)
        guide = AutoNormal(bound_model, init_scale=0.3)
        svi = SVI(
            bound_model,
            guide,
            pyro.optim.ClippedAdam({"lr": lr, "lrd": 0.995}),
            Trace_ELBO(
                num_particles=num_particles, vectorize_particles=True, max_plate_nesting=nest
            ),
        )
        losses = [
            float(svi.step()) for _ in tqdm(range(num_steps), desc="SVI", disable=not progress)
        ]
        with torch.no_grad(), pyro.plate("_particles", num_samples, dim=-(nest + 1)):
            draws = {k: v.detach() for k, v in guide().items()}
    tr = _conditioned_trace(model, draws, num_samples, nest, args, kwargs)
    values = {k: draws[k].reshape(num_samples).numpy().astype(np.float64) for k in latents}
    w = np.full(num_samples, 1.0 / num_samples)
    return _draws_result(
        model,
        args,
        kwargs,
        tr,
        values,
        w,
        seed,
        engine="svi",
        target=target,
        log_evidence=float(-np.mean(losses[-50:])),
        ess=float(num_samples),
        settings={
            "num_steps": num_steps,
            "lr": lr,
            "guide": "AutoNormal",
            "estimator": "reparameterised Trace_ELBO",
        },
    )


# --------------------------------------------------------------------------- dispatch
def run_engine(
    engine: str,
    model: Callable,
    args: tuple = (),
    kwargs: dict[str, Any] | None = None,
    *,
    target: str | None = None,
    num_samples: int = 2000,
    num_steps: int = 600,
    seed: int = 0,
    progress: bool = False,
) -> EngineResult:
    """Run the engine named ``engine`` on ``model(*args, **kwargs)``: the one dispatch.

    Args:
        engine: One of :data:`goalbayes.names.ENGINES`: ``"grid"``
            (:func:`enumerate_posterior`), ``"svi"`` (:func:`svi_posterior`, its default
            learning rate and particles) or ``"importance"`` (:func:`importance_posterior`).
        model: A Pyro model with an observation plate (discrete latents for ``"grid"``).
        args, kwargs: The model's arguments.
        target: The main latent (default: the model's first latent site).
        num_samples: Draws of the sampling engines (>= 1; unused by the grid).
        num_steps: SVI optimisation steps (>= 1).
        seed: Seed of the sampling engines.
        progress: A tqdm bar over the SVI steps (the one engine that iterates).

    Returns:
        The engine's :class:`~goalbayes.inference.posterior.EngineResult`; make it a
        posterior with :meth:`GoalPosterior.from_engine`.

    Raises:
        ValueError: for an unknown engine or a count below 1.
    """
    check_choice("engine", engine, ENGINES, caller="run_engine")
    kwargs = dict(kwargs or {})
    if engine == "grid":
        return _enumerate(model, args, kwargs, target)
    num_samples = check_int("num_samples", num_samples, min=1, caller="run_engine")
    if engine == "importance":
        return _importance(model, args, kwargs, num_samples, seed, target)
    num_steps = check_int("num_steps", num_steps, min=1, caller="run_engine")
    return _svi(
        model, args, kwargs, num_steps, SVI_LR, SVI_PARTICLES, num_samples, seed, target, progress
    )
