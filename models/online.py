"""Goal inference as the action unfolds: the posterior after every swing, from the past alone.

The causal mode (docs/science.md §4.7). Nothing the observer uses at time ``t`` depends on
samples after ``t``: the symbol alphabet and the candidates' transition statistics come from
the imitator's body (and the sensor, and the method settings) alone, prepared once and cached
(:func:`prepare_causal`):

1. *Reference.* ``reference_trials`` simulated actions of every goal of the grid (seed
   ``child_seed(seed, "reference")``), delay-embedded and pooled: the fixed K-NN reference
   set ``R`` (``N`` rows) and its length unit ``s(R)`` (:func:`~goalbayes.dimension
   .reference_scale`). A sample's K-NN distances are those of its embedding window to ``R``,
   so they need only its own window of past samples; the demonstration never enters ``R``.
2. *Alphabet.* ``num_trials`` other actions per goal (seed ``child_seed(seed,
   "candidates")``), each row's distances to ``R``; the Weibull-gamma mixture is fitted
   (AIC) on ``fit_rows`` of them drawn evenly over the goals: an alphabet pooled over the
   goal grid, fitted on rows of exactly the kind the demonstration's rows are (queries into
   ``R`` from outside it). Candidates and demonstration are symbolised the same way, so
   their lengths need not match (the reference size is fixed).
3. *Chains.* Every candidate's transitions, counted per goal, become the Dirichlet
   concentrations of the goal's chain through :func:`candidate_concentration`, the one place
   where the dispersion model enters (by default ``"swing"``: every swing its own Dirichlet
   rows around the goal's chain, no pooling over goals; ``"table"`` is the table's
   ``C / V``, ``"mixture"`` a hit / no-hit mixture of swings).

Online (:class:`OnlineGoalPosterior`): samples are unwrapped, embedded and symbolised as
they arrive; a swing (bottom passage to bottom passage, as
:func:`~goalbayes.models.goal_table.swing_observations` cuts it, symbol ``i`` belonging to
the window that starts at sample ``i``) is complete once its last window is; its counts
``H_n`` then enter the Polya urn of every goal, ``log p(H_n | G, H_<n) = log DM(H_n | a(G) +
sum_{m<n} H_m)``, the sequential factor of the exact joint, and the posterior after swing
``n`` is one product away. Its current state is a :class:`~goalbayes.inference
.GoalPosterior` (grid engine). The symbols and the urn depend only on the samples, never on
how they were chunked into calls, so the same seed gives the same sequence whether samples
arrive one at a time, a swing at a time or all at once.

Pure apart from the optional cache (:class:`~goalbayes.workflow.cache.Cache`, raw arrays,
never pickle).
"""

from __future__ import annotations

import math
import os
import time
import warnings
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from scipy.spatial import cKDTree
from scipy.special import logsumexp

from goalbayes.dimension import WeibullGammaMixture
from goalbayes.dimension.mixture import reference_scale
from goalbayes.features import bottom_passages, delay_embed
from goalbayes.inference import EngineResult, GoalPosterior, InfeasibleGoals
from goalbayes.models.goal_table import (
    default_goal_grid,
    dm_log_lik,
    dm_rows,
    effective_counts,
    smooth_over_goals,
)
from goalbayes.models.inputs import with_barrier
from goalbayes.names import DEFAULT_BACKEND
from goalbayes.sim import Pendulum, Trajectory, one_trial
from goalbayes.sim.sensor import Sensor
from goalbayes.symbols.likelihood import simulate_candidates
from goalbayes.symbols.method import DEFAULT, MethodConfig
from goalbayes.symbols.transitions import transition_counts
from goalbayes.workflow.seeds import child_seed, numpy_rng

__all__ = [
    "CAUSAL_FORMAT",
    "CausalAlphabet",
    "OnlineGoalPosterior",
    "OnlineSequence",
    "SwingRecord",
    "candidate_concentration",
    "decision",
    "infer_goal_online",
    "prepare_causal",
]

#: Version of the preparation's layout and rules (part of every cache key).
CAUSAL_FORMAT = "goalbayes-causal/7"
#: Default threshold pair of a decision: P(infeasible) >= upper or <= lower.
THRESHOLDS = (0.95, 0.05)
#: Mass of the interval printed and recorded after each swing.
INTERVAL = 0.90
#: Neighbour candidates asked beyond K, so rows at distance exactly 0 can be skipped.
_EXTRA = 4

#: Kernel sd (rad) over G of the causal chains: none. The table's 0.2 pools the barrier's
#: own goal (hitting on 10 % of its swings) with the goals above it (1 % or less), which on
#: tuning seeds 7000-7007 (pi/8) put every goal-achieved posterior on the wrong side (8/8,
#: P = 1); with 0 every full-recording side was right (16/16).
CAUSAL_GOAL_BANDWIDTH = 0.0

_MEMO: dict[str, CausalAlphabet] = {}


# --------------------------------------------------------------------------- concentration
#: The dispersion models of :func:`candidate_concentration`.
DISPERSIONS = ("mixture", "swing", "table")


def swing_dispersion(swing_counts: np.ndarray, chain: np.ndarray) -> np.ndarray:
    """``(n_G, M)`` the Dirichlet total ``A`` of each row of a swing, by the method of moments.

    Swing ``s`` of a candidate, row ``i`` with ``n_si`` transitions: if its row
    proportions are ``Dirichlet(A_i p_i)`` around the chain ``p_i``, Pearson's
    ``X2_si = sum_j (c_sij - n_si p_ij)^2 / (n_si p_ij)`` has expectation
    ``(M - 1) (1 + (n_si - 1) phi_i)`` with ``phi_i = 1 / (1 + A_i)`` (1 for a row whose
    transitions are all the same, 0 for a multinomial). ``phi_i`` is the ratio of the summed
    excess over the summed ``n_si - 1``, clipped to ``[1e-6, 1]``.

    Args:
        swing_counts: ``(n_G, S, M, M)`` counts of every candidate swing (all-zero padding
            swings are ignored).
        chain: ``(n_G, M, M)`` the pooled rows ``p``.
    """
    c = np.asarray(swing_counts, dtype=np.float64)
    m = c.shape[-1]
    n = c.sum(-1)  # (n_G, S, M)
    expected = n[..., None] * chain[:, None]
    x2 = ((c - expected) ** 2 / np.maximum(expected, 1e-300)).sum(-1)
    used = n >= 2
    excess = np.where(used, x2 / max(m - 1, 1) - 1.0, 0.0).sum(1)
    spread = np.where(used, n - 1.0, 0.0).sum(1)
    phi = np.clip(excess / np.maximum(spread, 1.0), 1e-6, 1.0)
    return 1.0 / phi - 1.0 + 1e-9


