"""The observation model of the goal models, and its cache of simulator output.

Observations (docs/science.md §4.2-4.3). The demonstration is cut into its complete swings
(bottom passage to bottom passage); swing ``n`` is observed through its ``M x M`` transition
counts ``H_n`` between the symbols of the Weibull-gamma mixture fitted on the demonstration.
Row ``i`` of ``H_n`` (the transitions out of symbol ``i``) has the total ``n_ni``.

Likelihood (the stated model). Given the imitator's goal ``G`` (and body), the
demonstration is one trial of the imitator: its chain ``P`` has rows ``P_i ~
Dirichlet(kappa m_i(G))`` around the goal's mean chain ``m(G)``, as every candidate trial's
has (a hierarchical Dirichlet-multinomial over trials), and the mean chain is known through
``num_trials`` mental simulations (common random numbers over the grid):

    P_i ~ Dirichlet(a_i(G)),  a_i = mbar_i * A_i kappa / (A_i + kappa)
    H_n[i, :] | P ~ Multinomial(n_ni, P_i)          (every swing, given the chain)

``mbar(G)`` is a local-linear surrogate of the candidates' pooled counts over G within each
side of the barrier, ``A_i`` its precision (the fit's effective size over the trials'
overdispersion, plus ``M alpha``; smaller where the fit is uncertain), and ``kappa`` and the
surrogate's bandwidth are estimated per side by the leave-one-trial-out likelihood of the
candidates (:func:`estimate_dispersion`, docs/science.md §4.5). ``alpha`` is the Dirichlet
pseudocount. This is ``dispersion="estimated"``. The former model, ``a = alpha + C / V``
with a clamped Pearson inflation ``V >= 1`` and a kernel average over G
(:func:`variance_inflation`, :func:`smooth_over_goals`), is ``dispersion="inflation"`` and
stays the default (:data:`DEFAULT_DISPERSION` says why). The row totals ``n_ni``
are conditioned on. Integrating ``P`` out, the swings form a Polya urn: swing ``n`` is
Dirichlet-multinomial with concentration ``a + sum_{m<n} H_m``, and these sequential terms
multiply to the exact joint; the leave-one-out terms ``p(H_n | G, H_-n)`` (concentration
``a + sum_{m!=n} H_m``) are what exact LOO uses (:attr:`LikelihoodTable.log_lik`). Within a
swing, transitions are first-order Markov given ``P``; the swings share the one uncertain
chain, so the evidence of many swings does not pile up beyond what the candidates can
support.

No exponent is tuned: ``tempering`` stays 1 unless a caller asks for another value (for a
sensitivity curve); how much the model down-weights the evidence against the plug-in
multinomial is reported as ``implied_tempering`` (the transition-weighted mean of
``(A_i + 1) / (n_i + A_i)``, ``A_i`` a row's total concentration, ``n_i`` the demonstration's
transitions out of symbol ``i``: the multinomial-to-Dirichlet-multinomial variance ratio).

The table (:class:`LikelihoodTable`) caches the simulator output of one batched call of
:func:`~goalbayes.symbols.likelihood.simulate_candidates`: the concentrations on the grid
and the per-swing log-likelihoods (the model's, for LOO); the Pyro programs in
:mod:`goalbayes.models.goal` enter the concentrations through an observed site.

Pure: no I/O.
"""

from __future__ import annotations

import warnings
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import torch
from scipy.special import gammaln

from goalbayes.features import bottom_passages
from goalbayes.models.interpolation import multilinear
from goalbayes.models.kinematic import KinematicTable, kinematic_table
from goalbayes.models.other_body import imitate_pendulum
from goalbayes.models.transition_rows import SharedChainSwings, TransitionRows
from goalbayes.names import DEFAULT_BACKEND
from goalbayes.sim import Pendulum, Trajectory, one_trial
from goalbayes.sim.sensor import Sensor
from goalbayes.symbols.likelihood import DoFLikelihood
from goalbayes.symbols.method import DEFAULT, MethodConfig
from goalbayes.symbols.transitions import conditional_probabilities, transition_counts

__all__ = [
    "BODY_AXES",
    "PENDULUM_GOAL_BANDWIDTH",
    "LikelihoodTable",
    "chain_concentration",
    "assemble_table",
    "TransitionRows",
    "build_likelihood_table",
    "default_goal_grid",
    "dm_log_lik",
    "dm_rows",
    "effective_counts",
    "estimate_dispersion",
    "local_linear_weights",
    "predictive_concentration",
    "DispersionFit",
    "DEFAULT_DISPERSION",
    "implied_tempering",
    "matched_duration",
    "mean_run_length",
    "grid_sites",
    "observe_transitions",
    "resolve_method",
    "sequential_counts",
    "smooth_over_goals",
    "swing_observations",
    "variance_inflation",
]

DTYPE = torch.float64
DEFAULT_GOAL_MAX = 0.9
DEFAULT_GOAL_STEP = 0.05
BODY_AXES = ("theta_min", "mass", "length")
_BODY_KEYS = ("mass", "length", "gravity", "theta_min", "noise_std")
#: Kernel sd (rad) of the former kernel average over goals (``dispersion="inflation"``),
#: chosen on demonstration seeds 1000-1004 (pi/6, both kinds) as the smallest of 0, 0.05,
#: 0.1, 0.2 whose median total variation between two candidate seeds was below 0.05 (0.69,
#: 0.22, 0.084, 0.036). The default model chooses its bandwidth by held-out trials.
PENDULUM_GOAL_BANDWIDTH = 0.2


def default_goal_grid() -> np.ndarray:
    """``0, 0.05, ..., 0.9`` (the paper's grid of goals)."""
    n = int(round(DEFAULT_GOAL_MAX / DEFAULT_GOAL_STEP)) + 1
    return np.round(np.arange(n) * DEFAULT_GOAL_STEP, 10)


# --------------------------------------------------------------------------- program pieces
def grid_sites(table: LikelihoodTable, priors: Mapping[str, torch.Tensor]) -> tuple:
    """One enumerated ``Categorical`` site per axis (``infer`` carries the grid values).

    Returns:
        The index tensors, in axis order (for ``Vindex``).
    """
    import pyro
    import pyro.distributions as dist

    return tuple(
        pyro.sample(
            name,
            # logits, not probs: Categorical(probs) floors a zero prior mass at float eps,
            # which a likelihood ratio of 1e30 then turns back into posterior mass.
            dist.Categorical(logits=torch.log(priors[name])),
            infer={"enumerate": "parallel", "values": torch.as_tensor(grid, dtype=DTYPE)},
        )
        for name, grid in table.axes.items()
    )


