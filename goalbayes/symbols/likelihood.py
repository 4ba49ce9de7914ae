"""The DoF-dynamics likelihood of a goal hypothesis (paper 4.2; docs/science.md §4.2-4.3).

Pipeline, fitted once on the demonstration:

1. positions ``l (sin theta, cos theta)`` -> delay embedding with ``embedding_lags``
   lags (``2 k`` dims) -> a :class:`~goalbayes.dimension.WeibullGammaMixture` fitted on
   the demonstration's embedded points (neighbours within the demonstration);
2. every demonstration point gets the symbol of its most likely component; transitions
   are counted (``H_demo``) and smoothed into the joint ``Q`` (eq. 4.2);
3. a candidate movement is embedded the same way and symbolised by the *same* mixture,
   its neighbours searched within the candidate itself (paper 4.2, step 4: this is what
   abstracts away the imitator's own body; the mixture's scale convention normalises
   lengths, see :mod:`goalbayes.dimension.mixture`); its transitions are counted (``H``).

Two directions (docs/science.md §4.3):

* **mimic** (the paper's): ``log L = log Multinomial(H | sum H, Q)`` per candidate trial,
  normalised per transition by default (eq. 4.4) -> :meth:`DoFLikelihood.log_likelihood`;
* **model**: the candidates of one hypothesis (pooled over its trials) define a Markov
  chain ``P'(theta)`` over the same symbols; each *independent observation* of the
  demonstration (a whole demonstration, or a swing) is scored under it, ``sum_ij
  H_obs[i, j] log P'[i, j]`` -> :meth:`DoFLikelihood.observation_log_likelihood`. This is a
  likelihood of the observed data, which Bayesian model comparison needs.

Inputs: a :class:`~goalbayes.sim.Trajectory` (every trial of any batch is one movement;
its positions ``(T, 2)``), an array of observed series ``(..., T, D)``, or a list of
``(T_i, D)`` arrays of different lengths (e.g. one-swing movements).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
import torch

from goalbayes.dimension import WeibullGammaMixture
from goalbayes.features import delay_embed, one_swing
from goalbayes.names import DEFAULT_BACKEND
from goalbayes.sim import EnergyController, Pendulum, Trajectory, simulate
from goalbayes.symbols.method import MethodConfig
from goalbayes.symbols.transitions import (
    DEFAULT_PSEUDOCOUNT,
    conditional_probabilities,
    joint_probabilities,
    markov_log_likelihood,
    multinomial_log_likelihood,
    transition_counts,
)

__all__ = ["DoFLikelihood", "Movements", "as_movements", "simulate_candidates", "single_swings"]


@dataclass(frozen=True)
class Movements:
    """A batch of observed series: ``series[i]`` is ``(T_i, D)`` (one D for all; D = 2 for
    the pendulum's positions); ``batch_shape`` arranges them."""

    series: tuple[np.ndarray, ...]
    batch_shape: tuple[int, ...]

    def __len__(self) -> int:
        return len(self.series)


def as_movements(obj: Any) -> Movements:
    """Normalise the accepted movement formats (see the module docstring).

    Arrays are ``(..., T, D)`` with any ``D >= 1`` observed coordinates per sample (the
    pendulum's positions have D = 2, a two-link arm's hand and elbow D = 4); every movement
    of one call must have the same D.

    Raises:
        ValueError: for NaN/inf, a rank below 2, an empty last axis, or mixed D.
    """
    if isinstance(obj, Movements):
        return obj
    if isinstance(obj, Trajectory):
        pos = obj.positions().numpy()
    elif isinstance(obj, (list, tuple)):
        if not obj:
            raise ValueError("no movements given (empty list)")
        series = tuple(
            _check_series(np.asarray(s, dtype=np.float64), f"movement {i}")
            for i, s in enumerate(obj)
        )
        dims = sorted({s.shape[1] for s in series})
        if len(dims) > 1:
            raise ValueError(f"movements must share one number of coordinates D, got {dims}")
        return Movements(series, (len(series),))
    else:
        pos = obj.detach().cpu().numpy() if isinstance(obj, torch.Tensor) else np.asarray(obj)
    pos = np.asarray(pos, dtype=np.float64)
    if pos.ndim < 2 or pos.shape[-1] < 1:
        raise ValueError(f"positions must have shape (..., T, D), got {pos.shape}")
    lead = pos.shape[:-2]
    flat = pos.reshape(-1, *pos.shape[-2:])
    series = tuple(_check_series(s, f"movement {i}") for i, s in enumerate(flat))
    return Movements(series, tuple(lead) if lead else (1,))


def _check_series(s: np.ndarray, name: str) -> np.ndarray:
    if s.ndim != 2 or s.shape[1] < 1:
        raise ValueError(f"{name} must have shape (T, D), got {s.shape}")
    if not np.isfinite(s).all():
        raise ValueError(f"{name} contains NaN or inf")
    return s


@dataclass
class DoFLikelihood:
    """A fitted DoF-dynamics likelihood; build it with :meth:`fit`.

    Attributes:
        mixture: The Weibull-gamma mixture fitted on the demonstration.
        embedding_lags: Delay-embedding lags ``k`` (``2 k`` dims).
        pseudocount: Dirichlet pseudocount of the transition probabilities.
        demo_symbols: The demonstration's symbol sequences, one per movement.
        demo_counts: ``(n_obs, M, M)`` transition counts of each demonstration movement.
        joint: ``(M, M)`` smoothed joint transition probabilities ``Q`` (pooled).
    """

    mixture: WeibullGammaMixture
    embedding_lags: int
    pseudocount: float
    demo_symbols: list[np.ndarray]
    demo_counts: np.ndarray
    joint: np.ndarray
    info: dict[str, Any] = field(default_factory=dict)

    @property
    def n_symbols(self) -> int:
        return int(self.mixture.n_components_)

    @classmethod
    def fit(
        cls,
        demonstration: Any,
        *,
        embedding_lags: int = 20,
        n_neighbors: int = 10,
        n_components: int | str = "aic",
        max_components: int = 8,
        pseudocount: float = DEFAULT_PSEUDOCOUNT,
        random_state: int = 0,
        mixture: WeibullGammaMixture | None = None,
        method: MethodConfig | None = None,
        **mixture_kwargs: Any,
    ) -> DoFLikelihood:
        """Fit the demonstration's mixture, symbols and transition probabilities.

        Args:
            demonstration: The observed movement(s); several movements (trials, swings)
                are embedded separately and pooled into one reference set.
            embedding_lags: Lags ``k`` of the delay embedding (the paper's 20).
            n_neighbors: K of the K-NN distances (10 by default; see docs/science.md §4.1).
            n_components: ``"aic"`` or a fixed number of mixture components.
            max_components: Largest M tried by AIC.
            pseudocount: Dirichlet pseudocount (> 0).
            random_state: Seed of the mixture's restarts.
            mixture: An unfitted mixture to use instead of the one built from the
                arguments above (its own settings then apply).
            method: A :class:`~goalbayes.symbols.method.MethodConfig` whose settings
                replace ``embedding_lags``, ``n_neighbors``, ``n_components``,
                ``max_components`` and ``pseudocount`` (and the mixture's restarts,
                Theiler window, scale and selection correction); recorded in ``info``.
            **mixture_kwargs: Further :class:`WeibullGammaMixture` arguments.

        Returns:
            The fitted likelihood.
        """
        movements = as_movements(demonstration)
        if method is not None:
            embedding_lags, pseudocount = method.embedding_lags, method.pseudocount
            if mixture is None:
                mixture = method.mixture(random_state).set_params(**mixture_kwargs)
        if mixture is None:
            mixture = WeibullGammaMixture(
                n_neighbors=n_neighbors,
                n_components=n_components,
                max_components=max_components,
                random_state=random_state,
                **mixture_kwargs,
            )
        embedded = _embed_all(movements, embedding_lags, mixture.n_neighbors)
        pooled = np.concatenate(embedded)
        mixture.fit(pooled)
        symbols = _split(mixture.predict(pooled), embedded)
        k = int(mixture.n_components_)
        counts = np.stack([transition_counts(s, k) for s in symbols])
        return cls(
            mixture=mixture,
            embedding_lags=int(embedding_lags),
            pseudocount=float(pseudocount),
            demo_symbols=symbols,
            demo_counts=counts,
            joint=joint_probabilities(counts.sum(0), pseudocount),
            info={
                "n_points": int(pooled.shape[0]),
                "n_movements": len(movements),
                **({"method": method.to_dict()} if method is not None else {}),
            },
        )

    # ---------------------------------------------------------------- symbols
    def symbolize(self, movements: Any, *, pooled: bool = False) -> list[np.ndarray]:
        """Symbol sequence of every movement, neighbours searched within the movement.

        Args:
            movements: Any accepted movement format.
            pooled: Search each movement's neighbours within all the given movements
                together (self excluded) instead of within itself (for batches of short
                movements that form one reference set, like the demonstration's swings).

        Returns:
            A list of ``(T_i - k + 1,)`` int arrays, in the order of the flattened batch.
        """
        mv = as_movements(movements)
        embedded = _embed_all(mv, self.embedding_lags, self.mixture.n_neighbors)
        if pooled:
            pool = np.concatenate(embedded)
            return _split(self.mixture.predict(pool), embedded)
        return self.mixture.predict_many(embedded)  # one thread per movement at a time

    def counts(self, movements: Any, *, pooled: bool = False) -> np.ndarray:
        """``(*batch, M, M)`` transition counts of each movement."""
        mv = as_movements(movements)
        symbols = self.symbolize(mv, pooled=pooled)
        k = self.n_symbols
        return np.stack([transition_counts(s, k) for s in symbols]).reshape(*mv.batch_shape, k, k)

    # ---------------------------------------------------------------- likelihoods
    def mimic_from_counts(self, counts: np.ndarray, normalized: bool = True) -> np.ndarray:
        """Mimic direction from candidate counts ``(*batch, M, M)`` -> ``(*batch,)``."""
        return multinomial_log_likelihood(counts, self.joint, normalized=normalized)

    def model_from_counts(
        self,
        counts: np.ndarray,
        normalized: bool = False,
        observation_counts: np.ndarray | None = None,
    ) -> np.ndarray:
        """Model direction from candidate counts ``(*grid, n, M, M)`` -> ``(*grid, n_obs)``.

        The trials axis (``n``, second to the ``M x M`` cells) is pooled into one chain
        per hypothesis; each observation's counts are scored under it.
        """
        chain = conditional_probabilities(np.asarray(counts).sum(axis=-3), self.pseudocount)
        obs = self.demo_counts if observation_counts is None else np.asarray(observation_counts)
        return markov_log_likelihood(obs, chain[..., None, :, :], normalized=normalized)

    def log_likelihood(
        self, candidates: Any, normalized: bool = True, *, pooled: bool = False
    ) -> np.ndarray:
        """Mimic direction: ``log Multinomial(H_candidate | Q_demo)`` per candidate.

        Args:
            candidates: Simulated movements, e.g. a batched Trajectory ``(B, n, T)``.
            normalized: Divide by each candidate's number of transitions (eq. 4.4).
            pooled: See :meth:`symbolize`.

        Returns:
            ``(*batch,)`` log-likelihoods, e.g. ``(B, n)``; always finite.
        """
        return self.mimic_from_counts(self.counts(candidates, pooled=pooled), normalized)

    def observation_log_likelihood(
        self,
        candidates: Any,
        normalized: bool = False,
        *,
        pooled: bool = False,
        observation_counts: np.ndarray | None = None,
    ) -> np.ndarray:
        """Model direction: each demonstration movement scored under each hypothesis' chain.

        Args:
            candidates: Simulated movements; trials (the last batch axis) are pooled into
                one chain per hypothesis (a flat list of movements is one hypothesis).
            normalized: Divide by each observation's number of transitions.
            pooled: See :meth:`symbolize` (for the candidates).
            observation_counts: ``(n_obs, M, M)`` counts of the independent observations
                (default: one per demonstration movement, :attr:`demo_counts`).

        Returns:
            ``(*grid, n_obs)`` log-likelihoods.
        """
        counts = self.counts(candidates, pooled=pooled)
        return self.model_from_counts(counts, normalized, observation_counts)


def _embed_all(movements: Movements, lags: int, n_neighbors: int) -> list[np.ndarray]:
    out = []
    for i, s in enumerate(movements.series):
        need = lags + n_neighbors + 1
        if s.shape[0] < need:
            raise ValueError(
                f"movement {i} has {s.shape[0]} samples; embedding with {lags} lags and "
                f"{n_neighbors} neighbours needs at least {need}"
            )
        out.append(delay_embed(s, lags))
    return out


def _split(values: np.ndarray, parts: list[np.ndarray]) -> list[np.ndarray]:
    edges = np.cumsum([len(p) for p in parts])[:-1]
    return [np.asarray(v) for v in np.split(values, edges)]


def simulate_candidates(
    body: Pendulum,
    goals: Any,
    *,
    num_trials: int,
    seed: int,
    duration: float = 60.0,
    transient: float = 10.0,
    dt: float = 0.01,
    common_random_numbers: bool = True,
    backend: str = DEFAULT_BACKEND,
) -> Trajectory:
    """The imitator's mental simulations: ``num_trials`` actions for each goal.

    Args:
        body: The imitator's pendulum (scalar parameters).
        goals: ``(B,)`` goal angles.
        num_trials: Actions per goal.
        seed: Seed of the candidates (use one distinct from the demonstration's).
        duration, transient, dt: Each action is ``duration`` s, its first ``transient``
            s dropped.
        common_random_numbers: True: every goal's trial ``j`` shares initial state and
            noise (smooth in G, for inference); False: goal ``b`` uses trials
            ``b n .. (b+1) n - 1`` of the seed (independent samples, for t-tests).
        backend: Simulator backend.

    Returns:
        A Trajectory with arrays ``(B, num_trials, steps)``.
    """
    goals = torch.as_tensor(goals, dtype=torch.float64).reshape(-1)
    if common_random_numbers:
        return simulate(
            body,
            EnergyController(goals),
            duration=duration,
            dt=dt,
            num_trials=num_trials,
            seed=seed,
            backend=backend,
        ).drop(transient)
    parts = [
        simulate(
            body,
            EnergyController(float(g)),
            duration=duration,
            dt=dt,
            num_trials=num_trials,
            seed=seed,
            first_trial=b * num_trials,
            backend=backend,
        ).drop(transient)
        for b, g in enumerate(goals.tolist())
    ]
    return Trajectory(
        time=parts[0].time,
        theta=torch.stack([p.theta for p in parts]),
        omega=torch.stack([p.omega for p in parts]),
        clamped=torch.stack([p.clamped for p in parts]),
        body=body,
        controller=EnergyController(goals),
        dt=dt,
        meta={"seed": seed, "common_random_numbers": False},
    )


def single_swings(traj: Trajectory) -> list[np.ndarray]:
    """The first complete swing of every trial, as ``(T_i, 2)`` position arrays.

    Trials are taken in the order of the flattened batch (see
    :func:`goalbayes.features.one_swing` for the definition of a swing).
    """
    pos = traj.positions().numpy().reshape(-1, traj.num_steps, 2)
    theta = traj.theta.numpy().reshape(-1, traj.num_steps)
    return [pos[i, one_swing(theta[i])] for i in range(theta.shape[0])]