def candidate_concentration(
    counts: np.ndarray,
    goals: np.ndarray,
    side: np.ndarray,
    pseudocount: float,
    bandwidth: float = CAUSAL_GOAL_BANDWIDTH,
    *,
    dispersion: str = "swing",
    swing_counts: np.ndarray | None = None,
) -> np.ndarray:
    """Dirichlet concentrations of every goal's chain from its candidates' counts.

    The one place where the dispersion model enters the causal mode, so that a later one is
    a change here:

    * ``"table"``: the likelihood table's (:func:`~goalbayes.models.goal_table
      .effective_counts` ``C / V``, pooled over neighbouring goals within a side by
      :func:`~goalbayes.models.goal_table.smooth_over_goals`, plus the pseudocount): the
      chain's Monte-Carlo uncertainty, shared by the swings (a Polya urn over swings);
    * ``"swing"`` (default): every swing's rows are ``Dirichlet(alpha + A_i(G) p_i(G))``
      around the pooled chain ``p(G)`` (``alpha`` the pseudocount, so that a transition the
      candidates never made costs a swing a bounded penalty; the same pooling over goals),
      ``A`` estimated from the
      candidates' own swings (:func:`swing_dispersion`, its excess pooled over goals the
      same way): the swing-to-swing variation of a movement, which the shared chain
      ignores; the swings are then independent given G.

    Args:
        counts: ``(n_G, T, M, M)`` transition counts of each candidate trial.
        goals: ``(n_G,)`` the goal grid.
        side: ``(n_G,)`` bool, the grid points below the barrier.
        pseudocount: Dirichlet pseudocount.
        bandwidth: Kernel sd (rad) over G; 0 keeps each goal's own counts.
        dispersion: ``"swing"`` or ``"table"``.
        swing_counts: ``(n_G, S, M, M)`` counts of the candidates' swings (``"swing"``).

    Returns:
        ``(n_G, M, M)`` concentrations.
    """
    if dispersion not in ("swing", "table"):
        raise ValueError(f"dispersion must be 'swing' or 'table', got {dispersion!r}")
    eff, _ = effective_counts(np.asarray(counts, dtype=np.float64), pseudocount)
    eff = smooth_over_goals(eff, np.asarray(goals), None, float(bandwidth), side=side)
    if dispersion == "table":
        return pseudocount + eff
    if swing_counts is None:
        raise ValueError("dispersion='swing' needs the candidates' swing_counts")
    chain = (eff + pseudocount) / (eff + pseudocount).sum(-1, keepdims=True)
    a = swing_dispersion(swing_counts, chain)  # (n_G, M)
    a = smooth_over_goals(a[:, :, None], np.asarray(goals), None, float(bandwidth), side=side)
    return pseudocount + a[:, :, 0, None] * chain


#: Fewest candidate swings of a class (hit / no hit) for its own component.
MIN_CLASS_SWINGS = 10