def observe_transitions(table: LikelihoodTable, concentration: torch.Tensor, extra=None) -> None:
    """The swing plate with the observed site ``"transitions"`` (Polya-urn order).

    The site's distribution is :class:`SharedChainSwings`: conditioned, swing ``n`` is scored
    given the observed swings before it; unconditioned (``poutine.uncondition``, as the
    predictive functions of :mod:`goalbayes.models.goal` run it) every swing is drawn from
    one drawn chain, a draw from the joint.

    Args:
        table: The likelihood table (observed counts, tempering).
        concentration: ``(..., M, M)`` the chain's concentrations, the plate's slot (size 1)
            in its batch shape when enumerated.
        extra: Optional callable adding further observed sites of the same swings inside
            the plate (the composite model's turning points).
    """
    import pyro
    from pyro import poutine

    obs = torch.as_tensor(table.observation_counts, dtype=DTYPE)
    with pyro.plate("observations", table.n_obs), poutine.scale(scale=table.tempering):
        pyro.sample("transitions", SharedChainSwings(concentration, obs.sum(-1)), obs=obs)
        if extra is not None:
            extra()


# --------------------------------------------------------------------------- observations
def _swing_segments(symbols: np.ndarray, theta: np.ndarray) -> list[np.ndarray]:
    edges = bottom_passages(theta)
    edges = edges[(edges > 0) & (edges < len(symbols))]
    return [s for s in np.split(symbols, edges)[1:-1] if len(s) >= 2]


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
        theta = one_trial(demonstration, what="demonstration").theta.reshape(-1).numpy()
    else:
        theta = np.asarray(demonstration, dtype=np.float64).reshape(-1)
    segments = _swing_segments(likelihood.demo_symbols[0], theta)
    if len(segments) < 2:
        raise ValueError(
            f"the demonstration has {len(segments)} complete swing(s); at least 2 are needed"
        )
    return np.stack([transition_counts(s, likelihood.n_symbols) for s in segments])


def variance_inflation(trial_counts: np.ndarray, pseudocount: float) -> np.ndarray:
    """Between-trial variance inflation of the row proportions over the multinomial one.

    Method of moments for a Dirichlet-multinomial: for trial ``t`` and row ``i`` with
    ``n_ti`` transitions, Pearson's ``X2_ti = sum_j (c_tij - n_ti p_ij)^2 / (n_ti p_ij)`` has
    expectation ``(M - 1) V`` (``V`` = 1 for a multinomial); ``p`` is the pooled, smoothed
    row, so the sum is scaled by ``T / (T - 1)``.

    Args:
        trial_counts: ``(*grid, T, M, M)`` counts of each candidate trial.
        pseudocount: Dirichlet pseudocount of the pooled rows.

    Returns:
        ``(*grid,)`` inflation factors ``V >= 1`` (1 when ``T < 2``: nothing to estimate).
    """
    c = np.asarray(trial_counts, dtype=np.float64)
    t, m = c.shape[-3], c.shape[-1]
    if t < 2 or m < 2:
        return np.ones(c.shape[:-3])
    p = conditional_probabilities(c.sum(-3), pseudocount)[..., None, :, :]
    n = c.sum(-1, keepdims=True)
    expected = n * p
    x2 = ((c - expected) ** 2 / np.maximum(expected, 1e-300)).sum(-1)  # (*grid, T, M)
    rows = (n[..., 0] > 0).sum((-1, -2))
    v = x2.sum((-1, -2)) / np.maximum((m - 1) * rows, 1) * t / (t - 1)
    return np.maximum(v, 1.0)


def effective_counts(trial_counts: np.ndarray, pseudocount: float) -> tuple[np.ndarray, np.ndarray]:
    """``(*grid, M, M)`` effective counts ``C / V`` of the chain and ``(*grid,)`` ``V``.

    Args:
        trial_counts: ``(*grid, T, M, M)`` counts of each candidate trial.
        pseudocount: Dirichlet pseudocount (for :func:`variance_inflation`).
    """
    v = variance_inflation(trial_counts, pseudocount)
    return trial_counts.sum(-3) / v[..., None, None], v


# --------------------------------------------------------------------------- dispersion
#: Log grid of the between-trial concentration kappa (every trial's chain row
#: ~ Dirichlet(kappa m_i)); the top, 1e8, is a multinomial for every row a candidate has.
KAPPA_GRID = np.logspace(0.0, 8.0, 41)
#: The surrogate's bandwidths (kernel sd along G) among which the held-out trials choose,
#: in units of the grid's median step (0, 0.05, ..., 0.3 rad on the pendulum's 0.05 grid).
BANDWIDTH_STEPS = (0.0, 1.0, 2.0, 3.0, 4.0, 6.0)
DISPERSION_MODELS = ("estimated", "inflation")
#: The default dispersion model. Issue 22's held-out side targets (seeds 12300-12319, pi/8
#: and pi/6, both kinds; notes/sbc_goal_report.md) were 76/80 with ``"estimated"`` against
#: 79/80 with ``"inflation"`` on the same candidates (goal-achieved at pi/6 18/20, one
#: confident wrong side at pi/8), so the former model stays the default and the estimated
#: one is an option until it keeps the side answers.
DEFAULT_DISPERSION = "inflation"


def dm_rows(x: np.ndarray, a: np.ndarray) -> np.ndarray:
    """``(...,)`` Dirichlet-multinomial log-probabilities of rows ``x`` given ``a`` (last axis)."""
    n, a0 = x.sum(-1), a.sum(-1)
    return (
        gammaln(a0) - gammaln(n + a0) + (gammaln(x + a) - gammaln(a)).sum(-1)
        + gammaln(n + 1) - gammaln(x + 1).sum(-1)
    )  # fmt: skip


def predictive_concentration(
    mean_counts: np.ndarray,
    effective_size: np.ndarray,
    kappa: np.ndarray | float,
    row_total: np.ndarray,
    pseudocount: float,
) -> np.ndarray:
    """The concentration of a new trial's chain (the demonstration's), ``(..., M, M)``.

    A trial's row is ``P_i ~ Dirichlet(kappa m_i)`` around the goal's mean row ``m_i``. The
    candidates know ``m_i`` as ``Dirichlet(A_i mbar_i)``: their trials are overdispersed by
    ``V_i = (n_i + kappa) / (1 + kappa)`` (``n_i`` a trial's row total), so a fit of
    effective multinomial size ``N_i`` has precision ``A_i = N_i / V_i + M alpha``. The
    compound is matched in its first two moments by a Dirichlet of mean ``mbar_i`` and total
    ``A_i kappa / (A_i + kappa)`` (the variances add:
    ``1 / (a0 + 1) = 1 / (kappa + 1) + 1 / (A + 1) - 1 / ((kappa + 1)(A + 1))``).

    Args:
        mean_counts: ``(..., M, M)`` positive pseudo-counts whose rows give ``mbar_i``.
        effective_size: ``(..., M)`` ``N_i`` of the surrogate (:func:`_surrogate`).
        kappa: Between-trial concentration, broadcast against ``(...)``.
        row_total: ``(..., M)`` the trials' mean row totals ``n_i``.
        pseudocount: ``alpha``.
    """
    k = np.asarray(kappa, dtype=np.float64)[..., None]
    m = mean_counts.shape[-1]
    prec = effective_size * (1.0 + k) / (row_total + k) + m * pseudocount
    total = prec * k / (prec + k)
    return mean_counts / mean_counts.sum(-1, keepdims=True) * total[..., None]


