"""The one place that builds arviz objects; exact grid LOO; model comparison; SBC.

* :func:`to_inference_data` -- ``az.from_dict`` with the groups posterior, prior,
  log_likelihood (per observation), observed_data, constant_data and, when the posterior
  carries a predictive simulator, prior_predictive and posterior_predictive (so
  ``az.plot_ppc`` and ``az.plot_loo_pit`` work). Grid and importance posteriors are
  weighted atoms; arviz needs draws, so they are resampled (seeded, i.i.d.). No engine
  here is a Markov chain, so the draws are stored as **one chain** by default: arviz'
  ``r_hat`` (which compares chains) is NaN, and ``ess_bulk`` is about the number of draws,
  the effective size of an i.i.d. resample (the Monte-Carlo error of estimates computed
  from the draws), not a convergence diagnostic. For a grid posterior the exact numbers
  are :meth:`~goalbayes.inference.GoalPosterior.summary`'s; the posterior group's
  ``attrs["chain_statistics"]`` says so. For a grid posterior the exact weights, the atoms
  and the per-atom x per-observation log-likelihood table are kept in ``constant_data`` (so
  exact LOO can be recomputed from the saved file), and every latent also appears as the
  integer grid index ``<name>_index``, which arviz plots as bars. Scalar observables (one
  value per recording, e.g. ``hits_per_minute``, ``mean_energy``) are not observed_data,
  where ``az.plot_ppc`` would draw an empty panel (a density of one value): their
  predictive draws are in posterior_predictive / prior_predictive (dims ``(chain,
  draw)``) and their observed value in ``constant_data["observed_<name>"]``; plot one with
  ``az.plot_posterior(idata.posterior_predictive, var_names=[name], ref_val=...)``. Run
  settings go to ``attrs``, with the log evidence and the hash of the observed series
  (``observation_sha256``, which :func:`compare` uses to decide "same recording").
* :func:`online_inference_data` -- the posterior after every swing of an online run
  (:class:`goalbayes.models.online.OnlineSequence`) as one InferenceData with a ``swing``
  dimension: resampled draws of G per swing, the exact grid weights, P(infeasible), the
  mean, the 90 % interval and the observation time of every swing.
* :func:`exact_loo` -- leave-one-out on a grid posterior computed exactly,
  ``log p(y_i | y_-i) = -log sum_g p(g | y) exp(-log p(y_i | g, y_-i))`` (no PSIS), from a
  posterior or a saved InferenceData, as an ``arviz.ELPDData``.
* :func:`compare` -- ``az.compare`` over models of the *same* observations (refused
  otherwise), exact LOO for grid posteriors, arviz' warnings shown.
* :func:`sbc` -- simulation-based calibration through the inference itself; ranks of the
  target and of the indicator ``target < bound``, coverage per side;
  :func:`sbc_uniformity` -- chi-square test of ranks.
"""

from __future__ import annotations

import sys
import warnings
from collections.abc import Callable, Mapping, Sequence
from typing import Any

import numpy as np
from scipy import stats
from scipy.special import logsumexp

__all__ = [
    "compare",
    "exact_loo",
    "online_inference_data",
    "psis_loo",
    "sbc",
    "sbc_replicate",
    "sbc_summary",
    "sbc_uniformity",
    "to_inference_data",
]

GRID_NOTE = (
    "grid posterior: draws are i.i.d. resamples of exact grid weights; r_hat and ess carry "
    "no information; <name>_index is the grid index (discrete)"
)
#: ``attrs["chain_statistics"]`` of the posterior group.
CHAIN_NOTE = (
    "none: the draws are i.i.d. (resampled atoms or guide draws), stored as one chain; r_hat "
    "is undefined and ess is the size of the resample, not a convergence diagnostic"
)
#: Where a run records the hash of the observed series (attrs / settings).
OBSERVATION_HASH = "observation_sha256"


def series_hash(*arrays: Any) -> str:
    """A short SHA-256 of raw observed arrays (as float64 bytes, with their shapes): what
    makes two runs "the same recording" whatever each run assumed about the body."""
    import hashlib

    h = hashlib.sha256()
    for a in arrays:
        a = np.ascontiguousarray(np.asarray(a, dtype=np.float64))
        h.update(repr(a.shape).encode())
        h.update(a.tobytes())
    return h.hexdigest()[:16]


def _az():
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", FutureWarning)
        import arviz as az
    return az


