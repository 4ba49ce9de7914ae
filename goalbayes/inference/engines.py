"""Inference engines that take any Pyro model; the posterior object (docs/design.md §1-2).

Engines (each returns a :class:`GoalPosterior`, a weighted set of atoms over the latent
sites, with the per-observation log-likelihood of every atom):

* :func:`enumerate_posterior` -- exact marginalisation over discrete latent sites by Pyro
  parallel enumeration (``poutine.enum``): every enumerated site is one axis, the joint
  over all axes is the sum of the enumerated trace's log-probabilities, marginals per axis
  follow; :func:`enumeration_marginals` gives Pyro's own ``TraceEnum_ELBO
  .compute_marginals`` for cross-checking.
* :func:`svi_posterior` -- SVI with an ``AutoNormal`` guide (mean-field normal in the
  unconstrained space) and ``Trace_ELBO`` with reparameterised gradients. This needs a
  likelihood differentiable in the latents; the goal models provide one by interpolating a
  common-random-number likelihood table (a differentiable relaxation, see
  :mod:`goalbayes.models.goal`).
* :func:`importance_posterior` -- self-normalised importance sampling with the prior as the
  proposal, vectorised over particles; reports the effective sample size and the log
  evidence ``log mean_s w_s``.

Conventions: observations live in ``pyro.plate("observations", n_obs)``; every site in
that plate contributes to the per-observation log-likelihood. Pure: no I/O; imports no
model or experiment.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import pyro
import torch
from pyro import poutine
from pyro.infer import SVI, Trace_ELBO, TraceEnum_ELBO, config_enumerate
from pyro.infer.autoguide import AutoNormal
from pyro.poutine.util import site_is_subsample

__all__ = [
    "GoalPosterior",
    "enumerate_posterior",
    "enumeration_marginals",
    "importance_posterior",
    "svi_posterior",
    "weighted_hdi",
]

OBS_PLATE = "observations"


def weighted_hdi(
    values: np.ndarray, weights: np.ndarray, prob: float = 0.94
) -> tuple[float, float]:
    """Shortest interval ``[a, b]`` of atoms holding at least ``prob`` of the weight.

    Args:
        values: ``(S,)`` atom values.
        weights: ``(S,)`` non-negative weights (normalised inside).
        prob: Mass in ``(0, 1]``.
    """
    if not 0 < prob <= 1:
        raise ValueError(f"prob must be in (0, 1], got {prob}")
    order = np.argsort(values, kind="stable")
    v = np.asarray(values, dtype=np.float64)[order]
    w = np.asarray(weights, dtype=np.float64)[order]
    w = w / w.sum()
    c = np.concatenate([[0.0], np.cumsum(w)])
    best = (v[0], v[-1])
    j = 0
    width = np.inf
    for i in range(len(v)):
        j = max(j, i)
        while j < len(v) and c[j + 1] - c[i] < prob - 1e-12:
            j += 1
        if j >= len(v):
            break
        if v[j] - v[i] < width:
            width = v[j] - v[i]
            best = (float(v[i]), float(v[j]))
    return best


@dataclass
class GoalPosterior:
    """A posterior as weighted atoms over named latents.

    Attributes:
        values: ``name -> (S,)`` atom values (grid points, or samples).
        weights: ``(S,)`` normalised posterior weights (uniform for SVI samples).
        log_lik: ``(S, n_obs)`` per-observation log-likelihood of every atom.
        prior_values: ``name -> (P,)`` prior atoms (grid points or prior draws).
        prior_weights: ``(P,)`` their normalised weights.
        engine: ``"grid"``, ``"svi"`` or ``"importance"``.
        target: The main latent (``"G"``).
        log_evidence: ``log p(data)`` (exact on the grid; importance estimate; the final
            ELBO, a lower bound, for SVI).
        ess: Effective sample size of the weights (``1 / sum w^2``).
        constant_data: Arrays recorded in arviz' ``constant_data`` (grid, counts, ...).
        settings: Scalars describing the run (engine, tempering, body, ...).
    """

    values: dict[str, np.ndarray]
    weights: np.ndarray
    log_lik: np.ndarray
    prior_values: dict[str, np.ndarray]
    prior_weights: np.ndarray
    engine: str
    target: str = "G"
    log_evidence: float = float("nan")
    ess: float = float("nan")
    constant_data: dict[str, Any] = field(default_factory=dict)
    settings: dict[str, Any] = field(default_factory=dict)

    @property
    def names(self) -> list[str]:
        return list(self.values)

    def _v(self, name: str | None) -> np.ndarray:
        name = self.target if name is None else name
        if name not in self.values:
            raise ValueError(f"unknown latent {name!r}; have {self.names}")
        return self.values[name]

    def cdf(self, x: float, name: str | None = None) -> float:
        """``P(name <= x)``."""
        return float(self.weights[self._v(name) <= x].sum())

    def prob_below(self, x: float, name: str | None = None) -> float:
        """``P(name < x)`` (strict)."""
        return float(self.weights[self._v(name) < x].sum())

    def mean(self, name: str | None = None) -> float:
        return float(np.sum(self.weights * self._v(name)))

    def sd(self, name: str | None = None) -> float:
        v = self._v(name)
        m = np.sum(self.weights * v)
        return float(np.sqrt(max(np.sum(self.weights * (v - m) ** 2), 0.0)))

    def hdi(self, prob: float = 0.94, name: str | None = None) -> tuple[float, float]:
        """Shortest interval with posterior mass >= ``prob`` (see :func:`weighted_hdi`)."""
        return weighted_hdi(self._v(name), self.weights, prob)

    def marginal(self, name: str | None = None) -> tuple[np.ndarray, np.ndarray]:
        """Distinct values of a latent and their posterior probabilities (grid marginal)."""
        v = self._v(name)
        uniq, inv = np.unique(v, return_inverse=True)
        return uniq, np.bincount(inv, weights=self.weights, minlength=len(uniq))

    def sample(self, n: int, seed: int = 0, *, all_latents: bool = False):
        """``n`` draws (resampled atoms): ``(n,)`` of the target, or ``name -> (n,)``."""
        idx = self.sample_indices(n, seed)
        if all_latents:
            return {k: v[idx] for k, v in self.values.items()}
        return self._v(None)[idx]

    def sample_indices(self, n: int, seed: int = 0) -> np.ndarray:
        rng = np.random.default_rng(seed)
        return rng.choice(len(self.weights), size=int(n), p=self.weights)

    def summary(self, prob: float = 0.94, bounds: dict[str, float] | None = None):
        """A pandas table: one row per latent (mean, sd, HDI, and ``P(x < bound)``).

        Args:
            prob: HDI mass.
            bounds: ``name -> b`` adds the column ``P(< b)`` (e.g. ``{"G": theta_min}``).
        """
        import pandas as pd

        rows = []
        lo, hi = f"hdi_{100 * (1 - prob) / 2:g}%", f"hdi_{100 * (1 + prob) / 2:g}%"
        for name in self.names:
            a, b = self.hdi(prob, name)
            row = {"latent": name, "mean": self.mean(name), "sd": self.sd(name), lo: a, hi: b}
            if bounds and name in bounds:
                row[f"P(<{bounds[name]:.4g})"] = self.prob_below(bounds[name] - 1e-9, name)
            rows.append(row)
        table = pd.DataFrame(rows).set_index("latent")
        table.attrs.update(engine=self.engine, ess=self.ess, log_evidence=self.log_evidence)
        return table

    def to_inference_data(self, **kwargs: Any):
        """arviz InferenceData (see :func:`goalbayes.diagnostics.to_inference_data`)."""
        from goalbayes.diagnostics import to_inference_data

        return to_inference_data(self, **kwargs)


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
    model: Callable, *args: Any, target: str = "G", **kwargs: Any
) -> GoalPosterior:
    """Exact posterior over all discrete latent sites by parallel enumeration.

    Every enumerated site is an axis; a site may carry ``infer={"values": tensor}`` giving
    the value of each category (else the category index is the value). The model's
    observations must sit in ``pyro.plate("observations", n_obs)``.

    Returns:
        A grid :class:`GoalPosterior`: atoms are all grid combinations (C order over the
        sites in program order), with exact log evidence.
    """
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
    pw = pointwise.reshape((1,) * (ndim - pointwise.dim()) + tuple(pointwise.shape))
    obs_axis = ndim - 1  # the observation plate is dim -1 by convention
    n_obs = pw.shape[obs_axis]
    pw = pw.expand(full[:-1] + [n_obs]) if nest >= 1 else pw
    pw_np = (
        pw.permute(*perm, *[i for i in range(ndim) if i not in perm])
        .reshape([len(g) for g in grids] + [-1])
        .numpy()
    )
    log_z = float(torch.logsumexp(torch.as_tensor(log_joint).reshape(-1), 0))
    weights = np.exp(log_joint - log_z).reshape(-1)
    mesh = np.meshgrid(*grids, indexing="ij")
    values = {n: m.reshape(-1) for n, m in zip(latent, mesh, strict=True)}
    pri = np.exp(log_prior - np.logaddexp.reduce(log_prior.reshape(-1))).reshape(-1)
    return GoalPosterior(
        values=values,
        weights=weights / weights.sum(),
        log_lik=pw_np.reshape(len(weights), n_obs),
        prior_values={k: v.copy() for k, v in values.items()},
        prior_weights=pri,
        engine="grid",
        target=target,
        log_evidence=log_z,
        ess=float(1.0 / np.sum((weights / weights.sum()) ** 2)),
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
def _vectorised_trace(model: Callable, n: int, nest: int, args, kwargs, data=None):
    def wrapped():
        with pyro.plate("_particles", n, dim=-(nest + 1)):
            return model(*args, **kwargs)

    m = poutine.condition(wrapped, data=data) if data is not None else wrapped
    tr = poutine.trace(m).get_trace()
    tr.compute_log_prob()
    return tr


def _particle_summaries(tr, n: int) -> tuple[dict[str, np.ndarray], np.ndarray, np.ndarray]:
    """Latent values ``(n,)``, likelihood ``(n,)`` and pointwise ``(n, n_obs)`` of a trace."""
    values, loglik, pointwise = {}, torch.zeros(n, dtype=torch.float64), None
    for name, site in tr.nodes.items():
        if site["type"] != "sample" or site_is_subsample(site):
            continue
        if not site["is_observed"]:
            values[name] = site["value"].detach().reshape(n).numpy().astype(np.float64)
            continue
        lp = site["log_prob"].detach().to(torch.float64)
        lp = lp.reshape(n, -1)
        loglik = loglik + lp.sum(-1)
        if _in_obs_plate(site):
            pointwise = lp if pointwise is None else pointwise + lp
    if pointwise is None:
        raise ValueError(f"no site inside pyro.plate({OBS_PLATE!r}, ...)")
    return values, loglik.numpy(), pointwise.numpy()


def importance_posterior(
    model: Callable,
    *args: Any,
    num_samples: int = 2000,
    seed: int = 0,
    target: str = "G",
    **kwargs: Any,
) -> GoalPosterior:
    """Self-normalised importance sampling, the prior as the proposal.

    The model is run once, vectorised over ``num_samples`` particles (an outer plate);
    ``log w_s`` is the sum of the observed/factor sites' log-probabilities.

    Returns:
        A posterior with ``ess = 1 / sum w^2`` and ``log_evidence = log mean_s w_s``.
    """
    nest = _max_plate_nesting(model, args, kwargs)
    pyro.set_rng_seed(seed)
    tr = _vectorised_trace(model, num_samples, nest, args, kwargs)
    values, logw, pointwise = _particle_summaries(tr, num_samples)
    log_z = float(np.logaddexp.reduce(logw) - np.log(num_samples))
    w = np.exp(logw - logw.max())
    w = w / w.sum()
    pyro.set_rng_seed(seed + 1)
    prior_tr = _vectorised_trace(model, num_samples, nest, args, kwargs)
    prior_vals, _, _ = _particle_summaries(prior_tr, num_samples)
    return GoalPosterior(
        values=values,
        weights=w,
        log_lik=pointwise,
        prior_values=prior_vals,
        prior_weights=np.full(num_samples, 1.0 / num_samples),
        engine="importance",
        target=target,
        log_evidence=log_z,
        ess=float(1.0 / np.sum(w**2)),
        settings={"num_samples": num_samples, "proposal": "prior"},
    )


def svi_posterior(
    model: Callable,
    *args: Any,
    num_steps: int = 600,
    lr: float = 0.05,
    num_particles: int = 16,
    num_samples: int = 2000,
    seed: int = 0,
    target: str = "G",
    **kwargs: Any,
) -> GoalPosterior:
    """SVI with an ``AutoNormal`` guide; gradients by reparameterisation (``Trace_ELBO``).

    Valid only for a likelihood differentiable in the latents (e.g. the goal models'
    interpolated CRN table). The returned atoms are ``num_samples`` guide draws with equal
    weights; ``log_evidence`` is the ELBO averaged over the last 50 steps.
    """
    nest = _max_plate_nesting(model, args, kwargs)
    pyro.clear_param_store()
    pyro.set_rng_seed(seed)

    def bound_model():
        return model(*args, **kwargs)

    guide = AutoNormal(bound_model, init_scale=0.3)
    svi = SVI(
        bound_model,
        guide,
        pyro.optim.ClippedAdam({"lr": lr, "lrd": 0.995}),
        Trace_ELBO(num_particles=num_particles, vectorize_particles=True, max_plate_nesting=nest),
    )
    losses = [float(svi.step()) for _ in range(num_steps)]
    with torch.no_grad(), pyro.plate("_particles", num_samples, dim=-(nest + 1)):
        draws = guide()
    data = {k: v.detach() for k, v in draws.items()}
    tr = _vectorised_trace(model, num_samples, nest, args, kwargs, data=data)
    values, _, pointwise = _particle_summaries(tr, num_samples)
    for k, v in data.items():
        values[k] = v.reshape(num_samples).numpy().astype(np.float64)
    pyro.set_rng_seed(seed + 1)
    prior_tr = _vectorised_trace(model, num_samples, nest, args, kwargs)
    prior_vals, _, _ = _particle_summaries(prior_tr, num_samples)
    w = np.full(num_samples, 1.0 / num_samples)
    pyro.clear_param_store()
    return GoalPosterior(
        values=values,
        weights=w,
        log_lik=pointwise,
        prior_values=prior_vals,
        prior_weights=w.copy(),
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