def local_linear_weights(goals: np.ndarray, side: np.ndarray, bandwidth: float) -> np.ndarray:
    """Equivalent-kernel weights of a local-linear fit along G within each side.

    ``W[i, k, ...]`` is the weight of grid point ``k`` in the fit at ``i`` (Gaussian kernel
    of sd ``bandwidth``, zero across the barrier); each row sums to 1 and reproduces a
    chain linear in G exactly, also at the edges of a side (where a kernel average is
    biased towards the interior). ``bandwidth`` 0, or a side of one point, is the identity.

    Args:
        goals: ``(n_G,)`` grid of G.
        side: ``(n_G, ...)`` bool, the side of every grid point.
        bandwidth: Kernel sd (the goal's unit).

    Returns:
        ``(n_G, n_G, ...)`` weights.
    """
    g = np.asarray(goals, dtype=np.float64)
    side = np.asarray(side, dtype=bool)
    extra = side.shape[1:]
    eye = np.broadcast_to(np.eye(len(g)).reshape((len(g), len(g)) + (1,) * len(extra)),
                          (len(g), len(g)) + extra)  # fmt: skip
    if bandwidth <= 0:
        return eye.copy()
    d = (g[None, :] - g[:, None]).reshape((len(g), len(g)) + (1,) * len(extra))
    w = np.exp(-0.5 * (d / bandwidth) ** 2) * (side[:, None] == side[None, :])
    s0, s1, s2 = (np.sum(w * d**r, axis=1, keepdims=True) for r in range(3))
    det = s0 * s2 - s1**2
    ok = det > 1e-12 * np.maximum(s0 * s2, 1e-300)
    ll = w * (s2 - d * s1) / np.where(ok, det, 1.0)
    return np.where(ok, ll, eye)


def _surrogate(w: np.ndarray, counts: np.ndarray, alpha: float) -> tuple[np.ndarray, np.ndarray]:
    """Mean-chain pseudo-counts ``alpha + W C`` and the fit's effective size ``(*grid, M)``.

    The effective size is the multinomial size of the linear smoother's variance,
    ``(sum_k W_k N_k)^2 / sum_k W_k^2 N_k`` per row (``N_k`` the pooled row totals):
    smaller where the fit leans on few or extrapolated points.
    """
    s = np.maximum(np.einsum("ik...,k...mn->i...mn", w, counts), 0.0)
    n = counts.sum(-1)  # (n_G, ..., M)
    num = np.einsum("ik...,k...m->i...m", w, n) ** 2
    den = np.einsum("ik...,k...m->i...m", w**2, n)
    size = np.where(den > 0, np.maximum(num, 0.0) / np.where(den > 0, den, 1.0), 0.0)
    return alpha + s, size


@dataclass(frozen=True)
class DispersionFit:
    """What :func:`estimate_dispersion` estimated (recorded in ``LikelihoodTable.info``).

    Attributes:
        concentration: ``(*grid, M, M)`` the demonstration's predictive concentration.
        kappa: ``(*grid,)`` the between-trial concentration at every grid point.
        bandwidth: ``(*grid,)`` the surrogate's bandwidth chosen for its side.
        inflation: ``(*grid,)`` ``(nbar + kappa) / (1 + kappa)``: the between-trial variance
            of a row's proportions over the multinomial one at the candidates' mean row
            total ``nbar`` (1: no overdispersion).
        held_out: ``(n_bandwidths, n_kappa, *grid)`` leave-one-trial-out log-likelihoods.
        bandwidths: The candidate bandwidths.
    """

    concentration: np.ndarray
    kappa: np.ndarray
    bandwidth: np.ndarray
    inflation: np.ndarray
    held_out: np.ndarray
    bandwidths: np.ndarray

    def record(self, side: np.ndarray) -> dict[str, Any]:
        """JSON-able summary per side (``"below"``: the infeasible/hitting side)."""
        out: dict[str, Any] = {
            "model": "hierarchical Dirichlet-multinomial over trials (kappa per side), "
            "local-linear surrogate over G within each side; kappa and bandwidth by "
            "leave-one-trial-out likelihood",
            "bandwidth_candidates": [round(float(h), 12) for h in self.bandwidths],
        }
        side = np.broadcast_to(np.asarray(side, dtype=bool), self.kappa.shape)
        for name, s in (("below", side), ("above", ~side)):
            if s.any():
                out[name] = {
                    "kappa": float(np.median(self.kappa[s])),
                    "inflation": float(np.median(self.inflation[s])),
                    "bandwidth": round(float(np.median(self.bandwidth[s])), 12),
                }
        return out


