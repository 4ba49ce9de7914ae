"""The posterior object shared by every model and engine (docs/design.md §1-2).

A :class:`GoalPosterior` is a weighted set of atoms over the named latent sites of a Pyro
model: the points of an enumerated grid (``engine="grid"``, exact weights), prior draws
with self-normalised importance weights (``"importance"``) or guide draws with equal
weights (``"svi"``). Every atom carries its per-observation log-likelihood, which is what
leave-one-out and model comparison need (:mod:`goalbayes.diagnostics`).

An engine returns what it found as an :class:`EngineResult`; :meth:`GoalPosterior
.from_engine` joins it with what the model knows (its observed data, predictive simulator,
infeasible region, settings) into the complete posterior, the one way one is assembled. A
posterior is frozen: nothing is patched onto it after construction. :class:`InfeasibleGoals`
is the one infeasible-region predicate every model (and peer) declares.

Pure: no I/O; imports no model or experiment.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import torch

from goalbayes.names import ENGINES
from goalbayes.sim.body import Pendulum

__all__ = ["EngineResult", "GoalPosterior", "InfeasibleGoals", "weighted_hdi"]

#: ``values -> (S,)`` bool: the atoms whose goal lies in the body's infeasible region.
Infeasible = Callable[[Mapping[str, np.ndarray]], np.ndarray]
#: ``(draws, seed) -> {name: (n, ...) array}``: observables simulated at latent draws.
Predictive = Callable[[Mapping[str, np.ndarray], int], dict[str, np.ndarray]]


@dataclass(frozen=True)
class InfeasibleGoals:
    """The atoms whose goal the body cannot attain: the one infeasible-region predicate.

    For a :class:`~goalbayes.sim.Pendulum`, ``G < theta_min`` (strict, to 1e-9: a grid
    point at the barrier is feasible), with the atom's own ``theta_min`` when it is a
    latent axis; for any other :class:`~goalbayes.sim.Body`, :meth:`Body.is_infeasible`.

    Attributes:
        body: The imitator's body.
    """

    body: Any

    def __call__(self, values: Mapping[str, np.ndarray]) -> np.ndarray:
        """``name -> (S,)`` atom values -> ``(S,)`` bool."""
        if isinstance(self.body, Pendulum):
            tm = np.asarray(values.get("theta_min", float(self.body.theta_min)))
            return np.asarray(values["G"]) < tm - 1e-9
        goals = torch.as_tensor(np.asarray(values["G"], dtype=np.float64))
        return np.asarray(self.body.is_infeasible(goals), dtype=bool)


def weighted_hdi(
    values: np.ndarray, weights: np.ndarray, prob: float = 0.94
) -> tuple[float, float]:
    """Shortest interval ``[a, b]`` of atoms holding at least ``prob`` of the weight.

    Args:
        values: ``(S,)`` atom values.
        weights: ``(S,)`` non-negative weights (normalised inside).
        prob: Mass in ``(0, 1]``.

    Returns:
        ``(a, b)``, both atom values.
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


def _check_weights(weights: Any, name: str) -> np.ndarray:
    w = np.asarray(weights, dtype=np.float64).reshape(-1)
    if w.size == 0:
        raise ValueError(f"{name} is empty")
    if not np.isfinite(w).all():
        raise ValueError(f"{name} contain NaN or inf")
    if (w < 0).any():
        raise ValueError(f"{name} must be non-negative")
    total = w.sum()
    if total <= 0:
        raise ValueError(f"{name} are all zero")
    return w / total


@dataclass(frozen=True)
class EngineResult:
    """What an inference engine found: weighted atoms and their log-likelihoods.

    The fields of the same names of :class:`GoalPosterior` (see there); an engine knows
    nothing of the model's observed data, predictive simulator or infeasible region, which
    :meth:`GoalPosterior.from_engine` adds.
    """

    values: dict[str, np.ndarray]
    weights: np.ndarray
    log_lik: np.ndarray
    site_log_lik: dict[str, np.ndarray]
    prior_values: dict[str, np.ndarray]
    prior_weights: np.ndarray
    engine: str
    target: str | None = None
    log_evidence: float = float("nan")
    ess: float = float("nan")
    constant_data: dict[str, Any] = field(default_factory=dict)
    settings: dict[str, Any] = field(default_factory=dict)


