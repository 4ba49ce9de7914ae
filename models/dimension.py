"""Pyro form of the Weibull-gamma dimension mixture (docs/science.md §4.1).

The same generative model as :class:`goalbayes.dimension.WeibullGammaMixture`, written as
a Pyro program over the *scaled* K-NN distance vectors (``(N, K)``, as returned by
``WeibullGammaMixture.neighbor_distances``)::

    weights            ~ Dirichlet(1, ..., 1)                       (M,)
    d_m, a_m, b_m      ~ prior on (0, inf)          plate "components" (M,)
    for each point n   (plate "points", N):
        z_n            ~ Categorical(weights)       enumerated in parallel
        r_n | z_n      ~ WeibullGamma(d_z, a_z, b_z * rate_scale, K)

With the default ``prior="flat"`` the priors are uniform on the same box the EM keeps
(``d`` in ``dimension_bounds``, ``a`` in ``SHAPE_BOUNDS`` = [1e-3, 1e4], ``b`` improper
uniform on (0, inf); the Dirichlet with unit concentration is flat on the simplex), so the
MAP estimate is the constrained maximum-likelihood estimate that EM computes, which
:func:`fit_map` and the tests use to cross-check the EM fit. (Without the bound on ``a``
an optimiser can wander onto the flat Poisson-limit plateau ``a -> inf``.)
``prior="lognormal"`` puts weakly informative LogNormal priors on ``d``, ``a``, ``b``
(proper, so the model can be sampled). ``rate_scale`` applies the reference-size
convention of the engine: a reference set of ``N'`` points is scored with ``b N / N'``.

Pure: no I/O; imports only the engine.
"""

from __future__ import annotations

from functools import partial
from typing import Any

import numpy as np
import pyro
import pyro.distributions as dist
import torch
from pyro import poutine
from pyro.infer import SVI, TraceEnum_ELBO, config_enumerate
from pyro.infer.autoguide import AutoDelta
from pyro.infer.autoguide.initialization import init_to_value
from scipy.special import digamma, polygamma

from goalbayes._validation import check_choice
from goalbayes.dimension import SHAPE_BOUNDS, WeibullGamma, inverse_trigamma, local_dimension

__all__ = ["default_init", "fit_map", "weibull_gamma_mixture"]

_PRIORS = ("flat", "lognormal")


class _FlatPositive(dist.ImproperUniform):
    """Improper flat density on (0, inf) whose log-density keeps the value's dtype.

    (Pyro's ``ImproperUniform`` returns float32 zeros, which ``TraceEnum_ELBO`` then
    refuses to contract with the float64 likelihood.)
    """

    def log_prob(self, value: torch.Tensor) -> torch.Tensor:
        shape = value.shape[: value.dim() - len(self.event_shape)]
        return torch.zeros(shape, dtype=value.dtype, device=value.device)


def _prior(
    prior: str, loc: float, scale: float, box: tuple[float, float] | None
) -> dist.Distribution:
    """A scalar prior on (0, inf), broadcast by the enclosing plate.

    ``"flat"``: uniform on ``box`` (the engine's guard for that parameter) or, without a
    box, improper uniform on (0, inf); ``"lognormal"``: LogNormal(loc, scale).
    """
    if prior == "lognormal":
        return dist.LogNormal(torch.tensor(loc, dtype=torch.float64), scale)
    if box is None:
        return _FlatPositive(dist.constraints.positive, (), ())
    lo, hi = (torch.tensor(v, dtype=torch.float64) for v in box)
    return dist.Uniform(lo, hi)