def estimate_dispersion(
    trial_counts: np.ndarray,
    goals: np.ndarray,
    side: np.ndarray,
    pseudocount: float,
    *,
    bandwidths: Sequence[float] | None = None,
    kappas: np.ndarray = KAPPA_GRID,
) -> DispersionFit:
    """The hierarchical Dirichlet-multinomial over trials and the surrogate over G.

    Model (docs/science.md §4.5): at goal ``G`` the imitator's mean chain has rows
    ``m_i(G)``; every trial, candidate or demonstration, has a chain of its own with rows
    ``P_i ~ Dirichlet(kappa m_i(G))`` and its transitions out of ``i`` are multinomial given
    ``P_i``. ``m(G)`` is known through a local-linear fit of the candidates' pooled counts
    over G within each side (:func:`local_linear_weights`), with the fit's precision
    (:func:`_surrogate`); a new trial's predictive is :func:`predictive_concentration`.

    ``kappa`` (shared within a side) and the bandwidth (per side, among ``bandwidths``)
    maximise the leave-one-trial-out likelihood: trial ``t`` at every grid point predicted
    from the other trials (all grid points, since trial ``t`` shares its random numbers
    over the grid), exactly as the demonstration is predicted. Vectorised over grid points,
    trials and rows; the loop runs over the hyperparameter grids only. ``kappa`` is refined
    between grid values by a parabola in ``log kappa``.

    Args:
        trial_counts: ``(n_G, ..., T, M, M)`` counts of every candidate trial.
        goals: ``(n_G,)`` grid of G.
        side: ``(n_G, ...)`` bool, the side of the barrier of every grid point.
        pseudocount: Dirichlet pseudocount ``alpha`` of the mean rows.
        bandwidths: Candidate bandwidths; ``None``: :data:`BANDWIDTH_STEPS` times the
            grid's median step; one value fixes it.
        kappas: Increasing log grid of ``kappa``.

    Returns:
        The :class:`DispersionFit`.
    """
    c = np.asarray(trial_counts, dtype=np.float64)
    g = np.asarray(goals, dtype=np.float64)
    grid = c.shape[:-3]
    side = np.asarray(side, dtype=bool)
    side = np.broadcast_to(side.reshape(side.shape + (1,) * (len(grid) - side.ndim)), grid)
    if bandwidths is None:
        step = float(np.median(np.diff(g))) if len(g) > 1 else 0.0
        bandwidths = [f * step for f in BANDWIDTH_STEPS]
    hs = np.asarray(sorted({float(h) for h in bandwidths}), dtype=np.float64)
    t = c.shape[-3]
    pooled = c.sum(-3)
    n = c.sum(-1)  # (*grid, T, M)
    row_total = (n**2).sum(-2) / np.maximum(n.sum(-2), 1.0)  # (*grid, M)
    logk = np.log(kappas)
    held = np.empty((len(hs), len(kappas)) + grid)
    fits = []
    for a, h in enumerate(hs):
        w = local_linear_weights(g, side, h)
        fits.append(_surrogate(w, pooled, pseudocount))
        if t < 2:
            held[a] = 0.0
            continue
        others = pooled[..., None, :, :] - c  # (*grid, T, M, M): every trial left out
        mean, prec = _surrogate(w, np.moveaxis(others, -3, 1), pseudocount)
        mean, prec = np.moveaxis(mean, 1, -3), np.moveaxis(prec, 1, -2)
        for b, k in enumerate(kappas):
            a_k = predictive_concentration(mean, prec, k, row_total[..., None, :], pseudocount)
            held[a, b] = dm_rows(c, a_k).sum((-1, -2))
    # per side: the profile over kappa of each bandwidth, its best kappa, the best bandwidth
    kappa = np.empty(grid)
    band = np.empty(grid)
    best_h = np.zeros(grid, dtype=np.int64)
    other_axes = int(np.prod(grid[1:])) if len(grid) > 1 else 1
    flat_side = side.reshape(grid[0], other_axes)
    flat_held = held.reshape(len(hs), len(kappas), grid[0], other_axes)
    fk, fh, fb = (x.reshape(grid[0], other_axes) for x in (kappa, band, best_h))
    for e in range(other_axes):  # columns of the body axes (one for a G-only grid)
        for s in (True, False):
            at = flat_side[:, e] == s
            if not at.any():
                continue
            prof = flat_held[:, :, at, e].sum(-1)  # (H, K)
            ib = prof.argmax(-1)
            best = prof[np.arange(len(hs)), ib]
            ih = int(best.argmax())
            i = int(ib[ih])
            lk = logk[i]
            if 0 < i < len(kappas) - 1:
                y0, y1, y2 = prof[ih, i - 1 : i + 2]
                curv = y0 - 2 * y1 + y2
                if curv < 0:
                    lk = logk[i] + 0.5 * (logk[1] - logk[0]) * (y0 - y2) / curv
            fk[at, e], fh[at, e], fb[at, e] = np.exp(lk), hs[ih], ih
    mean = np.choose(best_h[..., None, None], [f[0] for f in fits]) if len(hs) > 1 else fits[0][0]
    prec = np.choose(best_h[..., None], [f[1] for f in fits]) if len(hs) > 1 else fits[0][1]
    conc = predictive_concentration(mean, prec, kappa, row_total, pseudocount)
    nbar = (n**2).sum((-1, -2)) / np.maximum(n.sum((-1, -2)), 1.0)
    inflation = (nbar + kappa) / (1.0 + kappa)
    return DispersionFit(conc, kappa, band, inflation, held, hs)


def implied_tempering(concentration: np.ndarray, obs: np.ndarray) -> float:
    """How much the model down-weights the evidence against the plug-in multinomial.

    The transition-weighted mean over symbols ``i`` of ``(A_i + 1) / (n_i + A_i)`` (the
    multinomial-to-Dirichlet-multinomial variance ratio), averaged over the grid.

    Args:
        concentration: ``(B, M, M)`` concentrations ``alpha + C / V`` (any leading grid
            shape, flattened to ``B``).
        obs: ``(n_obs, M, M)`` the observed counts.
    """
    m = obs.shape[-1]
    n_row = obs.sum((0, -1)).astype(np.float64)  # (M,) transitions out of each symbol
    a_row = np.asarray(concentration, dtype=np.float64).reshape(-1, m, m).sum(-1)  # (B, M)
    frac = ((a_row + 1) / (n_row + a_row) * n_row).sum(-1) / max(n_row.sum(), 1.0)
    return float(np.minimum(frac, 1.0).mean())


def smooth_over_goals(
    counts: np.ndarray,
    goals: np.ndarray,
    barrier: np.ndarray | None,
    bandwidth: float,
    *,
    side: np.ndarray | None = None,
) -> np.ndarray:
    """Counts pooled over neighbouring goals: a Gaussian kernel along the G axis (axis 0).

    A local-likelihood surrogate of the chain as a smooth function of G within each side of
    the barrier (never pooled across it, where the movement changes qualitatively).

    Args:
        counts: ``(n_G, ..., M, M)`` effective counts.
        goals: ``(n_G,)`` grid of G.
        barrier: ``(...)`` theta_min of every other grid axis point (broadcast); ignored
            when ``side`` is given.
        bandwidth: Kernel sd in radians; 0 returns the counts unchanged.
        side: Optional ``(n_G, ...)`` bool: which side of the barrier each grid point is
            on (e.g. a body's own infeasibility test); pooling stays within a side.
    """
    if bandwidth <= 0:
        return counts
    g = np.asarray(goals, dtype=np.float64)
    extra = counts.ndim - 3
    if side is None:
        b = np.broadcast_to(np.asarray(barrier, dtype=np.float64), counts.shape[1 : 1 + extra])
        side = g.reshape((-1,) + (1,) * extra) < b[None]  # (n_G, ...)
    else:
        side = np.asarray(side, dtype=bool)
        side = side.reshape((-1,) + (1,) * extra) if side.ndim == 1 else side
        side = np.broadcast_to(side, (len(g),) + counts.shape[1 : 1 + extra])
    k = np.exp(-0.5 * ((g[:, None] - g[None, :]) / bandwidth) ** 2)  # (n_G, n_G)
    same = side[:, None] == side[None, :]  # (n_G, n_G, ...)
    w = k.reshape(k.shape + (1,) * extra) * same
    w = w / w.sum(1, keepdims=True)
    return np.einsum("ij...,j...mn->i...mn", w, counts)


def sequential_counts(obs: np.ndarray) -> np.ndarray:
    """``(n_obs, M, M)``: ``sum_{m < n} H_m``, the Polya-urn update before swing ``n``."""
    return np.concatenate([np.zeros_like(obs[:1]), np.cumsum(obs, 0)[:-1]]).astype(np.float64)


