"""The one place that builds arviz objects; exact grid LOO; model comparison; SBC tests.

* :func:`to_inference_data` -- ``az.from_dict`` with the groups posterior, prior,
  log_likelihood (per observation), observed_data and constant_data. Grid and
  importance posteriors are weighted atoms; arviz needs draws, so they are resampled
  (seeded, i.i.d.) into ``num_chains x num_draws`` draws; the exact grid weights are kept in
  ``constant_data`` (``grid_posterior``).
* :func:`exact_loo` -- leave-one-out on a grid posterior computed exactly,
  ``log p(y_i | y_-i) = -log sum_g p(g | y) exp(-log p(y_i | g))`` (no PSIS), returned as
  an ``arviz.ELPDData`` so :func:`compare` / ``az.compare`` accept it.
* :func:`compare` -- ``az.compare`` over alternative models of the same observations.
* :func:`sbc_uniformity` -- chi-square test of SBC ranks.
"""

from __future__ import annotations

import warnings
from collections.abc import Mapping
from typing import Any

import numpy as np
from scipy import stats

__all__ = ["compare", "exact_loo", "psis_loo", "sbc_uniformity", "to_inference_data"]


def _az():
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", FutureWarning)
        import arviz as az
    return az


def to_inference_data(
    posterior: Any,
    *,
    num_draws: int = 500,
    num_chains: int = 4,
    seed: int = 0,
    observed: Mapping[str, np.ndarray] | None = None,
):
    """InferenceData of a :class:`~goalbayes.inference.GoalPosterior` via ``az.from_dict``.

    Args:
        posterior: The posterior (any engine).
        num_draws, num_chains: Draws per chain of the resampled posterior and prior.
        seed: Seed of the resampling.
        observed: Observed data (default: ``observation_counts`` from constant_data).

    Returns:
        ``az.InferenceData`` with groups posterior, prior, log_likelihood (variable
        ``"dof"``, dims ``(chain, draw, observation)``), observed_data, constant_data.
    """
    az = _az()
    n = num_draws * num_chains
    idx = posterior.sample_indices(n, seed)
    post = {k: v[idx].reshape(num_chains, num_draws) for k, v in posterior.values.items()}
    ll = posterior.log_lik[idx].reshape(num_chains, num_draws, -1)
    rng = np.random.default_rng(seed + 1)
    pidx = rng.choice(len(posterior.prior_weights), size=n, p=posterior.prior_weights)
    prior = {k: v[pidx].reshape(num_chains, num_draws) for k, v in posterior.prior_values.items()}
    const = dict(posterior.constant_data)
    obs_counts = const.pop("observation_counts", None)
    if observed is None:
        observed = {} if obs_counts is None else {"dof": np.asarray(obs_counts)}
    const = {k: np.asarray(v) for k, v in const.items()}
    if posterior.engine == "grid":
        const["grid_posterior"] = np.asarray(posterior.weights)
        const["grid_prior"] = np.asarray(posterior.prior_weights)
        for k, v in posterior.values.items():
            const[f"atoms_{k}"] = np.asarray(v)
    for k, v in posterior.settings.items():
        if isinstance(v, (int, float, np.floating, np.integer)) and not isinstance(v, bool):
            const[f"setting_{k}"] = np.asarray(float(v))
        elif isinstance(v, Mapping):
            for kk, vv in v.items():
                if isinstance(vv, (int, float)) and not isinstance(vv, bool):
                    const[f"setting_{k}_{kk}"] = np.asarray(float(vv))
    dims: dict[str, list[str]] = {"dof": ["observation"]}
    coords = {"observation": np.arange(ll.shape[-1])}
    obs_dims = {}
    for k, v in observed.items():
        obs_dims[k] = ["observation", "symbol_from", "symbol_to"][: np.ndim(v)]
    const_dims = {}
    for k in const:
        if k.startswith(("grid_posterior", "grid_prior", "atoms_")):
            const_dims[k] = ["atom"]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        idata = az.from_dict(
            posterior=post,
            prior=prior,
            log_likelihood={"dof": ll},
            observed_data=dict(observed),
            constant_data=const,
            coords=coords,
            dims={**dims, **obs_dims, **const_dims},
            attrs={"engine": posterior.engine, "target": posterior.target},
        )
    return idata