@config_enumerate
def weibull_gamma_mixture(
    distances: torch.Tensor | None,
    num_components: int,
    *,
    num_points: int | None = None,
    num_neighbors: int | None = None,
    prior: str = "flat",
    rate_scale: float = 1.0,
    dimension_bounds: tuple[float, float] = (0.01, 100.0),
) -> torch.Tensor:
    """The Weibull-gamma mixture as a Pyro model.

    Args:
        distances: ``(N, K)`` float64 scaled K-NN distances (ascending rows), or ``None``
            to sample (needs ``prior="lognormal"``, ``num_points`` and ``num_neighbors``).
        num_components: M.
        num_points: N when ``distances`` is None.
        num_neighbors: K when ``distances`` is None.
        prior: ``"flat"`` (MAP = MLE on the engine's parameter box) or ``"lognormal"``.
        rate_scale: Multiplies every rate (``N_fit / N'`` for a reference set of ``N'``).
        dimension_bounds: Support of the flat prior on ``d`` (as in the estimator).

    Returns:
        The ``(N, K)`` distances (observed or sampled).

    Sites: ``weights`` (M,), ``dimension``, ``shape``, ``rate`` (plate ``components``),
    ``assignment`` (plate ``points``, enumerated), ``obs``.
    """
    check_choice("prior", prior, _PRIORS)
    if distances is not None:
        if distances.ndim != 2:
            raise ValueError(f"distances must be (N, K), got shape {tuple(distances.shape)}")
        num_points, num_neighbors = distances.shape
    elif prior == "flat" or num_points is None or num_neighbors is None:
        raise ValueError(
            "sampling (distances=None) needs prior='lognormal', num_points and num_neighbors"
        )
    m = int(num_components)
    weights = pyro.sample("weights", dist.Dirichlet(torch.ones(m, dtype=torch.float64)))
    with pyro.plate("components", m):
        dimension = pyro.sample("dimension", _prior(prior, 0.5, 1.0, dimension_bounds))
        shape = pyro.sample("shape", _prior(prior, 1.5, 2.0, SHAPE_BOUNDS))
        rate = pyro.sample("rate", _prior(prior, 0.0, 5.0, None))
    with pyro.plate("points", num_points):
        z = pyro.sample("assignment", dist.Categorical(weights))
        return pyro.sample(
            "obs",
            WeibullGamma(dimension[z], shape[z], rate[z] * rate_scale, int(num_neighbors)),
            obs=distances,
        )


def default_init(distances: Any, num_components: int) -> dict[str, torch.Tensor]:
    """A data-driven starting point, computed here independently of EM.

    The points are split into M equal groups by their local (Hill) dimension; per group,
    ``d`` is the pooled Hill estimate ``(K - 1) n / sum log(r_K / r_k)``, and ``a, b``
    match the mean and variance of ``log r_K^d = log Gamma(K, 1) - log lambda``
    (``var = psi_1(K) + psi_1(a)``, ``mean = psi(K) - psi(a) + log b``).

    Args:
        distances: ``(N, K)`` scaled distances, ``K >= 2``.
        num_components: M.

    Returns:
        Initial values for the sites ``weights``, ``dimension``, ``shape``, ``rate``.
    """
    r = np.asarray(distances, dtype=np.float64)
    k = r.shape[1]
    if k < 2:
        raise ValueError("default_init needs K >= 2 neighbours; pass init= for K = 1")
    local = local_dimension(r)
    groups = np.array_split(np.argsort(local, kind="stable"), num_components)
    log_r = np.log(r)
    gap = k * log_r[:, -1] - log_r.sum(axis=1)
    d, a, log_b = (np.empty(num_components) for _ in range(3))
    for m, idx in enumerate(groups):
        d[m] = (k - 1) * idx.size / max(gap[idx].sum(), 1e-12)
        y = d[m] * log_r[idx, -1]
        v = max(y.var() - polygamma(1, k), 1e-3)
        a[m] = min(float(inverse_trigamma(v, floor=1e-3)), SHAPE_BOUNDS[1] / 2)
        log_b[m] = y.mean() - digamma(k) + digamma(a[m])
    t = partial(torch.tensor, dtype=torch.float64)
    return {
        "weights": t(np.full(num_components, 1.0 / num_components)),
        "dimension": t(d),
        "shape": t(a),
        "rate": t(np.exp(log_b)),
    }