def dm_log_lik(concentration: np.ndarray, obs: np.ndarray) -> np.ndarray:
    """Leave-one-swing-out log-likelihoods ``log p(H_n | G, H_-n)``, ``(*grid, n_obs)``.

    Under the shared-chain model swing ``n`` given the others is Dirichlet-multinomial with
    concentration ``a + sum_{m != n} H_m``; these are the terms exact LOO needs.
    """
    x = obs.astype(np.float64)
    a = concentration[..., None, :, :] + (x.sum(0) - x)
    n, a0 = x.sum(-1), a.sum(-1)
    row = (
        gammaln(a0)
        - gammaln(n + a0)
        + (gammaln(x + a) - gammaln(a)).sum(-1)
        + gammaln(n + 1)
        - gammaln(x + 1).sum(-1)
    )
    return row.sum(-1)


# --------------------------------------------------------------------------- table
@dataclass
class LikelihoodTable:
    """The goal model's likelihood on a parameter grid (a cache of simulator output).

    Attributes:
        axes: Ordered ``name -> (n_a,)`` grid values (``"G"`` first, then body axes).
        concentration: ``(*[n_a for each axis], M, M)`` Dirichlet concentrations of the
            demonstration's chain at every grid point (:func:`chain_concentration`).
        log_lik: ``(*grid, n_obs)`` leave-one-swing-out log-likelihoods
            ``log p(H_n | G, H_-n)`` (for exact LOO).
        observation_counts: ``(n_obs, M, M)`` the observed swings' counts.
        tempering: Exponent on the likelihood; 1 (none) unless a caller sets it for a
            sensitivity analysis.
        info: Settings (body, seeds, lags, the estimated dispersion: ``dispersion``,
            ``kappa``, ``variance_inflation``, ``surrogate_bandwidth``; implied tempering).
        kinematic: The turning points of the same swings and candidates
            (:class:`~goalbayes.models.kinematic.KinematicTable`).
        trial_counts: ``(*grid, T, M, M)`` each candidate trial's transition counts, from
            which the concentrations were made (``None`` for a refined table); the
            recording check holds one trial out at a time with them.
    """

    axes: dict[str, np.ndarray]
    concentration: np.ndarray
    log_lik: np.ndarray
    observation_counts: np.ndarray
    tempering: float = 1.0
    info: dict[str, Any] = field(default_factory=dict)
    kinematic: KinematicTable | None = None
    trial_counts: np.ndarray | None = None

    @property
    def n_obs(self) -> int:
        return int(self.log_lik.shape[-1])

    @property
    def shape(self) -> tuple[int, ...]:
        return tuple(len(v) for v in self.axes.values())

    def tempered(self) -> np.ndarray:
        """``tempering * log_lik``, the per-swing terms the models enter."""
        return self.tempering * self.log_lik

    def with_tempering(self, tempering: float) -> LikelihoodTable:
        """The same table with another exponent (for a sensitivity curve)."""
        if not 0 < float(tempering) <= 1:
            raise ValueError(f"tempering must be in (0, 1], got {tempering!r}")
        return LikelihoodTable(
            self.axes, self.concentration, self.log_lik, self.observation_counts,
            float(tempering), dict(self.info), self.kinematic, self.trial_counts,
        )  # fmt: skip

    def refine(self, factor: int = 10, axis: str = "G") -> LikelihoodTable:
        """The table on a grid ``factor`` times finer along ``axis``.

        Concentrations are interpolated linearly (as the continuous model does) and the
        log-likelihoods recomputed, so the grid engine on the refined table is a quadrature
        of the continuous model (:func:`goalbayes.models.goal.goal_model`).
        """
        if factor < 1:
            raise ValueError(f"factor must be >= 1, got {factor}")
        g = self.axes[axis]
        pairs = zip(g[:-1], g[1:], strict=True)
        fine = np.unique(np.concatenate([np.linspace(a, b, factor + 1) for a, b in pairs]))
        fine = fine if len(g) > 1 else g
        a = list(self.axes).index(axis)
        # never interpolate across the barrier, where the movement changes qualitatively:
        # each side from its own grid points (held constant up to the barrier)
        tm = self.barrier if axis == "G" else None

        def interp(row: np.ndarray) -> np.ndarray:
            if tm is None:
                return np.interp(fine, g, row)
            out = np.empty(len(fine))
            below, fine_below = g < tm - 1e-9, fine < tm - 1e-9
            for side, at in ((below, fine_below), (~below, ~fine_below)):
                if side.any() and at.any():
                    out[at] = np.interp(fine[at], g[side], row[side])
            return out

        def fine_of(x: np.ndarray) -> np.ndarray:
            mv = np.moveaxis(x, a, -1)
            out = np.stack([interp(row) for row in mv.reshape(-1, len(g))])
            return np.moveaxis(out.reshape(mv.shape[:-1] + (-1,)), -1, a)

        conc = fine_of(self.concentration)
        axes = dict(self.axes)
        axes[axis] = fine
        ll = dm_log_lik(conc, self.observation_counts)
        kin = self.kinematic
        if kin is not None:
            kin = KinematicTable(
                fine_of(kin.hit_prob), fine_of(kin.mu), fine_of(kin.sd), kin.apex, kin.hit
            )
        return LikelihoodTable(
            axes, conc, ll, self.observation_counts, self.tempering, dict(self.info), kin
        )

    @property
    def barrier(self) -> float | None:
        """The G at which the movement changes qualitatively, or ``None``.

        ``info["barrier"]`` (the imitator's theta_min, or a body's feasibility boundary) when
        it lies strictly inside the G grid and theta_min is not a latent axis; tables made
        before it was recorded fall back to ``info["body"]["theta_min"]``.
        """
        if "theta_min" in self.axes:
            return None
        b = self.info.get("barrier", self.info.get("body", {}).get("theta_min"))
        g = self.axes["G"]
        if b is None or not g[0] < float(b) <= g[-1] or not np.isfinite(float(b)):
            return None
        return float(b)

    def interpolate(self, values: Mapping[str, torch.Tensor]) -> torch.Tensor:
        """Multilinear interpolation of the concentrations at continuous parameter values.

        Never across the barrier (:attr:`barrier`): a G below it is interpolated from the
        grid points below it only, a G at or above it from those at or above it (each side
        held constant from its last grid point up to the barrier), as :meth:`refine` does;
        the hitting and the non-hitting chains are never blended.

        Args:
            values: ``name -> tensor`` for every axis, all of one shape ``S`` (a scalar or
                ``(*S, 1)``, the trailing singleton being the observation plate); values
                outside an axis' grid are clamped to its end points.

        Returns:
            ``(*S, M, M)`` concentrations, differentiable in the values within each side.
        """
        b = self.barrier
        if b is None:
            return multilinear(self.concentration, self.axes, values)
        g = self.axes["G"]
        below = g < b - 1e-9
        parts = []
        for side in (below, ~below):
            axes = dict(self.axes) | {"G": g[side]}
            parts.append(multilinear(self.concentration[side], axes, values))
        is_below = torch.as_tensor(values["G"], dtype=DTYPE) < b - 1e-9
        return torch.where(is_below[..., None, None], parts[0], parts[1])