def _flat_settings(settings: Mapping[str, Any]) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for k, v in settings.items():
        if isinstance(v, Mapping):
            for kk, vv in _flat_settings(v).items():
                out[f"{k}_{kk}"] = vv
        elif isinstance(v, (bool, np.bool_)):
            out[k] = int(v)
        elif isinstance(v, (int, float, str, np.integer, np.floating)):
            out[k] = v.item() if isinstance(v, np.generic) else v
        elif isinstance(v, (list, tuple)) and all(isinstance(x, str) for x in v):
            out[k] = ", ".join(v)
    return out


def to_inference_data(
    posterior: Any,
    *,
    num_draws: int = 2000,
    num_chains: int = 1,
    seed: int = 0,
    observed: Mapping[str, np.ndarray] | None = None,
    predictive: bool = True,
    progress: bool | None = None,
):
    """InferenceData of a :class:`~goalbayes.inference.GoalPosterior` via ``az.from_dict``.

    Args:
        posterior: The posterior (any engine).
        num_draws, num_chains: Draws per chain of the resampled posterior and prior
            (i.i.d.; default one chain of 2000, see the module docstring).
        seed: Seed of the resampling and of the predictive simulations.
        observed: Observed data (default: the posterior's ``observed``, else
            ``observation_counts`` from constant_data).
        predictive: Add prior/posterior predictive groups when the posterior has a
            predictive simulator (one simulation per draw: for the pendulum models
            ``2 x num_draws`` simulated movements, the slow part).
        progress: A tqdm bar over the two predictive groups; ``None``: on when stderr is
            a terminal.

    Returns:
        ``az.InferenceData``; the log-likelihood variable is named after the observed
        site (``settings["observation_site"]``, default ``"y"``), dims ``(chain, draw,
        observation)``.
    """
    az = _az()
    n = num_draws * num_chains
    idx = posterior.sample_indices(n, seed)
    shape = (num_chains, num_draws)
    post = {k: v[idx].reshape(shape) for k, v in posterior.values.items()}
    ll = posterior.log_lik[idx].reshape(*shape, -1)
    rng = np.random.default_rng(seed + 1)
    pidx = rng.choice(len(posterior.prior_weights), size=n, p=posterior.prior_weights)
    prior = {k: v[pidx].reshape(shape) for k, v in posterior.prior_values.items()}
    const = {k: np.asarray(v) for k, v in posterior.constant_data.items()}
    obs_counts = const.pop("observation_counts", None)
    if observed is None:
        observed = dict(getattr(posterior, "observed", {}) or {})
        if not observed and obs_counts is not None:
            observed = {"y": obs_counts}
    site = posterior.settings.get("observation_site", "y")
    attrs = {"engine": posterior.engine, "target": posterior.target}
    attrs.update({f"setting_{k}": v for k, v in _flat_settings(posterior.settings).items()})
    if np.isfinite(posterior.log_evidence):
        attrs["log_evidence"] = float(posterior.log_evidence)
    if OBSERVATION_HASH in posterior.settings:
        attrs[OBSERVATION_HASH] = str(posterior.settings[OBSERVATION_HASH])
    if posterior.engine == "grid":
        const["grid_posterior"] = np.asarray(posterior.weights)
        const["grid_prior"] = np.asarray(posterior.prior_weights)
        const["atom_log_lik"] = np.asarray(posterior.log_lik)
        for k, v in posterior.values.items():
            const[f"atoms_{k}"] = np.asarray(v)
            grid = np.unique(v)
            post[f"{k}_index"] = np.searchsorted(grid, post[k]).astype(np.int64)
            prior[f"{k}_index"] = np.searchsorted(grid, prior[k]).astype(np.int64)
        attrs["discrete_latents"] = ", ".join(posterior.values)
        attrs["note"] = GRID_NOTE
    groups: dict[str, Any] = {}
    if predictive and getattr(posterior, "predictive", None) is not None:
        draws = {k: v[idx] for k, v in posterior.values.items()}
        pdraws = {k: v[pidx] for k, v in posterior.prior_values.items()}
        from tqdm.auto import tqdm

        plan = (("posterior_predictive", draws, seed), ("prior_predictive", pdraws, seed + 1))
        on = (
            progress
            if progress is not None
            else bool(getattr(sys.stderr, "isatty", None) and sys.stderr.isatty())
        )
        for group, d, s in tqdm(plan, desc="predictive draws", disable=not on):
            sim = posterior.predictive(d, s)
            groups[group] = {
                k: np.asarray(v).reshape(*shape, *np.shape(v)[1:]) for k, v in sim.items()
            }
    # one value per recording: predictive draws (chain, draw), observed value to constant_data
    observed = dict(observed)
    scored = {site, *getattr(posterior, "site_log_lik", {})}
    scalars = {}
    for k in [k for k, v in observed.items() if np.size(v) == 1 and k not in scored]:
        scalars[f"observed_{k}"] = float(np.asarray(observed.pop(k)).reshape(()))
        for g in groups.values():
            if k in g and g[k].size == n:
                g[k] = g[k].reshape(shape)
    n_obs = ll.shape[-1]
    coords = {"observation": np.arange(n_obs)}
    dims: dict[str, list[str]] = {site: ["observation"]}
    for k, v in observed.items():
        nd = np.ndim(v)
        if nd and np.shape(v)[0] == n_obs:
            dims[k] = ["observation", "symbol_from", "symbol_to"][:nd]
        elif nd:
            dims[k] = [f"{k}_dim_{i}" for i in range(nd)]
    for k in const:
        if k.startswith(("grid_posterior", "grid_prior", "atoms_")):
            dims[k] = ["atom"]
        elif k == "atom_log_lik":
            dims[k] = ["atom", "observation"]
    idata = az.from_dict(
        posterior=post,
        prior=prior,
        log_likelihood={site: ll},
        observed_data=observed,
        constant_data=const,
        coords=coords,
        dims=dims,
        attrs=attrs,
        **groups,
    )
    idata.posterior.attrs["chain_statistics"] = CHAIN_NOTE
    if scalars:  # 0-d variables (az.from_dict would give each a dimension of length 1)
        if not hasattr(idata, "constant_data"):
            import xarray as xr

            idata.add_groups(constant_data=xr.Dataset())
        for k, v in scalars.items():
            idata.constant_data[k] = ((), v)
    return idata