def swing_components(
    counts: np.ndarray,
    goals: np.ndarray,
    side: np.ndarray,
    pseudocount: float,
    bandwidth: float = CAUSAL_GOAL_BANDWIDTH,
    *,
    dispersion: str = "mixture",
    swing_counts: np.ndarray | None = None,
    hit: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """The swing model of every goal: components' concentrations and log weights.

    ``"mixture"`` (default): a swing either touches the barrier or not, and the two kinds
    differ in every row at once (a swing-level difference no row-wise dispersion
    carries). Each goal's swings are a two-component mixture: weight ``(n_c + 1/2) /
    (n + 1)`` of the candidates' swings of kind ``c``, each kind a ``"swing"`` model fitted
    on its own candidate swings (a kind with fewer than :data:`MIN_CLASS_SWINGS` swings at
    a goal takes that kind's component of the nearest goal that has them: a rare hit of a
    goal above the barrier looks like the hits of the barrier's goal, not like the goal's
    usual swings). ``"swing"`` and ``"table"``: one component of
    :func:`candidate_concentration`.

    Args:
        counts, goals, side, pseudocount, bandwidth, swing_counts: As
            :func:`candidate_concentration`.
        dispersion: ``"mixture"``, ``"swing"`` or ``"table"``.
        hit: ``(n_G, S)`` bool, the candidate swings that touched the barrier.

    Returns:
        ``(n_G, C, M, M)`` concentrations and ``(n_G, C)`` log weights (``C`` = 2 or 1).
    """
    if dispersion != "mixture":
        conc = candidate_concentration(
            counts, goals, side, pseudocount, bandwidth, dispersion=dispersion,
            swing_counts=swing_counts,
        )  # fmt: skip
        return conc[:, None], np.zeros((conc.shape[0], 1))
    if swing_counts is None or hit is None:
        raise ValueError("dispersion='mixture' needs swing_counts and hit")
    sc = np.asarray(swing_counts, dtype=np.float64)
    real = sc.sum((-1, -2)) > 0
    pooled = candidate_concentration(counts, goals, side, pseudocount, bandwidth,
                                     dispersion="swing", swing_counts=sc)  # fmt: skip
    comps, logw = [], []
    g = np.asarray(goals, dtype=np.float64)
    for kind in (True, False):
        mask = real & (hit == kind)
        n_c = mask.sum(1)
        logw.append(np.log((n_c + 0.5) / (real.sum(1) + 1.0)))
        part = np.where(mask[..., None, None], sc, 0.0)
        own = candidate_concentration(part, goals, side, pseudocount, bandwidth,
                                      dispersion="swing", swing_counts=part)  # fmt: skip
        enough = np.flatnonzero(n_c >= MIN_CLASS_SWINGS)
        if enough.size == 0:
            comps.append(pooled)
            continue
        # a kind too rare at a goal: the same kind's swings of the nearest goal that has them
        near = enough[np.abs(g[:, None] - g[enough][None, :]).argmin(1)]
        comps.append(own[near])
    return np.stack(comps, 1), np.stack(logw, 1)


# --------------------------------------------------------------------------- preparation
@dataclass(frozen=True)
class CausalAlphabet:
    """The causal mode's preparation: everything but the demonstration (raw arrays).

    Attributes:
        goals: ``(n_G,)`` the goal grid.
        theta_min: The imitator's barrier.
        length: The imitator's pendulum length (positions ``l (sin, cos)``).
        dt: Sampling interval of the candidates (and of the demonstrations it serves).
        lags: Delay-embedding lags.
        reference: ``(R, T_r, 2)`` positions of the reference actions.
        mixture: ``name -> array`` the fitted mixture (dimensions, weights, shapes, rates,
            n_reference, n_neighbors).
        concentration: ``dispersion -> (n_G, C, M, M)`` the concentrations of the swing
            model's components under each dispersion model (:func:`swing_components`).
        log_mix: ``dispersion -> (n_G, C)`` the components' log weights.
        learning_rate: ``dispersion -> eta`` calibrated on the body (:func:`learning_rate`).
        counts: ``(n_G, M, M)`` the candidates' pooled transition counts.
        settings: The key the preparation was made for, and what it recorded.
        seconds: Wall time of the preparation when it was computed (s).
    """

    goals: np.ndarray
    theta_min: float
    length: float
    dt: float
    lags: int
    reference: np.ndarray
    mixture: dict[str, Any]
    concentration: dict[str, np.ndarray]
    log_mix: dict[str, np.ndarray]
    learning_rate: dict[str, float]
    counts: np.ndarray
    settings: dict[str, Any] = field(default_factory=dict)
    seconds: float = float("nan")

    @property
    def n_symbols(self) -> int:
        return int(self.counts.shape[-1])

    def estimator(self) -> WeibullGammaMixture:
        """The fitted :class:`WeibullGammaMixture` (rebuilt from its parameters)."""
        m = self.mixture
        est = WeibullGammaMixture(n_neighbors=int(m["n_neighbors"]))
        est.dimensions_ = np.asarray(m["dimensions"], dtype=np.float64)
        est.weights_ = np.asarray(m["weights"], dtype=np.float64)
        est.shapes_ = np.asarray(m["shapes"], dtype=np.float64)
        est.rates_ = np.asarray(m["rates"], dtype=np.float64)
        est.n_reference_ = int(m["n_reference"])
        est.n_components_ = int(len(est.dimensions_))
        est.scale_ = float(m["scale"])
        est.n_features_in_ = 2 * int(self.lags)
        return est


class _Symboliser:
    """Symbols of embedding windows against the fixed reference (tree built once)."""

    def __init__(self, alphabet: CausalAlphabet, distance_floor: float = 1e-8) -> None:
        rows = np.concatenate([delay_embed(r, alphabet.lags) for r in alphabet.reference])
        self.scale = reference_scale(rows)
        self.tree = cKDTree(rows)
        self.n_ref = int(rows.shape[0])
        self.mixture = alphabet.estimator()
        self.k = int(self.mixture.n_neighbors)
        self.floor = float(distance_floor)

    def distances(self, windows: np.ndarray) -> np.ndarray:
        """``(n, K)`` scaled, floored distances of the windows to the reference, neighbours
        at distance exactly 0 (a clamped state repeated) skipped."""
        n = windows.shape[0]
        kq = self.k + _EXTRA
        out = np.empty((n, self.k))
        rows = np.arange(n)
        while rows.size:
            d, _ = self.tree.query(windows[rows], k=kq, workers=1)
            d = d.reshape(rows.size, kq)
            keep = d > 0
            ok = keep.sum(1) >= self.k
            plain = d[:, 0] > 0  # no repeat at all: the first K (the usual case)
            out[rows[plain]] = d[plain, : self.k]
            for r in np.flatnonzero(ok & ~plain):
                out[rows[r]] = d[r][keep[r]][: self.k]
            rows = rows[~ok]
            kq *= 2
            if kq > self.n_ref:
                raise ValueError("too many exact repeats of a reference state")  # pragma: no cover
        out /= self.scale
        np.maximum(out, self.floor, out=out)
        return out

    def symbols(self, windows: np.ndarray) -> np.ndarray:
        """``(n,)`` int symbols of ``(n, 2 lags)`` windows."""
        if windows.shape[0] == 0:
            return np.zeros(0, dtype=np.int64)
        return self.mixture.predict_from_distances(self.distances(windows), self.n_ref)


def _segments(
    symbols: np.ndarray, theta: np.ndarray, clamped: np.ndarray
) -> list[tuple[np.ndarray, bool]]:
    """The complete swings' symbol runs, cut as :func:`~goalbayes.models.goal_table
    .swing_observations` cuts a demonstration (bottom passage to bottom passage), and
    whether the swing touched the barrier."""
    edges = bottom_passages(theta)
    edges = edges[(edges > 0) & (edges < len(symbols))]
    bounds = list(zip(edges[:-1], edges[1:], strict=True))
    return [(symbols[a:b], bool(clamped[a:b].any())) for a, b in bounds if b - a >= 2]


def _positions(theta: np.ndarray, length: float) -> np.ndarray:
    return np.stack([length * np.sin(theta), length * np.cos(theta)], axis=-1)


def _candidates(
    body: Pendulum, goals: np.ndarray, trials: int, seed: int, seconds: float,
    transient: float, dt: float, sensor: Sensor, backend: str,
) -> tuple[np.ndarray, np.ndarray]:  # fmt: skip
    """``(n_G, trials, T)`` angles of simulated actions as the sensor records them, and
    whether each sample sat on the barrier (the simulator's ``clamped``)."""
    step = sensor.integration_step(dt)
    cand = simulate_candidates(
        body, goals, num_trials=trials, seed=seed, duration=transient + seconds,
        transient=transient, dt=step, backend=backend,
    )  # fmt: skip
    cand = sensor.observe(cand, seed=child_seed(seed, "sensor"))
    shape = (len(goals), trials, -1)
    return cand.theta.numpy().reshape(shape), cand.clamped.numpy().reshape(shape)


def causal_key(
    body: Pendulum,
    *,
    goals: np.ndarray,
    dt: float,
    seed: int,
    method: MethodConfig,
    sensor: Sensor,
    reference_trials: int,
    candidate_seconds: float,
    transient: float,
    fit_rows: int,
    goal_bandwidth: float,
    backend: str,
) -> dict[str, Any]:
    """The fields that determine a preparation (its cache key, without the code digest)."""
    return {
        "format": CAUSAL_FORMAT,
        "body": {
            k: float(getattr(body, k))
            for k in ("mass", "length", "gravity", "theta_min", "noise_std")
        },
        "goals": [float(g) for g in goals],
        "dt": float(dt),
        "seed": int(seed),
        "method": method.to_dict(),
        "sensor": sensor.to_dict(),
        "reference_trials": int(reference_trials),
        "candidate_seconds": float(candidate_seconds),
        "transient": float(transient),
        "fit_rows": int(fit_rows),
        "goal_bandwidth": float(goal_bandwidth),
        "backend": str(backend),
    }  # the grid holds the barrier when it was added


def prepare_causal(
    body: Pendulum,
    *,
    goals: Sequence[float] | None = None,
    dt: float = 0.01,
    seed: int = 0,
    method: MethodConfig | None = None,
    sensor: Sensor | None = None,
    reference_trials: int = 2,
    candidate_seconds: float = 50.0,
    transient: float = 10.0,
    fit_rows: int = 20000,
    goal_bandwidth: float = CAUSAL_GOAL_BANDWIDTH,
    backend: str = DEFAULT_BACKEND,
    barrier_in_grid: bool = True,
    calibration_trials: int = 4,
    cache: Any = None,
) -> CausalAlphabet:
    """The causal mode's alphabet and chains for one body, sensor, grid, seed and method.

    Cached in this process and, given ``cache`` (a :class:`~goalbayes.workflow.cache.Cache`
    or a folder), across runs, keyed by every argument here and the code's digest.

    Args:
        body: The imitator's pendulum (scalar parameters).
        goals: The goal grid (default ``0, 0.05, ..., 0.9``).
        dt: Sampling interval of the demonstrations it will serve (s).
        seed: Root seed of the reference and candidate actions and the alphabet's rows.
        method: Symbol settings (lags, K, components, pseudocount; ``num_actions``
            candidates per goal); default :data:`goalbayes.symbols.DEFAULT`.
        sensor: The sensor through which the demonstrations are recorded (``None``: the
            identity); the candidates are observed through it.
        reference_trials: Actions per goal in the K-NN reference set.
        candidate_seconds: Kept seconds of each reference and candidate action.
        transient: Seconds dropped from the start of each action.
        fit_rows: Candidate rows the mixture is fitted on.
        goal_bandwidth: Kernel sd over G of :func:`candidate_concentration`.
        backend: Simulator backend.
        barrier_in_grid: Add the barrier ``theta_min`` to the grid (as the kinematic model
            does, :func:`~goalbayes.models.inputs.with_barrier`): the goal-achieved
            movement hits the barrier on some swings, more often than the next grid goal
            above it and less than every goal below it.
        calibration_trials: Actions per goal on which the learning rate is calibrated
            (:func:`learning_rate`).
        cache: ``None`` (in-process only), a ``Cache`` or a folder path.

    Returns:
        The :class:`CausalAlphabet` (``seconds``: the time it took when computed).
    """
    from goalbayes.workflow.cache import Cache, config_hash, source_digest

    method = DEFAULT if method is None else method
    if body.batch_size is not None:
        raise ValueError("body must have scalar parameters")
    g = default_goal_grid() if goals is None else np.asarray(goals, np.float64)
    if barrier_in_grid and g.ndim == 1 and g.size:
        g = with_barrier(g, float(body.theta_min))
    if g.ndim != 1 or g.size < 2 or np.any(np.diff(g) <= 0) or not np.isfinite(g).all():
        raise ValueError("goals must be a strictly increasing finite grid of >= 2 points")
    sensor = (Sensor() if sensor is None else sensor).at(dt)
    key = causal_key(
        body, goals=g, dt=dt, seed=seed, method=method, sensor=sensor,
        reference_trials=reference_trials, candidate_seconds=candidate_seconds,
        transient=transient, fit_rows=fit_rows, goal_bandwidth=goal_bandwidth, backend=backend,
    ) | {"calibration_trials": int(calibration_trials)}  # fmt: skip
    import goalbayes.dimension
    import goalbayes.models.goal_table
    import goalbayes.models.online

    fields = key | {
        "code": source_digest(
            goalbayes.models.online, goalbayes.dimension, goalbayes.models.goal_table
        )
    }
    memo = config_hash(fields)
    if memo in _MEMO:
        return _MEMO[memo]

    def compute() -> dict[str, Any]:
        return _prepare(body, g, dt, seed, method, sensor, reference_trials, candidate_seconds,
                        transient, fit_rows, goal_bandwidth, backend, calibration_trials,
                        key)  # fmt: skip

    if cache is not None and not isinstance(cache, Cache):
        cache = Cache(os.fspath(cache))
    state = compute() if cache is None else cache.get_or_compute("causal", fields, compute)
    alphabet = _from_state(state)
    _MEMO[memo] = alphabet
    return alphabet


def _prepare(body, goals, dt, seed, method, sensor, reference_trials, seconds, transient,
             fit_rows, bandwidth, backend, calibration_trials, key) -> dict[str, Any]:  # fmt: skip
    start = time.perf_counter()
    lags, k = int(method.embedding_lags), int(method.n_neighbors)
    ref_theta, _ = _candidates(body, goals, reference_trials, child_seed(seed, "reference"),
                            seconds, transient, dt, sensor, backend)  # fmt: skip
    reference = _positions(ref_theta.reshape(-1, ref_theta.shape[-1]), float(body.length))
    cand, clamped = _candidates(
        body, goals, int(method.num_actions), child_seed(seed, "candidates"), seconds,
        transient, dt, sensor, backend,
    )  # fmt: skip
    # the alphabet: distances of candidate rows (outside R) to R
    placeholder = {
        "n_neighbors": k, "dimensions": np.ones(1), "weights": np.ones(1), "shapes": np.ones(1),
        "rates": np.ones(1), "n_reference": 1, "scale": 1.0,
    }  # fmt: skip
    pre = CausalAlphabet(goals, float(body.theta_min), float(body.length), float(dt), lags,
                         reference, placeholder, {}, {}, {},
                         np.zeros((len(goals), 1, 1)))  # fmt: skip
    sym = _Symboliser(pre)
    n_g, n_t, steps = cand.shape
    windows = [delay_embed(_positions(cand[b, j], float(body.length)), lags)
               for b in range(n_g) for j in range(n_t)]  # fmt: skip
    per = windows[0].shape[0]
    rng = numpy_rng(seed, "alphabet-rows")
    picks = rng.choice(n_g * n_t * per, size=min(int(fit_rows), n_g * n_t * per), replace=False)
    picks.sort()
    rows = np.stack([windows[p // per][p % per] for p in picks])
    mix = method.mixture(random_state=0)
    mix.fit_distances(sym.distances(rows), sym.n_ref, n_features=2 * lags, scale=sym.scale)
    params = {
        "n_neighbors": k,
        "dimensions": np.asarray(mix.dimensions_),
        "weights": np.asarray(mix.weights_),
        "shapes": np.asarray(mix.shapes_),
        "rates": np.asarray(mix.rates_),
        "n_reference": int(mix.n_reference_),
        "scale": float(sym.scale),
    }
    sym.mixture = CausalAlphabet(goals, 0.0, 1.0, dt, lags, reference, params, {}, {}, {},
                                 np.ones((1, 1, 1))).estimator()  # fmt: skip
    m = int(mix.n_components_)
    symbols = [sym.symbols(w) for w in windows]
    counts = np.stack([transition_counts(q, m) for q in symbols]).reshape(n_g, n_t, m, m)
    swings: list[list[np.ndarray]] = [[] for _ in range(n_g)]
    hits: list[list[bool]] = [[] for _ in range(n_g)]
    for idx, q in enumerate(symbols):
        b, j = divmod(idx, n_t)
        for x, hit in _segments(q, cand[b, j], clamped[b, j]):
            swings[b].append(transition_counts(x, m))
            hits[b].append(hit)
    most = max(len(x) for x in swings)
    padded = np.zeros((n_g, most, m, m))
    hit = np.zeros((n_g, most), dtype=bool)
    for b, x in enumerate(swings):
        padded[b, : len(x)] = np.stack(x)
        hit[b, : len(x)] = hits[b]
    side = goals < float(body.theta_min) - 1e-9
    pc = float(method.pseudocount)
    conc, log_mix = {}, {}
    for d in DISPERSIONS:
        conc[d], log_mix[d] = swing_components(counts, goals, side, pc, bandwidth, dispersion=d,
                                               swing_counts=padded, hit=hit)  # fmt: skip
    # the learning rate: calibrated on further actions of every goal (their own seed)
    cal, cal_clamped = _candidates(
        body, goals, int(calibration_trials), child_seed(seed, "calibration"), seconds,
        transient, dt, sensor, backend,
    )  # fmt: skip
    streams = []  # (goal index, [swing counts])
    for b in range(n_g):
        for j in range(cal.shape[1]):
            q = sym.symbols(delay_embed(_positions(cal[b, j], float(body.length)), lags))
            obs = [transition_counts(x, m) for x, _ in _segments(q, cal[b, j], cal_clamped[b, j])]
            streams.append((b, obs[:CALIBRATION_SWINGS]))
    rates, scores = {}, {}
    for d in DISPERSIONS:
        rates[d], scores[d] = learning_rate(conc[d], log_mix[d], streams, side, urn=d == "table")
    return {
        "goals": goals,
        "theta_min": float(body.theta_min),
        "length": float(body.length),
        "dt": float(dt),
        "lags": lags,
        "reference": reference,
        "mixture": params,
        "concentration": conc,
        "log_mix": log_mix,
        "learning_rate": rates,
        "calibration_score": scores,
        "counts": counts.sum(1),
        "hit_rate": hit.sum(1) / np.maximum((padded.sum((-1, -2)) > 0).sum(1), 1),
        "swings_per_goal": np.array([len(x) for x in swings]),
        "settings": key | {"n_symbols": m, "n_reference_rows": int(sym.n_ref)},
        "seconds": time.perf_counter() - start,
    }


def _from_state(state: Mapping[str, Any]) -> CausalAlphabet:
    return CausalAlphabet(
        goals=np.asarray(state["goals"], dtype=np.float64),
        theta_min=float(state["theta_min"]),
        length=float(state["length"]),
        dt=float(state["dt"]),
        lags=int(state["lags"]),
        reference=np.asarray(state["reference"], dtype=np.float64),
        mixture=dict(state["mixture"]),
        concentration={
            k: np.asarray(v, dtype=np.float64) for k, v in state["concentration"].items()
        },
        log_mix={k: np.asarray(v, dtype=np.float64) for k, v in state["log_mix"].items()},
        learning_rate={k: float(v) for k, v in state["learning_rate"].items()},
        counts=np.asarray(state["counts"], dtype=np.float64),
        settings=dict(state["settings"]),
        seconds=float(state["seconds"]),
    )


# --------------------------------------------------------------------------- online
@dataclass(frozen=True)
class SwingRecord:
    """What the posterior says after one completed swing.

    Attributes:
        swing: Index of the swing (0 = the first complete one).
        time: Observation time (s from the first sample) of the last sample it used.
        sample: Index of that sample.
        p_infeasible: ``P(G < theta_min)``.
        mean: Posterior mean of G.
        low, high: The 90 % highest-density interval of G.
        seconds: Wall time of the update that completed it (s; shared by the swings
            completed in one call).
    """

    swing: int
    time: float
    sample: int
    p_infeasible: float
    mean: float
    low: float
    high: float
    seconds: float


def swing_terms(
    conc: np.ndarray, log_mix: np.ndarray, swings: Sequence[np.ndarray], *, urn: bool
) -> np.ndarray:
    """``(n_G, n)`` the log-likelihood terms of a sequence of swings under every goal.

    Swing ``n``'s term is ``log sum_c w_c DM(H_n | a_c + U_n)`` with ``U_n`` the urn (the
    earlier swings' summed counts) when ``urn`` (the table's shared chain), else 0.
    """
    out = np.zeros((conc.shape[0], len(swings)))
    total = np.zeros(conc.shape[-2:])
    for n, obs in enumerate(swings):
        out[:, n] = logsumexp(
            log_mix + dm_rows(obs.astype(np.float64), conc + total).sum(-1), axis=1
        )
        if urn:
            total = total + obs
    return out


#: Swings of each calibration action that the learning rate is calibrated on.
CALIBRATION_SWINGS = 30
#: The learning rates tried, from 1/50 to 1 (1 = the stated swing model itself).
LEARNING_RATES = np.geomspace(0.02, 1.0, 41)


def learning_rate(
    conc: np.ndarray,
    log_mix: np.ndarray,
    streams: Sequence[tuple[int, Sequence[np.ndarray]]],
    side: np.ndarray,
    *,
    urn: bool,
    rates: np.ndarray = LEARNING_RATES,
) -> tuple[float, float]:
    """The learning rate ``eta`` of the swing likelihood, calibrated on the body's actions.

    The swing model is not the movement's: now and then one swing is scored tens of nats
    more likely under a goal on the wrong side than under its own (on tuning seeds 7000-7019,
    pi/8, 4 of 20 goal-achieved demonstrations crossed P(infeasible) >= 0.95 before the right
    side won). The generalised posterior ``p(G | H_1..n) ~ p(G) prod_m p(H_m | G)^eta``
    (a learning rate, as in SafeBayes, Grünwald 2012) keeps the posterior odds of a wrong
    goal ``h`` against the true one ``g`` a test supermartingale when every swing's
    tempered ratio is an e-variable, ``E_g[(p(H | h) / p(H | g))^eta] <= 1`` (then Ville's
    inequality bounds the chance that the odds ever reach ``c`` by ``1 / c``). ``eta`` is
    the largest rate tried at which this holds, in the mean over the calibration swings, for
    every goal ``g`` of the grid and every goal ``h`` on the other side of the barrier:
    simulations of the body alone (their own seed; no demonstration); 1 is the stated model.
    The rule is conservative for a correct model: the expectation is then exactly 1 at
    ``eta = 1``, so its sample mean exceeds 1 about half the time and ``eta`` lands a little
    below 1.

    Args:
        conc, log_mix: The swing model (:func:`swing_components`).
        streams: ``(goal index, swing counts)`` of every calibration action.
        side: ``(n_G,)`` bool, the goals below the barrier.
        urn: The table's shared chain (a Polya urn) instead of independent swings.
        rates: The learning rates tried, ascending.

    Returns:
        ``(eta, worst)``: the chosen rate and the largest ``log E[(p_h / p_g)^eta]`` at it.
    """
    side = np.asarray(side, dtype=bool)
    per_goal: dict[int, list[np.ndarray]] = {}
    for b, obs in streams:
        if len(obs):
            per_goal.setdefault(b, []).append(swing_terms(conc, log_mix, obs, urn=urn))
    diffs = []
    for b, parts in per_goal.items():
        t = np.concatenate(parts, 1)  # (n_G, swings)
        wrong = np.flatnonzero(side != side[b])
        if wrong.size:
            diffs.append(t[wrong] - t[b])
    if not diffs:
        return 1.0, float("nan")
    ordered = np.sort(np.asarray(rates, dtype=np.float64))
    best, worst = float(ordered[0]), float("nan")
    for i, eta in enumerate(ordered):
        w = max(float((logsumexp(eta * d, axis=1) - np.log(d.shape[1])).max()) for d in diffs)
        if w > 0:
            if i == 0:  # not even the smallest rate holds: say so, and report its excess
                warnings.warn(
                    f"no learning rate tried holds the calibration (the smallest, {eta:g}, "
                    f"gives a wrong-side excess of {w:.3g} > 0); using it",
                    UserWarning,
                    stacklevel=2,
                )
                worst = w
            break
        best, worst = float(eta), w
    return best, worst


class OnlineGoalPosterior:
    """The goal posterior fed with samples as they arrive; its state after every swing.

    Args:
        alphabet: The causal preparation (:func:`prepare_causal`).
        prior: ``None``/``"uniform"`` (uniform on the grid) or ``(n_G,)`` weights.
        body: The imitator's pendulum (for the infeasible region); default: a pendulum
            with the preparation's barrier and length.
        settings: Extra settings recorded in every posterior.
        dispersion: The swing model (:func:`candidate_concentration`): ``"swing"``
            (default; swings independent given G, each with its own row proportions) or
            ``"table"`` (the likelihood table's shared chain, a Polya urn over swings).
        learning_rate: The exponent ``eta`` on every swing's likelihood; ``None``: the one
            calibrated in the preparation (:func:`learning_rate`), 1: the swing model
            itself.

    Example::

        online = OnlineGoalPosterior(prepare_causal(body, dt=demo.dt))
        for chunk in stream:                  # any chunking of the angle samples
            for post in online.update(chunk):  # one GoalPosterior per completed swing
                print(post.prob_infeasible())
    """

    def __init__(
        self,
        alphabet: CausalAlphabet,
        *,
        prior: Any = None,
        body: Pendulum | None = None,
        settings: Mapping[str, Any] | None = None,
        dispersion: str = "swing",
        learning_rate: float | None = None,
    ) -> None:
        if dispersion not in DISPERSIONS:
            raise ValueError(f"dispersion must be one of {DISPERSIONS}, got {dispersion!r}")
        self._log_mix = alphabet.log_mix[dispersion]
        self.dispersion = dispersion
        self.alphabet = alphabet
        self._conc = alphabet.concentration[dispersion]
        self.learning_rate = (
            float(alphabet.learning_rate[dispersion]) if learning_rate is None
            else float(learning_rate)
        )  # fmt: skip
        self._sym = _Symboliser(alphabet)
        n_g = len(alphabet.goals)
        if prior is None or (isinstance(prior, str) and prior == "uniform"):
            w = np.full(n_g, 1.0 / n_g)
        else:
            w = np.asarray(prior, dtype=np.float64).reshape(-1)
            if w.shape != (n_g,) or not np.isfinite(w).all() or (w < 0).any() or w.sum() <= 0:
                raise ValueError(f"prior must be 'uniform' or {n_g} non-negative weights")
            w = w / w.sum()
        self.prior_weights = w
        with np.errstate(divide="ignore"):
            self._log_prior = np.log(w)
        self.body = body or Pendulum(theta_min=alphabet.theta_min, length=alphabet.length)
        self._settings = dict(settings or {})
        self._theta: list[float] = []  # unwrapped angles so far
        self._turns, self._last_raw = 0, None
        self.busy_seconds = 0.0  # wall time spent in update()
        self._symbols: list[int] = []
        self._passages: list[int] = []
        self._done_edges = 0  # passages whose swing (ending there) was emitted or dropped
        self._urn = np.zeros((alphabet.n_symbols,) * 2)
        self._log_lik = np.zeros((n_g, 0))
        self._obs: list[np.ndarray] = []
        self.records: list[SwingRecord] = []
        self.posteriors: list[GoalPosterior] = []

    # ---------------------------------------------------------------- state
    @property
    def num_samples(self) -> int:
        return len(self._theta)

    @property
    def num_swings(self) -> int:
        return len(self._obs)

    @property
    def log_weights(self) -> np.ndarray:
        """``(n_G,)`` unnormalised log posterior (prior + sequential urn terms)."""
        return self._log_prior + self._log_lik.sum(1)

    @property
    def posterior(self) -> GoalPosterior:
        """The current posterior (the prior before the first complete swing)."""
        return self.posteriors[-1] if self.posteriors else self._make_posterior()

    # ---------------------------------------------------------------- feeding
    def update(self, samples: Any) -> list[GoalPosterior]:
        """Feed angle samples (rad, at the preparation's interval); any chunk size.

        Args:
            samples: A scalar or ``(n,)`` array of angles (wrapped or unwrapped: they are
                unwrapped against the previous sample), or a one-trial Trajectory.

        Returns:
            The posteriors of the swings this chunk completed (often none, or one).
        """
        start = time.perf_counter()
        if isinstance(samples, Trajectory):
            if not math.isclose(float(samples.dt), self.alphabet.dt, rel_tol=1e-6):
                raise ValueError(
                    f"samples are {samples.dt:g} s apart, the preparation's are "
                    f"{self.alphabet.dt:g} s: prepare the causal mode at the recording's interval"
                )
            samples = one_trial(samples, what="samples").theta.reshape(-1).numpy()
        x = np.atleast_1d(np.asarray(samples, dtype=np.float64)).reshape(-1)
        if not np.isfinite(x).all():
            raise ValueError("samples contain NaN or inf")
        if x.size == 0:
            return []
        first = len(self._theta)
        # np.unwrap of the whole series, chunk by chunk: whole turns counted as integers,
        # so an unwrapped series is kept bit for bit and every chunking gives the same
        last = x[0] if self._last_raw is None else self._last_raw
        d = np.diff(np.concatenate([[last], x]))
        jumps = np.where(np.abs(d) > np.pi, -np.round(d / (2 * np.pi)), 0.0).astype(np.int64)
        turns = self._turns + np.cumsum(jumps)
        self._turns, self._last_raw = int(turns[-1]), float(x[-1])
        unwrapped = x + 2 * np.pi * turns
        theta_all = np.concatenate([np.asarray(self._theta[max(first - 1, 0) :]), unwrapped])
        turn = np.floor((theta_all - np.pi) / (2 * np.pi))
        base = max(first - 1, 0)
        self._passages += [int(base + i) for i in np.flatnonzero(np.diff(turn) != 0) + 1]
        self._theta += unwrapped.tolist()
        lags = self.alphabet.lags
        n_rows = len(self._theta) - lags + 1
        have = len(self._symbols)
        if n_rows > have:
            lo = have
            seg = np.asarray(self._theta[lo : lo + (n_rows - have) + lags - 1])
            win = delay_embed(_positions(seg, self.alphabet.length), lags)
            self._symbols += self._sym.symbols(win).tolist()
        new: list[GoalPosterior] = []
        # swing k runs from passage k to passage k + 1 (both > 0 and < number of rows)
        edges = [e for e in self._passages if 0 < e]
        # (as swing_observations: an edge counts once the window starting there exists)
        while self._done_edges + 1 < len(edges) and edges[self._done_edges + 1] < len(
            self._symbols
        ):
            a, b = edges[self._done_edges], edges[self._done_edges + 1]
            self._done_edges += 1
            if b - a < 2:
                continue
            seg = np.asarray(self._symbols[a:b])
            obs = transition_counts(seg, self.alphabet.n_symbols)
            conc = self._conc + self._urn
            term = self.learning_rate * logsumexp(
                self._log_mix + dm_rows(obs.astype(np.float64), conc).sum(-1), axis=1
            )
            self._log_lik = np.concatenate([self._log_lik, term[:, None]], 1)
            if self.dispersion == "table":  # the shared chain: the urn learns it
                self._urn = self._urn + obs
            self._obs.append(obs)
            last = b + lags - 1  # the last sample of the window at the closing edge
            post = self._make_posterior(last)
            self.posteriors.append(post)
            new.append(post)
        seconds = time.perf_counter() - start
        self.busy_seconds += seconds
        for post in new:
            self.records.append(self._record(post, seconds))
        return new

    def _record(self, post: GoalPosterior, seconds: float) -> SwingRecord:
        lo, hi = post.hdi(INTERVAL)
        return SwingRecord(
            swing=len(self.records),
            time=float(post.settings["swing_time"]),
            sample=int(post.settings["swing_sample"]),
            p_infeasible=post.prob_infeasible(),
            mean=post.mean(),
            low=lo,
            high=hi,
            seconds=float(seconds),
        )

    def _make_posterior(self, last_sample: int | None = None) -> GoalPosterior:
        a = self.alphabet
        goals = a.goals
        lw = self.log_weights
        log_z = float(logsumexp(lw))
        w = np.exp(lw - log_z)
        n = len(self._obs)
        if n and self.dispersion == "table":
            ll = self.learning_rate * dm_log_lik(self._conc[:, 0], np.stack(self._obs))
        elif n:
            ll = self._log_lik.copy()  # independent swings: their own terms are the LOO's
        else:
            ll = np.zeros((len(goals), 0))
        settings = {
            "engine": "grid",
            "model": "dof-causal",
            "dispersion": self.dispersion,
            "learning_rate": self.learning_rate,
            "tempered_log_evidence": float(log_z) if n else 0.0,
            "body": {"theta_min": a.theta_min, "length": a.length},
            "n_symbols": a.n_symbols,
            "swings": n,
            "swing_sample": -1 if last_sample is None else int(last_sample),
            "swing_time": 0.0 if last_sample is None else float(last_sample * a.dt),
            "causal": {k: v for k, v in a.settings.items() if k in ("seed", "reference_trials",
                                                                    "candidate_seconds")},
        } | self._settings  # fmt: skip
        result = EngineResult(
            values={"G": goals},
            weights=w,
            log_lik=ll,
            site_log_lik={"transitions": ll},
            prior_values={"G": goals},
            prior_weights=self.prior_weights,
            engine="grid",
            target="G",
            # the evidence of a tempered likelihood is no marginal likelihood: kept in the
            # settings, and NaN for anything that compares evidences
            log_evidence=(log_z if n else 0.0) if self.learning_rate == 1.0 else float("nan"),
        )
        const = {"observation_counts": np.stack(self._obs)} if n else {}
        return GoalPosterior.from_engine(
            result,
            infeasible=InfeasibleGoals(self.body),
            settings=settings,
            constant_data=const,
        )


# --------------------------------------------------------------------------- the sequence
@dataclass(frozen=True)
class OnlineSequence:
    """The posterior after every swing of one demonstration.

    Attributes:
        posteriors: One :class:`GoalPosterior` per completed swing.
        records: One :class:`SwingRecord` per completed swing.
        theta_min: The barrier.
        preparation_seconds: Time of the preparation when it was computed (s).
        settings: The preparation's key and the run's settings.
    """

    posteriors: tuple[GoalPosterior, ...]
    records: tuple[SwingRecord, ...]
    theta_min: float
    preparation_seconds: float
    settings: dict[str, Any] = field(default_factory=dict)
    update_seconds: float = float("nan")

    def __len__(self) -> int:
        return len(self.records)

    @property
    def final(self) -> GoalPosterior:
        """The full-recording posterior (the last swing's)."""
        if not self.posteriors:
            raise ValueError("no complete swing was observed")
        return self.posteriors[-1]

    def p_infeasible(self) -> np.ndarray:
        return np.array([r.p_infeasible for r in self.records])

    def times(self) -> np.ndarray:
        return np.array([r.time for r in self.records])

    def rows(self) -> list[dict[str, Any]]:
        """One dict per swing (the CSV/JSON the CLI writes)."""
        return [dict(r.__dict__) for r in self.records]

    def decision(self, thresholds: tuple[float, float] = THRESHOLDS) -> dict[str, Any]:
        """See :func:`decision`."""
        return decision(self.times(), self.p_infeasible(), thresholds)

    def to_inference_data(self, **kwargs: Any):
        """arviz InferenceData with a ``swing`` dimension
        (:func:`goalbayes.diagnostics.online_inference_data`)."""
        from goalbayes.diagnostics import online_inference_data

        return online_inference_data(self, **kwargs)


def decision(
    times: Sequence[float], p: Sequence[float], thresholds: tuple[float, float] = THRESHOLDS
) -> dict[str, Any]:
    """When a sequence of ``P(infeasible)`` first decides, and whether it ever crossed both.

    Args:
        times: ``(n,)`` observation times of the posteriors (s).
        p: ``(n,)`` their ``P(infeasible)``.
        thresholds: ``(upper, lower)``: ``p >= upper`` decides "infeasible", ``p <= lower``
            "feasible".

    Returns:
        ``{"decided": None | "infeasible" | "feasible", "time", "swing", "ever_infeasible",
        "ever_feasible"}`` (``time``/``swing`` None when undecided).
    """
    upper, lower = (float(v) for v in thresholds)
    if not 0 <= lower < upper <= 1:
        raise ValueError(
            f"thresholds must be (upper, lower) with 0 <= lower < upper <= 1, got {thresholds}"
        )
    p = np.asarray(p, dtype=np.float64)
    hi, lo = p >= upper, p <= lower
    first = np.flatnonzero(hi | lo)
    out: dict[str, Any] = {
        "decided": None, "time": None, "swing": None,
        "ever_infeasible": bool(hi.any()), "ever_feasible": bool(lo.any()),
    }  # fmt: skip
    if first.size:
        i = int(first[0])
        out |= {"decided": "infeasible" if hi[i] else "feasible", "time": float(times[i]),
                "swing": i}  # fmt: skip
    return out


def infer_goal_online(
    demonstration: Trajectory | np.ndarray,
    *,
    body: Pendulum | None = None,
    grid: Sequence[float] | None = None,
    prior: Any = None,
    seed: int = 0,
    method: MethodConfig | None = None,
    sensor: Sensor | None = None,
    chunk: int | None = None,
    cache: Any = None,
    dt: float | None = None,
    on_swing: Callable[[SwingRecord], None] | None = None,
    dispersion: str = "swing",
    learning_rate: float | None = None,
    **preparation: Any,
) -> OnlineSequence:
    """The causal posterior after every swing of a demonstration (the online sibling of
    :func:`~goalbayes.models.goal.infer_goal`).

    Args:
        demonstration: One movement (a one-trial Trajectory, transient dropped) or a ``(T,)``
            angle series (then ``body`` and ``dt`` are needed).
        body: The imitator's pendulum; default: the demonstration's.
        grid: The goal grid (default ``0, 0.05, ..., 0.9``).
        prior: See :class:`OnlineGoalPosterior`.
        seed: Root seed of the preparation (:func:`prepare_causal`).
        method: Symbol settings (default :data:`goalbayes.symbols.DEFAULT`).
        sensor: The recording's sensor (``None``: the identity).
        chunk: Feed the samples in chunks of this size (``None``: all at once); the
            sequence is the same for every chunking.
        cache: A :class:`~goalbayes.workflow.cache.Cache` or folder for the preparation.
        dt: Sampling interval of an array demonstration.
        on_swing: Called with every :class:`SwingRecord` as it is emitted.
        dispersion, learning_rate: See :class:`OnlineGoalPosterior`.
        **preparation: Further keywords of :func:`prepare_causal` (``reference_trials``,
            ``candidate_seconds``, ``fit_rows``, ...).

    Returns:
        The :class:`OnlineSequence`.
    """
    if isinstance(demonstration, Trajectory):
        demo = one_trial(demonstration, what="demonstration")
        theta = demo.theta.reshape(-1).numpy()
        dt = float(demo.dt) if dt is None else dt
        body = demo.body if body is None else body
    else:
        theta = np.asarray(demonstration, dtype=np.float64).reshape(-1)
        if body is None or dt is None:
            raise ValueError("an angle array needs body= and dt=")
    alphabet = prepare_causal(body, goals=grid, dt=float(dt), seed=seed, method=method,
                              sensor=sensor, cache=cache, **preparation)  # fmt: skip
    online = OnlineGoalPosterior(
        alphabet, prior=prior, body=body, dispersion=dispersion, learning_rate=learning_rate
    )
    step = max(len(theta) if not chunk else int(chunk), 1)
    for i in range(0, len(theta), step):
        before = len(online.records)
        online.update(theta[i : i + step])
        if on_swing is not None:
            for r in online.records[before:]:
                on_swing(r)
    return OnlineSequence(
        tuple(online.posteriors), tuple(online.records), alphabet.theta_min,
        alphabet.seconds, dict(alphabet.settings), online.busy_seconds,
    )  # fmt: skip