def build_likelihood_table(
    demonstration: Trajectory,
    *,
    body: Pendulum | None = None,
    axes: Mapping[str, Sequence[float]] | None = None,
    likelihood: DoFLikelihood | None = None,
    method: MethodConfig | None = None,
    num_trials: int | None = None,
    duration: float | None = None,
    transient: float = 10.0,
    embedding_lags: int | None = None,
    n_neighbors: int | None = None,
    max_components: int | None = None,
    pseudocount: float | None = None,
    tempering: float = 1.0,
    seed: int = 0,
    backend: str = DEFAULT_BACKEND,
    goal_bandwidth: float | None = None,
    dispersion: str = DEFAULT_DISPERSION,
    sensor: Sensor | None = None,
    progress: bool | None = None,
    body_invariance: str = "different",
    invariance_measures: Sequence[str] | None = None,
    alphabet_share: float = 1.0,
) -> LikelihoodTable:
    """Simulate candidates on a grid (common random numbers) and build the swing likelihood.

    Args:
        demonstration: One observed movement (a one-trial Trajectory, transient dropped).
        body: The imitator's pendulum (scalar parameters); ``None``: the demonstration's
            own body (the same-pendulum condition).
        axes: ``name -> grid`` for ``"G"`` (default ``0, 0.05, ..., 0.9``) and optionally
            ``"theta_min"``, ``"mass"``, ``"length"`` (latent body axes).
        likelihood: A DoFLikelihood already fitted on the demonstration (reused so that
            alternative models score the *same* observations; its own symbol settings
            then apply).
        method: The method settings (:class:`~goalbayes.symbols.MethodConfig`: embedding,
            mixture, selection, pseudocount, candidates per goal); ``None``: the shared
            :data:`goalbayes.symbols.DEFAULT`. Recorded in ``info["method"]``.
        num_trials: Mental simulations per grid point (>= 2 to estimate the inflation);
            ``None``: ``method.num_actions`` (20 in the shared configuration).
        duration: Seconds per simulated action; ``None`` (the default) keeps exactly the
            demonstration's samples after the transient (:func:`matched_duration`); another
            value warns, since mismatched candidates bias the posterior.
        transient: Seconds dropped from the start of every candidate.
        embedding_lags, n_neighbors, max_components, pseudocount: Symbol settings that
            override the fields of ``method`` (``None``: the method's).
        tempering: Exponent in (0, 1]; 1 (the default) is the stated model itself.
        seed: Seed of the candidates (all grid points share trial ``j``'s noise).
        backend: Simulator backend.
        goal_bandwidth: Kernel sd (rad) pooling the candidates over G within each side of
            the barrier; 0 keeps every grid point's own candidates. ``None`` (the default):
            :data:`PENDULUM_GOAL_BANDWIDTH` for the kernel average of
            ``dispersion="inflation"``; chosen per side by held-out-trial likelihood for the
            local-linear surrogate of ``dispersion="estimated"``.
        dispersion: ``"estimated"``: the hierarchical Dirichlet-multinomial over trials
            with the local-linear surrogate (kappa and bandwidth by held-out-trial
            likelihood); ``"inflation"`` (:data:`DEFAULT_DISPERSION`, see there why): the
            former ``C / V`` with the kernel average (:func:`assemble_table`).
        sensor: The demonstration's sensor (:class:`~goalbayes.sim.sensor.Sensor`, at its
            interval); the candidates are simulated at the body's integration step and
            observed through it, so both sides of the likelihood see the same kind of
            data. ``None``: the identity at the demonstration's interval (at 0.01 s the
            candidates are exactly those simulated). Recorded in ``info["sensor"]``.
        progress: A tqdm bar over the stages (symbols of the demonstration, candidate
            simulation, their symbols, the likelihood); ``None``: on when stderr is a
            terminal.
        body_invariance, invariance_measures, alphabet_share: The different-body measures
            (:mod:`goalbayes.models.other_body`): ``"different"`` (default) applies
            them when the imitator's mass or length differ from the demonstration's body,
            ``"none"`` is the plain method; recorded in ``info["body_invariance"]``.

    Returns:
        The table, ``log_lik`` of shape ``(*grid, n_swings)``.

    Raises:
        ValueError: for an unknown axis, an empty or non-finite grid, a multi-trial or NaN
            demonstration, or a bad tempering value.
    """
    demonstration = one_trial(demonstration, what="demonstration")
    if not torch.isfinite(demonstration.theta).all():
        raise ValueError("the demonstration contains NaN or inf")
    if isinstance(tempering, str) or not 0 < float(tempering) <= 1:
        raise ValueError(
            f"tempering must be a float in (0, 1] (1 = the stated model, no tempering), "
            f"got {tempering!r}"
        )
    body = demonstration.body if body is None else body
    if body.batch_size is not None:
        raise ValueError("body must have scalar parameters")
    axes = _check_axes(axes)
    method = resolve_method(
        method,
        num_actions=num_trials,
        embedding_lags=embedding_lags,
        n_neighbors=n_neighbors,
        max_components=max_components,
        pseudocount=pseudocount,
    )
    num_trials = method.num_actions
    bar = _stage_bar(progress, int(np.prod([len(v) for v in axes.values()])) * num_trials)
    if goal_bandwidth is not None and not float(goal_bandwidth) >= 0:
        raise ValueError(f"goal_bandwidth must be >= 0, got {goal_bandwidth!r}")
    if dispersion not in DISPERSION_MODELS:
        raise ValueError(f"dispersion must be one of {DISPERSION_MODELS}, got {dispersion!r}")
    duration, matched = matched_duration(
        demonstration.num_steps, demonstration.dt, transient, duration
    )
    given = likelihood is not None
    if likelihood is None:
        likelihood = DoFLikelihood.fit(demonstration, method=method, random_state=0)
    bar.stage("simulating candidates")
    mesh = np.meshgrid(*axes.values(), indexing="ij")
    flat = {k: m.reshape(-1) for k, m in zip(axes, mesh, strict=True)}
    params = {
        k: (torch.tensor(flat[k], dtype=DTYPE) if k in flat else getattr(body, k))
        for k in BODY_AXES
    }
    sensor = (Sensor() if sensor is None else sensor).at(demonstration.dt)
    cand, likelihood, invariance = imitate_pendulum(
        demonstration, body.replace(**params), flat["G"], likelihood,
        given_likelihood=given, latent_body=bool({"mass", "length"} & set(axes)),
        body_invariance=body_invariance, invariance_measures=invariance_measures,
        alphabet_share=alphabet_share, num_trials=num_trials, seed=seed, duration=duration,
        transient=transient, backend=backend, sensor=sensor,
    )  # fmt: skip
    obs = swing_observations(likelihood, demonstration)
    shape = tuple(len(v) for v in axes.values())
    bar.stage("symbolising candidates")
    counts = likelihood.counts(cand)  # (B, trials, M, M)
    bar.stage("likelihood")
    # natural time (the different-body measure) samples the candidates at another step
    check_candidate_length(
        cand.num_steps, demonstration.num_steps, matched and "time" not in invariance.measures
    )
    barrier = flat.get("theta_min", np.full(len(flat["G"]), float(body.theta_min)))
    side = (flat["G"] < barrier).reshape(shape)  # the barrier's side of every grid point
    tms = flat.get("theta_min", float(body.theta_min))
    kin = kinematic_table(cand, flat, demonstration, tms, len(likelihood.demo_symbols[0]))
    if len(kin.apex) != obs.shape[0]:
        raise ValueError(
            f"internal: {len(kin.apex)} turning points for {obs.shape[0]} swings"
        )  # pragma: no cover
    kin = KinematicTable(
        kin.hit_prob.reshape(shape), kin.mu.reshape(shape), kin.sd.reshape(shape), kin.apex, kin.hit
    )
    info = {
        "body": {k: float(getattr(body, k)) for k in _BODY_KEYS},
        "demo_body": {k: float(getattr(demonstration.body, k)) for k in _BODY_KEYS},
        "method": _recorded_method(likelihood, method),
        "barrier": None if "theta_min" in axes else float(body.theta_min),
        "body_invariance": invariance.record(),
        "sensor": sensor.to_dict(),
    }
    bar.stage(None)
    return assemble_table(
        axes,
        counts.reshape(*shape, *counts.shape[1:]),
        obs,
        likelihood,
        side=side,
        goal_bandwidth=goal_bandwidth,
        dispersion=dispersion,
        tempering=tempering,
        info=info,
        settings={
            "duration": duration,
            "transient": transient,
            "candidate_seed": seed,
            "dt": demonstration.dt,
            "demo_steps": demonstration.num_steps,
            "candidate_steps": cand.num_steps,
        },
        kinematic=kin,
    )