def online_inference_data(sequence: Any, *, num_draws: int = 1000, seed: int = 0):
    """InferenceData of an online run: the posterior after every swing (``az.from_dict``).

    Args:
        sequence: An :class:`~goalbayes.models.online.OnlineSequence` (its ``posteriors``,
            one grid posterior per completed swing, and ``records``).
        num_draws: Draws of G per swing (i.i.d. resamples of the exact grid weights; one
            chain, see the module docstring).
        seed: Seed of the resampling (swing ``n`` uses ``seed + n``).

    Returns:
        ``az.InferenceData``: ``posterior["G"]`` dims ``(chain, draw, swing)``;
        ``constant_data`` holds ``grid_posterior`` ``(swing, goal)``, ``goal``,
        ``p_infeasible``, ``posterior_mean``, ``interval_low`` / ``interval_high`` (90 %
        HDI) and ``time`` (s) per swing; ``attrs`` the preparation's settings.

    Raises:
        ValueError: if no swing was completed.
    """
    az = _az()
    posts = list(sequence.posteriors)
    if not posts:
        raise ValueError("no complete swing: nothing to store")
    draws = np.stack([p.sample(num_draws, seed=seed + n) for n, p in enumerate(posts)], axis=-1)[
        None
    ]  # (1, draw, swing)
    goals = np.asarray(posts[0].values["G"], dtype=np.float64)
    recs = list(sequence.records)
    const = {
        "goal": goals,
        "grid_posterior": np.stack([np.asarray(p.weights) for p in posts]),
        "grid_prior": np.asarray(posts[0].prior_weights),
        "p_infeasible": np.array([r.p_infeasible for r in recs]),
        "posterior_mean": np.array([r.mean for r in recs]),
        "interval_low": np.array([r.low for r in recs]),
        "interval_high": np.array([r.high for r in recs]),
        "time": np.array([r.time for r in recs]),
    }
    dims = {"G": ["swing"], "goal": ["atom"], "grid_posterior": ["swing", "atom"],
            "grid_prior": ["atom"]}  # fmt: skip
    dims |= {k: ["swing"] for k in const if k not in dims}
    attrs = {"engine": "grid", "target": "G", "note": GRID_NOTE, "online": 1,
             "theta_min": float(sequence.theta_min),
             "preparation_seconds": float(sequence.preparation_seconds)}  # fmt: skip
    attrs.update({f"setting_{k}": v for k, v in _flat_settings(sequence.settings).items()})
    idata = az.from_dict(
        posterior={"G": draws},
        constant_data=const,
        coords={"swing": np.arange(len(posts)), "atom": np.arange(len(goals))},
        dims=dims,
        attrs=attrs,
    )
    idata.posterior.attrs["chain_statistics"] = CHAIN_NOTE
    return idata