@dataclass(frozen=True, eq=False)
class GoalPosterior:
    """A posterior as weighted atoms over named latents (one class for every model).

    Frozen: build it with :meth:`from_engine` (or the constructor), complete, in one step.

    Attributes:
        values: ``name -> (S,)`` atom values (grid points, or samples).
        weights: ``(S,)`` posterior weights, normalised on construction (NaN, inf,
            negative or all-zero weights are refused).
        log_lik: ``(S, n_obs)`` per-observation log-likelihood of every atom.
        prior_values: ``name -> (P,)`` prior atoms (grid points or prior draws).
        prior_weights: ``(P,)`` their weights (normalised on construction).
        engine: ``"grid"``, ``"svi"`` or ``"importance"``.
        target: The main latent; ``None`` takes the first site of the model (in program
            order), so an engine never assumes a site name.
        log_evidence: ``log p(data)`` (exact on the grid; the importance estimate; the
            ELBO averaged over the last steps, a lower bound, for SVI).
        ess: ``1 / sum w^2`` of the weights: the effective sample size of importance
            weights; for a grid posterior only the number of grid points that carry the
            mass (see :attr:`effective_atoms`), not a sampler diagnostic.
        constant_data: Arrays recorded in arviz' ``constant_data`` (grid, counts, ...).
        settings: Scalars describing the run (engine, body, ...); arviz ``attrs``.
        infeasible: ``values -> (S,)`` bool, atoms whose goal lies in the body's
            infeasible region (set by the model; see :meth:`prob_infeasible`).
        predictive: Optional ``(draws, seed) -> {name: (n, ...) array}`` simulating
            observables at latent draws ``name -> (n,)``; used for the prior and posterior
            predictive groups of :meth:`to_inference_data`.
        observed: ``name -> array`` the observed values of the predictive variables.
        site_log_lik: ``site -> (S, n_obs)`` the part of :attr:`log_lik` of each observed
            site in the observation plate (they sum to it), for comparing models on the
            observations they share (:func:`goalbayes.diagnostics.compare` ``sites=``).
    """

    values: dict[str, np.ndarray]
    weights: np.ndarray
    log_lik: np.ndarray
    prior_values: dict[str, np.ndarray]
    prior_weights: np.ndarray
    engine: str
    target: str | None = None
    log_evidence: float = float("nan")
    ess: float = float("nan")
    constant_data: dict[str, Any] = field(default_factory=dict)
    settings: dict[str, Any] = field(default_factory=dict)
    infeasible: Infeasible | None = None
    predictive: Predictive | None = None
    observed: dict[str, np.ndarray] = field(default_factory=dict)
    site_log_lik: dict[str, np.ndarray] = field(default_factory=dict)

    def __post_init__(self) -> None:
        def put(name: str, value: Any) -> None:  # frozen: the checked value, set once here
            object.__setattr__(self, name, value)

        if self.engine not in ENGINES:
            raise ValueError(f"engine must be one of {ENGINES}, got {self.engine!r}")
        if not self.values:
            raise ValueError("a posterior needs at least one latent")
        put("weights", _check_weights(self.weights, "posterior weights"))
        put("prior_weights", _check_weights(self.prior_weights, "prior weights"))
        put(
            "values",
            {k: np.asarray(v, dtype=np.float64).reshape(-1) for k, v in self.values.items()},
        )
        for k, v in self.values.items():
            if v.shape != self.weights.shape:
                raise ValueError(f"latent {k!r} has {v.size} atoms but {self.weights.size} weights")
        put("log_lik", np.asarray(self.log_lik, dtype=np.float64))
        if self.log_lik.ndim != 2 or self.log_lik.shape[0] != self.weights.size:
            raise ValueError(
                f"log_lik must be (atoms, observations) = ({self.weights.size}, n_obs), "
                f"got {self.log_lik.shape}"
            )
        put(
            "site_log_lik",
            {k: np.asarray(v, dtype=np.float64) for k, v in self.site_log_lik.items()},
        )
        for k, v in self.site_log_lik.items():
            if v.shape != self.log_lik.shape:
                raise ValueError(
                    f"site_log_lik[{k!r}] has shape {v.shape}, not {self.log_lik.shape}"
                )
        if self.target is None:
            put("target", next(iter(self.values)))
        if self.target not in self.values:
            raise ValueError(f"target {self.target!r} is not a latent; have {self.names}")
        if np.isnan(self.ess):
            put("ess", self.effective_atoms)

    @classmethod
    def from_engine(
        cls,
        result: EngineResult,
        *,
        site_log_lik: Mapping[str, np.ndarray] | None = None,
        observed: Mapping[str, np.ndarray] | None = None,
        predictive: Predictive | None = None,
        infeasible: Infeasible | None = None,
        settings: Mapping[str, Any] | None = None,
        constant_data: Mapping[str, Any] | None = None,
    ) -> GoalPosterior:
        """The complete posterior: an engine's atoms and what the model knows of them.

        Args:
            result: The engine's :class:`EngineResult`.
            site_log_lik: ``site -> (S, n_obs)`` per-observation terms that replace the
                engine's (e.g. a grid model's exact leave-one-out terms); :attr:`log_lik`
                is then their sum. ``None``: the engine's terms.
            observed: The observed values of the predictive variables.
            predictive: The predictive simulator (see :attr:`predictive`).
            infeasible: The infeasible-region predicate (see :attr:`infeasible`).
            settings: Added to (and overriding) the engine's settings.
            constant_data: Added to the engine's constant data.

        Returns:
            A :class:`GoalPosterior`.
        """
        log_lik, sites = result.log_lik, result.site_log_lik
        if site_log_lik is not None:
            sites = dict(site_log_lik)
            log_lik = sum(sites.values())
        return cls(
            values=result.values,
            weights=result.weights,
            log_lik=log_lik,
            prior_values=result.prior_values,
            prior_weights=result.prior_weights,
            engine=result.engine,
            target=result.target,
            log_evidence=result.log_evidence,
            ess=result.ess,
            constant_data={**result.constant_data, **(constant_data or {})},
            settings={**result.settings, **(settings or {})},
            infeasible=infeasible,
            predictive=predictive,
            observed=dict(observed or {}),
            site_log_lik=sites,
        )

    # ------------------------------------------------------------------ basics
    @property
    def names(self) -> list[str]:
        """Latent names, target first among them in program order."""
        return list(self.values)

    @property
    def effective_atoms(self) -> float:
        """``1 / sum w^2``: how many atoms effectively carry the posterior mass."""
        return float(1.0 / np.sum(self.weights**2))

    def _v(self, name: str | None) -> np.ndarray:
        name = self.target if name is None else name
        if name not in self.values:
            raise ValueError(f"unknown latent {name!r}; have {self.names}")
        return self.values[name]

    def _mass(self, mask: np.ndarray) -> float:
        """Posterior mass of the atoms in ``mask``: an exactly rounded sum, clipped to
        ``[0, 1]`` and rounded to 12 decimals (a plain sum of normalised weights printed
        ``1.0000000000000002``, and 1999 equal SVI weights ``0.9994999999999996``; no
        posterior here is accurate to 1e-12)."""
        return round(min(max(math.fsum(self.weights[mask]), 0.0), 1.0), 12)

    def cdf(self, x: float, name: str | None = None) -> float:
        """``P(name <= x)``."""
        return self._mass(self._v(name) <= x)

    def prob_below(self, x: float, name: str | None = None) -> float:
        """``P(name < x)`` (strict)."""
        return self._mass(self._v(name) < x)

    def prob_infeasible(self) -> float:
        """P(the goal lies in the body's infeasible region); for the pendulum P(G < theta_min).

        Raises:
            ValueError: if the model did not declare the region.
        """
        if self.infeasible is None:
            raise ValueError("this posterior's model declares no infeasible region")
        mask = np.asarray(self.infeasible(self.values), dtype=bool).reshape(-1)
        return self._mass(mask)

    def mean(self, name: str | None = None) -> float:
        """Posterior mean of a latent (the target by default)."""
        return float(np.sum(self.weights * self._v(name)))

    def sd(self, name: str | None = None) -> float:
        """Posterior standard deviation of a latent."""
        v = self._v(name)
        m = np.sum(self.weights * v)
        return float(np.sqrt(max(np.sum(self.weights * (v - m) ** 2), 0.0)))

    def hdi(self, prob: float = 0.94, name: str | None = None) -> tuple[float, float]:
        """Shortest interval with posterior mass >= ``prob`` (see :func:`weighted_hdi`)."""
        return weighted_hdi(self._v(name), self.weights, prob)

    def quantile(self, q: float, name: str | None = None) -> float:
        """Smallest atom value ``x`` with ``P(name <= x) >= q``."""
        v = self._v(name)
        order = np.argsort(v, kind="stable")
        c = np.cumsum(self.weights[order])
        return float(v[order][min(int(np.searchsorted(c, q - 1e-12)), len(v) - 1)])

    def marginal(self, name: str | None = None) -> tuple[np.ndarray, np.ndarray]:
        """Distinct values of a latent and their posterior probabilities (grid marginal)."""
        v = self._v(name)
        uniq, inv = np.unique(v, return_inverse=True)
        return uniq, np.bincount(inv, weights=self.weights, minlength=len(uniq))

    def _need_grid(self, what: str) -> None:
        if self.engine != "grid":
            raise ValueError(f"{what} needs a grid posterior; this one is from {self.engine!r}")

    def pmf(self, x: float | np.ndarray, name: str | None = None) -> np.ndarray | float:
        """Posterior probability of the grid point(s) ``x`` (0 off the grid).

        Raises:
            ValueError: for a sampling-engine posterior (atoms are draws, not a grid).
        """
        self._need_grid("pmf")
        uniq, p = self.marginal(name)
        xs = np.atleast_1d(np.asarray(x, dtype=np.float64))
        i = np.clip(np.searchsorted(uniq, xs), 0, len(uniq) - 1)
        hit = np.isclose(uniq[i], xs, rtol=0, atol=1e-9)
        out = np.where(hit, p[i], 0.0)
        return float(out[0]) if np.ndim(x) == 0 else out

    def log_prob(self, x: float | np.ndarray, name: str | None = None) -> np.ndarray | float:
        """``log pmf(x)`` on the grid (``-inf`` off the grid); see :meth:`pmf`."""
        with np.errstate(divide="ignore"):
            return np.log(self.pmf(x, name))

    def map(self, name: str | None = None) -> float:
        """The most probable value: the grid point of largest marginal mass, or for draws
        the mode of a weighted Gaussian kernel density estimate."""
        if self.engine == "grid":
            uniq, p = self.marginal(name)
            return float(uniq[int(np.argmax(p))])
        from scipy.stats import gaussian_kde

        v = self._v(name)
        if np.ptp(v) == 0:
            return float(v[0])
        kde = gaussian_kde(v, weights=self.weights)
        xs = np.linspace(v.min(), v.max(), 512)
        return float(xs[int(np.argmax(kde(xs)))])

    def sample(self, n: int, seed: int = 0, *, all_latents: bool = False):
        """``n`` draws (resampled atoms): ``(n,)`` of the target, or ``name -> (n,)``."""
        idx = self.sample_indices(n, seed)
        if all_latents:
            return {k: v[idx] for k, v in self.values.items()}
        return self._v(None)[idx]

    def sample_indices(self, n: int, seed: int = 0) -> np.ndarray:
        """``(n,)`` atom indices drawn i.i.d. with the posterior weights."""
        rng = np.random.default_rng(seed)
        return rng.choice(len(self.weights), size=int(n), p=self.weights)

    def summary(self, prob: float = 0.94, bounds: dict[str, float] | None = None):
        """A pandas table: one row per latent (mean, sd, HDI, and ``P(x < bound)``).

        Args:
            prob: HDI mass.
            bounds: ``name -> b`` adds the column ``P(< b)`` (e.g. ``{"G": theta_min}``).

        Returns:
            A DataFrame indexed by latent; ``attrs`` hold the engine, the log evidence and
            the weights' concentration under its honest name (``effective_grid_points``
            for a grid: r_hat and ess of resampled grid atoms carry no information;
            ``importance_ess`` for importance sampling).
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
        table.attrs.update(engine=self.engine, log_evidence=self.log_evidence)
        table.attrs[self.concentration_name] = self.ess
        return table

    @property
    def concentration_name(self) -> str:
        """Name of :attr:`ess` for this engine (what ``1 / sum w^2`` means here)."""
        return {
            "grid": "effective_grid_points",
            "importance": "importance_ess",
            "svi": "num_guide_draws",
        }[self.engine]

    def to_inference_data(self, **kwargs: Any):
        """arviz InferenceData (see :func:`goalbayes.diagnostics.to_inference_data`)."""
        from goalbayes.diagnostics import to_inference_data

        return to_inference_data(self, **kwargs)

    def loo(self):
        """Leave-one-out as an ``arviz.ELPDData`` (``az.compare`` takes it).

        For a grid posterior the exact LOO (:func:`goalbayes.diagnostics.exact_loo`): each
        observation's predictive density given all the others, summed over the grid, no
        importance sampling, so no Pareto k warning. ``az.loo`` on the resampled grid
        atoms of :meth:`to_inference_data` is PSIS on a few distinct atoms and flags most
        Pareto k > 1 for the same elpd. Other engines: PSIS-LOO (``az.loo``, arviz'
        warnings shown).
        """
        from goalbayes.diagnostics import exact_loo, psis_loo

        if self.engine == "grid":
            return exact_loo(self)
        return psis_loo(self.to_inference_data(predictive=False))

    def plot(
        self,
        ax: Any = None,
        *,
        name: str | None = None,
        bound: float | None = None,
        hdi_prob: float = 0.94,
        prior: bool = True,
    ):
        """The posterior of one latent as the demo figure draws it (not ``az.plot_posterior``,
        which draws a comb of kernel bumps over a grid's resampled atoms).

        A grid posterior: its probability mass at each grid point (bars) and the prior's
        (line); a sampling engine's: a weighted histogram of the atoms, as a density. The
        barrier ``bound`` (default: the body's ``theta_min`` for the goal, when the model
        recorded it) as a dashed line, the ``hdi_prob`` HDI shaded, ``P(< bound)`` in the
        legend.

        Args:
            ax: A matplotlib Axes (default: a new figure's).
            name: The latent (default: the target).
            bound: The barrier to draw; ``None``: the recorded ``theta_min`` (target only).
            hdi_prob: Mass of the shaded interval.
            prior: Also draw the prior (grid posteriors).

        Returns:
            The Axes.
        """
        import matplotlib.pyplot as plt

        name = self.target if name is None else name
        v = self._v(name)
        if ax is None:
            _, ax = plt.subplots(figsize=(5, 3.4), constrained_layout=True)
        if bound is None and name == self.target:
            body = self.settings.get("body")
            tm = body.get("theta_min") if isinstance(body, Mapping) else None
            bound = float(tm) if tm is not None and float(tm) > 0 else None
        lo, hi = self.hdi(hdi_prob, name)
        ax.axvspan(lo, hi, color="C0", alpha=0.12, lw=0, label=f"{100 * hdi_prob:g} % HDI")
        if self.engine == "grid":
            xs, ps = self.marginal(name)
            width = 0.8 * float(np.median(np.diff(xs))) if len(xs) > 1 else 0.04
            ax.bar(xs, ps, width=width, color="C0", label="posterior")
            if prior:
                pv = np.asarray(self.prior_values[name])
                pu, inv = np.unique(pv, return_inverse=True)
                pp = np.bincount(inv, weights=self.prior_weights, minlength=len(pu))
                ax.plot(pu, pp, "o-", ms=2, c="C7", lw=1, label="prior")
            ylabel = "probability"
        else:
            ax.hist(v, bins=40, weights=self.weights, density=True, color="C0", alpha=0.8,
                    label=f"posterior ({self.engine})")  # fmt: skip
            ylabel = "density"
        if bound is not None:
            p = self.prob_below(bound - 1e-9, name)
            ax.axvline(bound, ls="--", c="k", lw=1, label=f"barrier {bound:.3f}: P(<) = {p:.3f}")
        ax.set(xlabel=f"{name}" + (" (rad)" if name == "G" else ""), ylabel=ylabel)
        ax.legend(fontsize=8)
        return ax


def __getattr__(name: str) -> Any:
    if name == "Posterior":  # the old name, kept one release with a warning
        warnings.warn(
            "goalbayes.inference.Posterior is deprecated; use goalbayes.GoalPosterior",
            FutureWarning,
            stacklevel=2,
        )
        return GoalPosterior
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