class _stage_bar:  # noqa: N801 - used like a function
    """A tqdm bar over the four stages of :func:`build_likelihood_table`."""

    STAGES = 4

    def __init__(self, enabled: bool | None, num_candidates: int):
        from goalbayes.workflow.executors import progress_bar

        self.bar = progress_bar(self.STAGES, "likelihood table", enabled=enabled)
        self.bar.set_postfix_str(f"symbols of the demonstration ({num_candidates} candidates)")

    def stage(self, name: str | None) -> None:
        """The previous stage is done; ``name`` starts (``None``: all done)."""
        self.bar.update(1)
        if name is None:
            self.bar.close()
        else:
            self.bar.set_postfix_str(name)


def matched_duration(
    kept_steps: int, dt: float, transient: float, duration: float | None
) -> tuple[float, bool]:
    """The seconds each candidate is simulated for, and whether it matches the demonstration.

    The symbols' rates scale with the size of the reference set (docs/science.md §4.1), so a
    candidate of another length than the demonstration's kept part has other transitions
    even at the true goal (issue 22: chi-square/df 6-19 between 40-s candidates and a 60-s
    demonstration at the true G, 0.7 at matched length). By default the candidates keep
    exactly the demonstration's samples: ``duration = transient + kept_steps * dt``.

    Args:
        kept_steps: Samples of the demonstration (transient already dropped).
        dt: Its sampling interval (s); the candidates are simulated at the same one.
        transient: Seconds dropped from the start of every candidate.
        duration: The caller's override, or ``None`` for the matched length.

    Returns:
        ``(duration, matched)``.

    Warns:
        UserWarning: when ``duration`` keeps another length than the demonstration's.
    """
    kept = int(kept_steps) * float(dt)
    if duration is None:
        return float(transient) + kept, True
    if not float(duration) > float(transient):
        raise ValueError(
            f"duration must exceed transient ({transient:g} s), got {duration!r}; "
            "omit duration to match the demonstration"
        )
    cand_steps = int(round(float(duration) / dt)) - int(round(float(transient) / dt))
    if cand_steps != int(kept_steps):
        warnings.warn(
            f"candidates keep {cand_steps * dt:g} s against the demonstration's {kept:g} s: "
            "symbols depend on the reference-set size, so their transitions differ from the "
            "demonstration's even at the true goal (a biased, overconfident posterior); omit "
            "duration to match",
            UserWarning,
            stacklevel=3,
        )
        return float(duration), False
    return float(duration), True


def check_candidate_length(candidate_steps: int, demo_steps: int, matched: bool) -> None:
    """Refuse matched candidates whose kept length is not the demonstration's (internal).

    Raises:
        ValueError: if ``matched`` and the two lengths differ.
    """
    if matched and int(candidate_steps) != int(demo_steps):
        raise ValueError(
            f"internal: matched candidates keep {candidate_steps} samples, the demonstration "
            f"{demo_steps}"
        )  # pragma: no cover


def chain_concentration(
    counts: np.ndarray,
    goals: np.ndarray,
    side: np.ndarray,
    pseudocount: float,
    *,
    goal_bandwidth: float | None,
    dispersion: str = DEFAULT_DISPERSION,
) -> tuple[np.ndarray, np.ndarray, dict[str, Any], float | None]:
    """The demonstration's predictive concentration from candidate trial counts.

    The one place the dispersion model is applied: :func:`assemble_table` builds a table
    with it, and a check that rebuilds a table from a subset of the trials (the held-out
    recording check) gets the same chain.

    Args:
        counts: ``(*grid, T, M, M)`` transition counts of each candidate trial.
        goals: ``(n_G,)`` grid of G (the first grid axis).
        side: ``(*grid)`` bool, the side of the barrier of every grid point.
        pseudocount: Dirichlet pseudocount ``alpha``.
        goal_bandwidth: Kernel sd along G; ``None``: the model's default (the kernel
            average's :data:`PENDULUM_GOAL_BANDWIDTH`, or the surrogate's held-out choice).
        dispersion: One of :data:`DISPERSION_MODELS`.

    Returns:
        ``(concentration (*grid, M, M), inflation (*grid,), estimated, bandwidth)``:
        ``estimated`` holds what the model estimated (for ``table.info``), ``bandwidth`` the
        kernel sd used (``None`` when the surrogate chose it per side).
    """
    if dispersion not in DISPERSION_MODELS:
        raise ValueError(f"dispersion must be one of {DISPERSION_MODELS}, got {dispersion!r}")
    if dispersion == "inflation":  # the former model: C / V, pooled by a kernel average
        h = PENDULUM_GOAL_BANDWIDTH if goal_bandwidth is None else float(goal_bandwidth)
        eff, inflation = effective_counts(np.asarray(counts), pseudocount)
        eff = smooth_over_goals(eff, goals, None, h, side=side)
        model = {"model": "variance inflation V >= 1, kernel average over G"}
        return pseudocount + eff, inflation, {"dispersion": model}, h
    fit = estimate_dispersion(
        counts, goals, side, pseudocount,
        bandwidths=None if goal_bandwidth is None else [float(goal_bandwidth)],
    )  # fmt: skip
    estimated = {
        "dispersion": fit.record(side),
        "kappa": fit.kappa,
        "surrogate_bandwidth": fit.bandwidth,
    }
    return fit.concentration, fit.inflation, estimated, goal_bandwidth