def psis_loo(idata: Any):
    """``az.loo(idata, pointwise=True)`` (PSIS); arviz' warnings are shown."""
    return _az().loo(idata, pointwise=True)


def _site_log_lik(model: Any, sites: Sequence[str] | None) -> np.ndarray:
    """``(S, n_obs)``: the whole log-likelihood, or the sum of the named sites' parts."""
    if sites is None:
        return np.asarray(model.log_lik)
    parts = getattr(model, "site_log_lik", {}) or {}
    missing = [k for k in sites if k not in parts]
    if missing:
        raise ValueError(
            f"the model has no observed site {missing[0]!r}; it has {sorted(parts) or 'none'}"
        )
    return sum(np.asarray(parts[k]) for k in sites)


def _grid_parts(
    model: Any, sites: Sequence[str] | None = None
) -> tuple[np.ndarray, np.ndarray] | None:
    """``(weights (S,), log_lik (S, n_obs))`` of a grid posterior or a saved grid idata."""
    if getattr(model, "engine", None) == "grid" and hasattr(model, "log_lik"):
        return np.asarray(model.weights), _site_log_lik(model, sites)
    const = getattr(model, "constant_data", None)
    if const is not None and hasattr(const, "data_vars"):
        if "atom_log_lik" in const and "grid_posterior" in const:
            return const["grid_posterior"].values, const["atom_log_lik"].values
    return None


def exact_loo(posterior: Any, idata: Any | None = None, sites: Sequence[str] | None = None):
    """Exact leave-one-out of a grid posterior, as an ``arviz.ELPDData``.

    ``elpd_i = -logsumexp_g(log p(g | y) - ll_i(g))`` where ``ll_i(g)`` is the atom's
    log-likelihood of observation ``i`` given the others (for conditionally independent
    observations simply ``log p(y_i | g)``); ``p_loo = lppd - elpd``; the standard error is
    ``sqrt(n) sd(elpd_i)``; Pareto k are 0 (no smoothing).

    Args:
        posterior: A grid posterior, or an InferenceData saved from one (it holds
            ``constant_data.atom_log_lik`` and ``grid_posterior``).
        idata: Its InferenceData, used for the ELPDData's layout (built if omitted).
        sites: Score only these observed sites (their parts of the log-likelihood,
            :attr:`~goalbayes.inference.GoalPosterior.site_log_lik`): the predictive
            density of those observations of a left-out unit given everything else.

    Raises:
        ValueError: if the input is not (from) a grid posterior, or lacks a named site.
    """
    parts = _grid_parts(posterior, sites)
    if parts is None:
        raise ValueError(
            "exact LOO needs a grid posterior (engine='grid') or an InferenceData saved from "
            "one (constant_data.atom_log_lik)"
        )
    az = _az()
    if idata is None:
        idata = (
            posterior
            if hasattr(posterior, "posterior")
            else to_inference_data(posterior, predictive=False)
        )
    with warnings.catch_warnings():
        # only the layout of this object is used; its PSIS values are replaced below
        warnings.simplefilter("ignore", UserWarning)
        ref = az.loo(idata, pointwise=True)
    w, ll = parts
    logw = np.log(np.maximum(w, 1e-300))[:, None]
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


def _observed(model: Any) -> dict[str, np.ndarray] | None:
    """The observations a model scores (scalar summaries of the recording left out: they
    are derived under each run's assumed body, e.g. hits_per_minute under its barrier)."""
    obs = None
    if isinstance(getattr(model, "observed", None), Mapping) and model.observed:
        obs = {k: np.asarray(v) for k, v in model.observed.items()}
    elif hasattr(model, "observed_data"):
        obs = {k: model.observed_data[k].values for k in model.observed_data.data_vars}
    else:
        const = getattr(model, "constant_data", None)
        if isinstance(const, Mapping) and "observation_counts" in const:
            obs = {"y": np.asarray(const["observation_counts"])}
    if obs is None:
        return None
    return {k: v for k, v in obs.items() if np.size(v) != 1} or obs