def psis_loo(idata: Any):
    """``az.loo(idata, pointwise=True)`` (PSIS)."""
    az = _az()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return az.loo(idata, pointwise=True)


def exact_loo(posterior: Any, idata: Any | None = None):
    """Exact leave-one-out of a grid posterior, as an ``arviz.ELPDData``.

    ``elpd_i = -logsumexp_g(log p(g | y) - ll_i(g))``; ``p_loo = lppd - elpd``; the
    standard error is ``sqrt(n) sd(elpd_i)``. Pareto k are reported as 0 (no smoothing).

    Args:
        posterior: A grid posterior (``engine == "grid"``).
        idata: Its InferenceData (built if omitted), used for the ELPDData's layout.

    Raises:
        ValueError: if the posterior is not a grid posterior.
    """
    from scipy.special import logsumexp

    if posterior.engine != "grid":
        raise ValueError("exact LOO needs a grid posterior (engine='grid')")
    idata = to_inference_data(posterior) if idata is None else idata
    ref = psis_loo(idata)
    logw = np.log(np.maximum(posterior.weights, 1e-300))[:, None]
    ll = posterior.log_lik
    elpd_i = -logsumexp(logw - ll, axis=0)
    lppd_i = logsumexp(logw + ll, axis=0)
    n = ll.shape[1]
    out = ref.copy()
    out["elpd_loo"] = float(elpd_i.sum())
    out["se"] = float(np.sqrt(n * np.var(elpd_i)))
    out["p_loo"] = float((lppd_i - elpd_i).sum())
    out["loo_i"] = ref["loo_i"].copy(data=elpd_i)
    out["pareto_k"] = ref["pareto_k"].copy(data=np.zeros(n))
    out["warning"] = False
    return out


def compare(models: Mapping[str, Any], *, exact: bool = True):
    """``az.compare`` of alternative models of the same observations.

    Args:
        models: ``name -> GoalPosterior`` (or InferenceData / ELPDData).
        exact: Use :func:`exact_loo` for grid posteriors (PSIS-LOO otherwise).

    Returns:
        The ``az.compare`` DataFrame (ranked by elpd_loo).
    """
    az = _az()
    elpds = {}
    for name, m in models.items():
        if hasattr(m, "engine"):
            idata = m.to_inference_data()
            elpds[name] = exact_loo(m, idata) if exact and m.engine == "grid" else psis_loo(idata)
        elif hasattr(m, "posterior"):
            elpds[name] = psis_loo(m)
        else:
            elpds[name] = m
    n_obs = {len(np.asarray(e["loo_i"])) for e in elpds.values()}
    if len(n_obs) > 1:
        raise ValueError(f"models must score the same observations, got counts {sorted(n_obs)}")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return az.compare(elpds, ic="loo")


def sbc_uniformity(
    ranks: np.ndarray, num_ranks: int, num_bins: int | None = None
) -> dict[str, Any]:
    """Chi-square test that SBC ranks in ``{0, ..., num_ranks - 1}`` are uniform.

    Args:
        ranks: ``(R,)`` integer ranks.
        num_ranks: Number of possible rank values ``L + 1``.
        num_bins: Bins for the test (default: ``min(num_ranks, max(R // 5, 2))``).

    Returns:
        ``{"chi2", "df", "p_value", "counts", "num_bins"}``.
    """
    ranks = np.asarray(ranks, dtype=np.int64)
    bins = num_bins or int(min(num_ranks, max(len(ranks) // 5, 2)))
    edges = np.linspace(0, num_ranks, bins + 1)
    counts, _ = np.histogram(ranks, bins=edges)
    expected = len(ranks) * np.diff(edges) / num_ranks
    chi2 = float(((counts - expected) ** 2 / expected).sum())
    return {
        "chi2": chi2,
        "df": bins - 1,
        "p_value": float(stats.chi2.sf(chi2, bins - 1)),
        "counts": counts.tolist(),
        "num_bins": bins,
    }