def assemble_table(
    axes: Mapping[str, np.ndarray],
    counts: np.ndarray,
    obs: np.ndarray,
    likelihood: DoFLikelihood,
    *,
    side: np.ndarray,
    goal_bandwidth: float | None,
    tempering: float,
    info: Mapping[str, Any],
    settings: Mapping[str, Any],
    kinematic: KinematicTable | None = None,
    dispersion: str = DEFAULT_DISPERSION,
) -> LikelihoodTable:
    """The one pipeline from candidate counts to the table (every body's builder ends here).

    The demonstration's predictive concentration from the table's dispersion model
    (:func:`chain_concentration`: by default ``alpha + C / V`` pooled by a kernel average,
    ``dispersion="estimated"`` the estimated model and the surrogate over G); the
    leave-one-swing-out terms
    (:func:`dm_log_lik`); the settings every table records.

    Args:
        axes: Ordered ``name -> (n_a,)`` grids, ``"G"`` first.
        counts: ``(*grid, T, M, M)`` transition counts of each candidate trial.
        obs: ``(n_obs, M, M)`` the demonstration's swings (or cycles).
        likelihood: The DoFLikelihood fitted on the demonstration.
        side: ``(*grid)`` bool, the side of the barrier (or feasibility boundary) of every
            grid point; pooling never crosses it.
        goal_bandwidth: Kernel sd along G (the goal's unit); ``None``: the dispersion
            model's default (the kernel average's :data:`PENDULUM_GOAL_BANDWIDTH`; under
            ``"estimated"`` chosen per side by held-out-trial likelihood among
            :data:`BANDWIDTH_STEPS` grid steps); 0 keeps each point's own counts.
        tempering: Exponent in (0, 1].
        info: The builder's own entries (body, method, ...), first in ``table.info``.
        settings: ``duration``, ``transient``, ``candidate_seed``, ``dt``, ``demo_steps``,
            ``candidate_steps``.
        kinematic: The turning points (pendulum only).
        dispersion: ``"estimated"`` (:func:`estimate_dispersion`) or ``"inflation"``
            (:data:`DEFAULT_DISPERSION`: the former ``C / V`` with its clamp and the kernel
            average of sd ``goal_bandwidth``, default :data:`PENDULUM_GOAL_BANDWIDTH`).

    Returns:
        The table, ``concentration`` ``(*grid, M, M)`` and ``log_lik`` ``(*grid, n_obs)``.
    """
    shape = tuple(len(v) for v in axes.values())
    m = likelihood.n_symbols
    conc, inflation, estimated, goal_bandwidth = chain_concentration(
        counts, axes["G"], side, likelihood.pseudocount,
        goal_bandwidth=goal_bandwidth, dispersion=dispersion,
    )  # fmt: skip
    if "kappa" in estimated:
        estimated["kappa"] = estimated["kappa"].reshape(shape)
        estimated["surrogate_bandwidth"] = estimated["surrogate_bandwidth"].reshape(shape)
    out = dict(info) | {
        "num_trials": int(np.asarray(counts).shape[-3]),
        "duration": float(settings["duration"]),
        "transient": float(settings["transient"]),
        "dt": float(settings["dt"]),
        "demo_steps": int(settings["demo_steps"]),
        "candidate_steps": int(settings["candidate_steps"]),
        "matched_length": int(settings["demo_steps"]) == int(settings["candidate_steps"]),
        "embedding_lags": int(likelihood.embedding_lags),
        "n_symbols": int(m),
        "pseudocount": float(likelihood.pseudocount),
        "candidate_seed": int(settings["candidate_seed"]),
        "goal_bandwidth": None if goal_bandwidth is None else float(goal_bandwidth),
        "dispersion_model": dispersion,
        "likelihood": "shared-chain Dirichlet-multinomial (Polya urn over swings or cycles)",
        "variance_inflation": inflation.reshape(shape),
        **estimated,
        "implied_tempering": implied_tempering(conc, obs),
        "mean_run_length": mean_run_length(likelihood),
    }
    ll = dm_log_lik(conc, obs)
    return LikelihoodTable(
        dict(axes), conc.reshape(*shape, m, m), ll.reshape(*shape, obs.shape[0]), obs,
        float(tempering), out, kinematic, np.asarray(counts).reshape(*shape, -1, m, m),
    )  # fmt: skip


def resolve_method(method: MethodConfig | None = None, **overrides: Any) -> MethodConfig:
    """The method settings of a goal model: ``method`` (default :data:`DEFAULT`) with the
    keyword ``overrides`` that are not ``None`` applied (validated again).

    Raises:
        ValueError: if ``method`` is not a MethodConfig or an override is invalid.
    """
    method = DEFAULT if method is None else method
    if not isinstance(method, MethodConfig):
        raise ValueError(f"method must be a MethodConfig, got {type(method).__name__}")
    changes = {k: v for k, v in overrides.items() if v is not None}
    return method.replace(**changes) if changes else method


def _check_axes(axes: Mapping[str, Sequence[float]] | None) -> dict[str, np.ndarray]:
    axes = {"G": default_goal_grid()} if axes is None else dict(axes)
    if "G" not in axes:
        axes = {"G": default_goal_grid(), **axes}
    unknown = sorted(set(axes) - {"G", *BODY_AXES})
    if unknown:
        raise ValueError(f"unknown latent axes {unknown}; allowed: G, {', '.join(BODY_AXES)}")
    out = {
        k: np.asarray(axes[k], dtype=np.float64).reshape(-1) for k in ("G", *BODY_AXES) if k in axes
    }
    for k, v in out.items():
        if v.size == 0 or not np.isfinite(v).all():
            raise ValueError(f"grid of {k} must be non-empty and finite")
        if np.any(np.diff(v) <= 0):
            raise ValueError(f"grid of {k} must be strictly increasing")
    return out


def _recorded_method(likelihood: DoFLikelihood, method: MethodConfig) -> dict[str, Any]:
    """The settings that made the table: the likelihood's own when it was given fitted."""
    fitted = likelihood.info.get("method")
    if fitted is None:  # fitted without a MethodConfig: its own symbol settings
        mix = likelihood.mixture
        fitted = method.replace(
            embedding_lags=int(likelihood.embedding_lags),
            n_neighbors=int(mix.n_neighbors),
            max_components=int(mix.max_components),
            pseudocount=float(likelihood.pseudocount),
        ).to_dict()
    return dict(fitted) | {"num_actions": int(method.num_actions)}


def mean_run_length(likelihood: DoFLikelihood) -> float:
    """Mean number of samples a symbol persists in the demonstration."""
    sym = np.concatenate(likelihood.demo_symbols)
    return float(len(sym) / max(int(np.count_nonzero(np.diff(sym))), 1))