def observation_hash(model: Any) -> str | None:
    """The hash of the raw observed series a posterior or saved InferenceData was computed
    from (``settings`` / ``attrs`` :data:`OBSERVATION_HASH`), or ``None``."""
    settings = getattr(model, "settings", None)
    if isinstance(settings, Mapping) and OBSERVATION_HASH in settings:
        return str(settings[OBSERVATION_HASH])
    attrs = getattr(model, "attrs", None)
    if isinstance(attrs, Mapping) and OBSERVATION_HASH in attrs:
        return str(attrs[OBSERVATION_HASH])
    return None


def _pooled_alphabets(models: Mapping[str, Any]) -> list[str]:
    """Names of the posteriors whose demonstration was symbolised in an alphabet pooled with
    their own imitator's candidates (``settings["body_invariance"]``, goalbayes.models
    .other_body): their observations differ between imitators."""
    out = []
    for name, m in models.items():
        record = (getattr(m, "settings", None) or {}).get("body_invariance")
        if isinstance(record, Mapping) and record.get("alphabet") == "pooled":
            out.append(str(name))
    return out


def _check_same_data(models: Mapping[str, Any], keys: Sequence[str] | None = None) -> None:
    """Refuse models of different recordings (by the hash of the raw series, when every
    model records one), or of different observations of the same recording (naming the
    imitators whose pooled alphabets make their observations differ)."""
    hashes = {name: observation_hash(m) for name, m in models.items()}
    known = {k: h for k, h in hashes.items() if h is not None}
    if len(set(known.values())) > 1:
        (a, ha), *rest = known.items()
        b, hb = next((k, h) for k, h in rest if h != ha)
        raise ValueError(
            f"models observe different recordings: {a!r} was computed from the series "
            f"{ha} and {b!r} from {hb} (compare hypotheses about one recording)"
        )
    one_recording = len(known) == len(models) > 1
    same = " (the same recording, observed differently: other symbol settings?)" * one_recording
    pooled = _pooled_alphabets(models)
    try:
        _check_same_observations(models, keys, same)
    except ValueError as exc:
        if not pooled:
            raise
        raise ValueError(
            f"{exc}: {', '.join(pooled)} symbolise the demonstration in an alphabet pooled "
            "with their own imitator's candidates, so each observes other swings; compare "
            "imitators on one alphabet (goalbayes.models.other_body.infer_bodies) or with "
            "body_invariance='none'"
        ) from None


def _check_same_observations(
    models: Mapping[str, Any], keys: Sequence[str] | None, same: str = ""
) -> None:
    ref_name, ref = None, None
    for name, m in models.items():
        obs = _observed(m)
        if obs is None:
            continue
        if keys is not None:
            obs = {k: v for k, v in obs.items() if k in keys}
        if ref is None:
            ref_name, ref = name, obs
            continue
        for k in sorted(set(ref) | set(obs)):
            if k not in ref or k not in obs:
                raise ValueError(
                    f"models observe different data: {k!r} is observed by only one of "
                    f"{ref_name!r} and {name!r}{same}"
                )
            a, b = ref[k], obs[k]
            if a.shape != b.shape:
                raise ValueError(
                    f"models observe different data: {k!r} has shape {a.shape} in "
                    f"{ref_name!r} but {b.shape} in {name!r}{same}"
                )
            if not np.array_equal(a, b):
                raise ValueError(
                    f"models observe different data: {k!r} differs between {ref_name!r} and "
                    f"{name!r} ({int(np.sum(a != b))} of {a.size} values){same}"
                )


def _exact_log_evidence(model: Any) -> float | None:
    """``log p(data)`` of a grid posterior (exact), from the object or a saved file."""
    if getattr(model, "engine", None) == "grid":
        value = getattr(model, "log_evidence", None)
    else:
        attrs = getattr(model, "attrs", None)
        if not isinstance(attrs, Mapping) or attrs.get("engine") != "grid":
            return None
        value = attrs.get("log_evidence")
    return float(value) if value is not None and np.isfinite(value) else None