def fit_map(
    distances: Any,
    num_components: int,
    *,
    init: dict[str, Any] | None = None,
    optimizer: str = "lbfgs",
    num_steps: int = 200,
    lr: float | None = None,
    prior: str = "flat",
    dimension_bounds: tuple[float, float] = (0.01, 100.0),
    seed: int = 0,
) -> dict[str, Any]:
    """MAP fit of :func:`weibull_gamma_mixture` with ``TraceEnum_ELBO`` and ``AutoDelta``.

    The assignments are enumerated exactly, so the loss is deterministic; ``"lbfgs"``
    minimises ``TraceEnum_ELBO.differentiable_loss`` with torch's L-BFGS (strong-Wolfe
    line search), ``"adam"`` runs ordinary ``SVI`` steps.

    Args:
        distances: ``(N, K)`` scaled distances.
        num_components: M.
        init: Starting values (default :func:`default_init`); with the flat prior, ``d``
            and ``a`` are moved just inside their (open) boxes, so an EM solution with
            ``a`` at its bound can be passed as is.
        optimizer: ``"lbfgs"`` or ``"adam"``.
        num_steps: L-BFGS outer iterations or Adam steps.
        lr: Learning rate (default 1.0 for L-BFGS, 0.02 for Adam).
        prior: See :func:`weibull_gamma_mixture`.
        dimension_bounds: See :func:`weibull_gamma_mixture`.
        seed: Kept for compatibility: the fit draws no random numbers (the assignments
            are enumerated, the optimisers are deterministic), and no global seed or
            parameter store is touched.

    Returns:
        ``weights``, ``dimensions``, ``shapes``, ``rates`` (numpy ``(M,)``, sorted by
        dimension), the final ``loss`` (negative log joint: for ``prior="flat"`` the
        negative log-likelihood plus the constant ``M log((d_hi - d_lo)(a_hi - a_lo))``
        of the uniform priors) and the ``losses`` trace.
    """
    check_choice("optimizer", optimizer, ("lbfgs", "adam"))
    r = torch.as_tensor(np.asarray(distances, dtype=np.float64))
    # A private parameter store: the caller's global store is neither read nor cleared.
    with pyro.get_param_store().scope():
        start = init if init is not None else default_init(r.numpy(), num_components)
        start = {k: torch.as_tensor(v, dtype=torch.float64) for k, v in start.items()}
        if prior == "flat":
            for site, (lo, hi) in (("dimension", dimension_bounds), ("shape", SHAPE_BOUNDS)):
                start[site] = start[site].clamp(lo * (1 + 1e-9), hi * (1 - 1e-9))
        model = partial(
            weibull_gamma_mixture,
            num_components=num_components,
            prior=prior,
            dimension_bounds=dimension_bounds,
        )
        guide = AutoDelta(
            poutine.block(model, hide=["assignment", "obs"]),
            init_loc_fn=init_to_value(values=start),
        )
        elbo = TraceEnum_ELBO(max_plate_nesting=1)
        losses: list[float] = []
        guide(r)  # create the parameters
        params = [p.unconstrained() for p in pyro.get_param_store().values()]
        if optimizer == "lbfgs":
            opt = torch.optim.LBFGS(
                params,
                lr=1.0 if lr is None else lr,
                max_iter=20,
                history_size=20,
                tolerance_grad=1e-10,
                tolerance_change=1e-12,
                line_search_fn="strong_wolfe",
            )

            def closure() -> torch.Tensor:
                opt.zero_grad()
                loss = elbo.differentiable_loss(model, guide, r)
                loss.backward()
                return loss

            for _ in range(num_steps):
                loss = float(opt.step(closure).detach())
                if losses and abs(losses[-1] - loss) < 1e-8:
                    losses.append(loss)
                    break
                losses.append(loss)
        else:
            svi = SVI(model, guide, pyro.optim.Adam({"lr": 0.02 if lr is None else lr}), elbo)
            for _ in range(num_steps):
                losses.append(float(svi.step(r)))
        final = float(elbo.loss(model, guide, r))
        with torch.no_grad():
            values = guide.median(r)
    d = values["dimension"].numpy()
    order = np.argsort(d, kind="stable")
    return {
        "weights": values["weights"].numpy()[order],
        "dimensions": d[order],
        "shapes": values["shape"].numpy()[order],
        "rates": values["rate"].numpy()[order],
        "loss": final,
        "losses": losses,
    }