def compare(models: Mapping[str, Any], *, exact: bool = True, sites: Sequence[str] | None = None):
    """``az.compare`` of alternative models of the same observations.

    Two models may differ in anything but the recording: e.g. two barriers (``goalbayes
    infer a.csv`` and ``goalbayes infer a.csv --theta-min 0.3``) are two hypotheses about
    one series. "The same recording" is decided by the hash of the raw series each
    posterior records (:func:`observation_hash`), and the scored observations must agree
    too; scalar summaries derived under a run's assumptions (``hits_per_minute`` under its
    barrier) are not compared.

    Args:
        models: ``name -> GoalPosterior``, an InferenceData (a saved ``posterior.nc``) or an
            ``ELPDData``.
        exact: Use :func:`exact_loo` for grid posteriors and saved grid InferenceData
            (PSIS-LOO otherwise, with arviz' warnings shown).
        sites: Compare on these observed sites only (every model must have them in its
            ``site_log_lik``; grid posteriors, exact LOO): e.g. ``["transitions"]`` ranks
            the DoF and the composite model by how well each predicts a left-out swing's
            transition counts; only these sites' observed data must agree.

    Returns:
        The ``az.compare`` DataFrame (ranked by elpd_loo). ``weight`` is arviz' stacking
        weight: the mixture of the models that best predicts a left-out observation, not
        the probability that a model is true. When every model is a grid posterior
        (exact marginal likelihood ``log p(y | model)``), two columns are added:
        ``log_evidence`` and ``p_model``, the posterior probability of each model at equal
        prior odds (ratios of ``p_model`` are the Bayes factors).

    Raises:
        ValueError: with one line naming the difference, when the models' recordings or
            observed data differ (names, shapes or values), or their numbers of
            observations do.
    """
    az = _az()
    _check_same_data(models, sites)
    elpds = {}
    for name, m in models.items():
        if sites is not None:
            if getattr(m, "engine", None) != "grid":
                raise ValueError(f"compare(sites=...) needs grid posteriors; {name!r} is not one")
            elpds[name] = exact_loo(m, m.to_inference_data(predictive=False), sites)
            continue
        grid = _grid_parts(m) is not None
        if hasattr(m, "engine"):
            idata = m.to_inference_data(predictive=False)
            elpds[name] = exact_loo(m, idata) if exact and grid else psis_loo(idata)
        elif hasattr(m, "posterior"):
            elpds[name] = exact_loo(m) if exact and grid else psis_loo(m)
        else:
            elpds[name] = m
    n_obs = {len(np.asarray(e["loo_i"])) for e in elpds.values()}
    if len(n_obs) > 1:
        raise ValueError(f"models must score the same observations, got counts {sorted(n_obs)}")
    table = az.compare(elpds, ic="loo")
    evidence = {name: _exact_log_evidence(m) for name, m in models.items()}
    if sites is None and all(v is not None for v in evidence.values()):
        le = np.array([evidence[name] for name in table.index])
        table["log_evidence"] = le
        table["p_model"] = np.exp(le - logsumexp(le))
    return table


# --------------------------------------------------------------------------- SBC
def _pit(posterior: Any, truth: float, u: float, name: str | None) -> float:
    """Randomised PIT ``P(x < truth) + u P(x = truth)`` (uniform if calibrated)."""
    below = posterior.prob_below(truth - 1e-9, name)
    at = posterior.cdf(truth + 1e-9, name) - below
    return float(below + u * at)


def sbc(
    simulate: Callable[[float, int], Any],
    infer: Callable[[Any, int], Any],
    truths: Sequence[float],
    *,
    bound: float | None = None,
    num_bins: int = 10,
    seed: int = 0,
    target: str | None = None,
    progress: bool = False,
) -> dict[str, Any]:
    """Simulation-based calibration through the inference itself (e.g. ``infer_goal``).

    Replicate ``r`` simulates a demonstration from ``truths[r]`` (drawn from the prior by
    the caller), runs ``infer`` on it and records the randomised PIT of the truth; a
    replicate whose simulation or inference raises ``ValueError`` is skipped and counted.

    Args:
        simulate: ``(truth, r) -> demonstration``.
        infer: ``(demonstration, r) -> GoalPosterior``.
        truths: ``(R,)`` true values of the target, drawn from its prior.
        bound: If given, also the PIT of the indicator ``target < bound`` (for the goal:
            theta_min), and coverage reported separately for truths below and above it.
        num_bins: Rank bins of the chi-square tests.
        seed: Seed of the PIT randomisation.
        target: The latent (default: each posterior's target).
        progress: Show a tqdm progress bar.

    Returns:
        ``{"num_replicates", "num_skipped", "pit", "ranks", "uniformity", "coverage_50",
        "coverage_90", "truths", ["indicator_pit", "indicator_ranks",
        "indicator_uniformity", "p_below", "by_side"]}``; ``by_side`` maps ``"below"`` /
        ``"above"`` to their replicate counts and 50 % / 90 % coverage.
    """
    from tqdm.auto import tqdm

    rng = np.random.default_rng(seed)
    kept, pits, ipits, p_below, skipped = [], [], [], [], 0
    for r, truth in enumerate(tqdm(list(truths), desc="SBC", disable=not progress)):
        u = float(rng.uniform())
        try:
            post = infer(simulate(float(truth), r), r)
        except ValueError:
            skipped += 1
            continue
        kept.append(float(truth))
        pit, ipit, pb = sbc_replicate(post, float(truth), u, bound=bound, target=target)
        pits.append(pit)
        if bound is not None:
            ipits.append(ipit)
            p_below.append(pb)
    return sbc_summary(
        kept, pits, ipits if bound is not None else None, p_below, bound=bound,
        num_bins=num_bins, num_skipped=skipped,
    )  # fmt: skip


def sbc_replicate(
    posterior: Any, truth: float, u: float, *, bound: float | None = None,
    target: str | None = None,
) -> tuple[float, float | None, float | None]:  # fmt: skip
    """One SBC replicate: the randomised PIT of the truth, of ``truth < bound`` and P(below).

    Args:
        posterior: The replicate's posterior (``prob_below``, ``cdf``).
        truth: The value the replicate's data were simulated from.
        u: A uniform draw of the PIT randomisation.
        bound: The indicator's bound (``None``: no indicator).
        target: The latent (default: the posterior's target).

    Returns:
        ``(pit, indicator_pit, p_below)``; the last two ``None`` without ``bound``.
    """
    pit = _pit(posterior, float(truth), u, target)
    if bound is None:
        return pit, None, None
    pb = float(posterior.prob_below(bound - 1e-9, target))
    inside = float(truth) < bound - 1e-9
    # indicator I = 1{x < bound}: P(I < i) + u P(I = i) with i the true indicator
    ipit = (1.0 - pb) + u * pb if inside else u * (1.0 - pb)
    return pit, float(ipit), pb


def sbc_summary(
    truths: Sequence[float],
    pits: Sequence[float],
    indicator_pits: Sequence[float] | None = None,
    p_below: Sequence[float] | None = None,
    *,
    bound: float | None = None,
    num_bins: int = 10,
    num_skipped: int = 0,
) -> dict[str, Any]:
    """Rank-uniformity tests and coverage of SBC replicates (:func:`sbc_replicate`'s).

    Returns:
        The dictionary :func:`sbc` returns.
    """
    pit = np.asarray(pits, dtype=np.float64)
    ranks = np.minimum((pit * num_bins).astype(int), num_bins - 1)
    truths_kept = np.asarray(truths, dtype=np.float64)

    def coverage(mask: np.ndarray) -> dict[str, Any]:
        p = pit[mask]
        return {
            "n": int(mask.sum()),
            "coverage_50": float(np.mean((p >= 0.25) & (p <= 0.75))) if p.size else None,
            "coverage_90": float(np.mean((p >= 0.05) & (p <= 0.95))) if p.size else None,
        }

    every = coverage(np.ones(len(pit), dtype=bool))
    out: dict[str, Any] = {
        "num_replicates": len(pit),
        "num_skipped": int(num_skipped),
        "truths": truths_kept.tolist(),
        "pit": pit.tolist(),
        "ranks": ranks.tolist(),
        "uniformity": sbc_uniformity(ranks, num_bins, num_bins) if len(pit) else None,
        "coverage_50": every["coverage_50"],
        "coverage_90": every["coverage_90"],
    }
    if bound is not None and indicator_pits is not None:
        ipit = np.asarray(indicator_pits, dtype=np.float64)
        iranks = np.minimum((ipit * num_bins).astype(int), num_bins - 1)
        below = truths_kept < bound - 1e-9
        out.update(
            indicator_pit=ipit.tolist(),
            indicator_ranks=iranks.tolist(),
            indicator_uniformity=sbc_uniformity(iranks, num_bins, num_bins) if len(ipit) else None,
            p_below=list(p_below or []),
            by_side={"below": coverage(below), "above": coverage(~below)},
        )
    return out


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
