"""Simulation-based-inference peers of goalbayes' goal model, behind one call.

``infer(demo, method=..., body=..., prior=..., num_simulations=..., seed=...)`` returns a
:class:`~goalbayes.inference.GoalPosterior` on the goal grid (so ``summary``,
``prob_infeasible``, ``to_inference_data`` and ``compare`` work) from one of

* ``"npe"`` -- sbi's NPE on the fixed summary of the angle series
  (:func:`~goalbayes.peers.summaries.fixed_summary`), amortised: trained once per body,
  prior, budget and seed (cached, the weights stored as raw arrays), then milliseconds per
  demonstration (:mod:`goalbayes.peers.npe`);
* ``"npe_embed"`` -- the same on the downsampled angle series through a convolutional
  embedding network;
* ``"nle"`` -- sbi's NLE on goalbayes' own statistic (the transition counts under the
  demonstration's alphabet), per demonstration (:mod:`goalbayes.peers.nle`);
* ``"abc"`` -- sbi's rejection ABC on the fixed summary, over the NPE peer's simulations
  (:mod:`goalbayes.peers.abc`).

Every peer simulates the imitator's own body (``body``; default the demonstration's),
draws its goals from the uniform prior with ``seed``, and seeds torch's generator for
sbi's training (restored afterwards): same seed, same numbers. ``sbi`` is the optional
extra ``goalbayes[peers]``.

Pure apart from the optional cache: imports only the engine.
"""

from __future__ import annotations

import dataclasses
import time
from typing import Any

import numpy as np

from goalbayes._validation import check_choice, check_int
from goalbayes.inference import GoalPosterior
from goalbayes.peers._core import (
    PeerSettings,
    check_prior,
    goal_grid,
    grid_posterior,
    seeded,
    with_settings,
)
from goalbayes.peers.summaries import angles, downsampled_series, fixed_summary, simulate_bank
from goalbayes.sim import Pendulum, Trajectory, one_trial

__all__ = ["METHODS", "AmortisedPeer", "PeerSettings", "infer", "train"]

METHODS = ("npe", "npe_embed", "nle", "abc")
AMORTISED = ("npe", "npe_embed", "abc")
_MEMO: dict[str, AmortisedPeer] = {}
_MEMO_SIZE = 16


def _sbi():
    try:
        import sbi  # noqa: F401
    except ImportError as err:  # pragma: no cover - the extra is installed in tests
        raise ImportError(
            "the peers need sbi: pip install 'goalbayes[peers]' (pinned in constraints.txt)"
        ) from err
    import sbi

    return sbi


def _box_prior(lo: float, hi: float):
    import torch
    from sbi.utils import BoxUniform

    return BoxUniform(torch.tensor([lo]), torch.tensor([hi]))


def _body_key(body: Pendulum) -> dict[str, float]:
    return {
        k: float(getattr(body, k)) for k in ("mass", "length", "gravity", "theta_min", "noise_std")
    }


def _bank_goals(lo: float, hi: float, n: int, seed: int) -> np.ndarray:
    rng = np.random.default_rng([int(seed), 24])
    return rng.uniform(lo, hi, size=n)


@dataclasses.dataclass
class AmortisedPeer:
    """A trained amortised peer (``npe``, ``npe_embed`` or ``abc``) of one body, prior,
    budget and seed; :meth:`posterior` answers a demonstration in milliseconds.

    Attributes:
        method: The peer.
        body: The simulated (imitator's) body.
        prior: ``(low, high)`` of the uniform prior of G.
        num_simulations, seed, num_steps, dt: The simulations (movements of
            ``num_steps`` samples at ``dt``).
        settings: The peer settings.
        goals: ``(N,)`` simulated goals; ``x``: ``(N, d)`` their statistic.
        estimator: The trained sbi density estimator (``None`` for ABC).
        train_cpu_seconds: CPU seconds of simulating and training (0 when loaded from
            the cache: see ``cache_hit``).
        record: Training record (epochs).
    """

    method: str
    body: Pendulum
    prior: tuple[float, float]
    num_simulations: int
    seed: int
    num_steps: int
    dt: float
    settings: PeerSettings
    goals: np.ndarray
    x: np.ndarray
    estimator: Any
    train_cpu_seconds: float
    record: dict[str, Any]
    cache_hit: bool = False

    def statistic(self, demo: Trajectory) -> np.ndarray:
        """``(d,)`` the demonstration's statistic (as the simulations')."""
        th = angles(one_trial(demo, what="demonstration"))
        if th.shape[-1] != self.num_steps:
            raise ValueError(
                f"the peer was trained on movements of {self.num_steps} samples; the "
                f"demonstration has {th.shape[-1]} (train it on the demonstration's length)"
            )
        return _statistic(self.method, th, self.dt, float(self.body.theta_min), self.settings)[0]

    def posterior(self, demo: Trajectory, grid: Any = None) -> GoalPosterior:
        """The posterior over G of one demonstration (no simulation, no training)."""
        start = time.process_time()
        with seeded(self.seed):  # sbi may draw from torch's generator: keep the caller's
            post = self._posterior(demo, grid)
        return with_settings(post, posterior_cpu_seconds=time.process_time() - start)

    def _posterior(self, demo: Trajectory, grid: Any) -> GoalPosterior:
        from goalbayes.peers import abc, npe

        x_o = self.statistic(demo)
        tm = float(self.body.theta_min)
        g = goal_grid(grid, self.prior, tm)
        if self.method == "abc":
            kept = abc.accepted_goals(self.goals, self.x, x_o, self.settings.abc_quantile)
            lp = abc.log_posterior(kept, g)
            extra = {"abc_accepted": int(len(kept))}
        else:
            lp = npe.log_posterior(self.estimator, _box_prior(*self.prior), g, x_o)
            extra = {}
        return grid_posterior(
            g, lp, log_lik=lp[:, None], method=self.method, theta_min=tm,
            settings=self._settings() | extra, observed={"summary": x_o[None]},
        )  # fmt: skip

    def _settings(self) -> dict[str, Any]:
        return {
            "num_simulations": self.num_simulations,
            "simulation_seed": self.seed,
            "train_cpu_seconds": self.train_cpu_seconds,
            "cache_hit": self.cache_hit,
            **{f"peer_{k}": v for k, v in self.settings.to_dict().items()},
            **{f"body_{k}": v for k, v in _body_key(self.body).items()},
            **self.record,
        }


def _statistic(method: str, th: np.ndarray, dt: float, tm: float, s: PeerSettings) -> np.ndarray:
    if method == "npe_embed":
        return downsampled_series(th, s.downsample)
    return fixed_summary(th, dt, tm, smooth=s.smooth)


def _check(method: str, num_simulations: int, seed: int, settings: PeerSettings | None):
    check_choice("method", method, METHODS, caller="peers.infer")
    n = check_int("num_simulations", num_simulations, min=20, caller="peers.infer")
    seed = check_int("seed", seed, min=0, caller="peers.infer")
    if settings is None:
        settings = PeerSettings()
    elif not isinstance(settings, PeerSettings):
        raise ValueError(f"settings must be a PeerSettings, got {type(settings).__name__}")
    return n, seed, settings


def _check_body(body: Any, demo: Trajectory | None) -> Pendulum:
    if body is None:
        if demo is None:
            raise ValueError("give body (the imitator's Pendulum) or a demonstration")
        body = demo.body
    if not isinstance(body, Pendulum) or body.batch_size is not None:
        raise ValueError(
            f"the peers simulate a Pendulum with scalar parameters; got {type(body).__name__}"
        )
    return body


def train(
    method: str,
    *,
    body: Pendulum,
    num_steps: int,
    dt: float,
    prior: Any = None,
    num_simulations: int = 380,
    seed: int = 0,
    settings: PeerSettings | None = None,
    cache: Any = None,
) -> AmortisedPeer:
    """Simulate and train an amortised peer (memoised in the process, and in ``cache``).

    Args:
        method: ``"npe"``, ``"npe_embed"`` or ``"abc"``.
        body: The imitator's pendulum (scalar parameters).
        num_steps, dt: Length (samples) and step of the movements (the demonstration's).
        prior: Uniform prior of G (see :func:`infer`).
        num_simulations: Simulated movements (>= 20).
        seed: Seed of the simulated goals, the motor noise and the training.
        settings: Network, training and ABC settings.
        cache: A :class:`goalbayes.workflow.cache.Cache` storing the trained weights
            (raw arrays, no pickle), or ``None``.

    Returns:
        The trained :class:`AmortisedPeer`.
    """
    n, seed, settings = _check(method, num_simulations, seed, settings)
    if method not in AMORTISED:
        raise ValueError(f"method {method!r} is not amortised; use peers.infer")
    body = _check_body(body, None)
    num_steps = check_int("num_steps", num_steps, min=40, caller="peers.train")
    lo, hi = check_prior(prior)
    sbi = _sbi()
    import torch

    fields = {
        "method": method, "body": _body_key(body), "prior": [lo, hi], "num_simulations": n,
        "seed": seed, "num_steps": num_steps, "dt": float(dt), "settings": settings.to_dict(),
        "sbi": sbi.__version__, "torch": torch.__version__, "code": _code_digest(),
    }  # fmt: skip
    from goalbayes.workflow.config import config_hash

    key = config_hash(fields)
    if key not in _MEMO:
        with seeded(seed):
            peer = _train(
                method, body, (lo, hi), n, seed, num_steps, float(dt), settings, cache, fields
            )
        if len(_MEMO) >= _MEMO_SIZE:
            _MEMO.pop(next(iter(_MEMO)))
        _MEMO[key] = peer
    return _MEMO[key]


def _train(
    method: str, body: Pendulum, prior: tuple[float, float], n: int, seed: int, num_steps: int,
    dt: float, settings: PeerSettings, cache: Any, fields: dict[str, Any],
) -> AmortisedPeer:  # fmt: skip
    lo, hi = prior
    start = time.process_time()
    goals = _bank_goals(lo, hi, n, seed)
    bank = simulate_bank(
        body, goals, num_steps=num_steps, dt=dt, transient=settings.transient,
        seed=seed, backend=settings.backend,
    )  # fmt: skip
    x = _statistic(method, angles(bank, num_steps), dt, float(body.theta_min), settings)
    est, record, hit = None, {}, False
    if method != "abc":
        from goalbayes.peers import npe

        embed = method == "npe_embed"

        def compute() -> dict[str, Any]:
            _, stored = npe.train(
                goals, x, _box_prior(lo, hi), embed=embed, settings=settings, seed=seed
            )
            return stored

        if cache is None:
            stored = compute()
        else:
            stored, hit = cache.lookup("peers", fields, compute)
            cache.record("peers", hit)
        est = npe.build_estimator(
            goals, x, stored["state"], embed=embed, settings=settings, seed=seed
        )
        record = {"epochs": int(stored["epochs"])}
    return AmortisedPeer(
        method, body, (lo, hi), n, seed, num_steps, float(dt), settings, goals, x, est,
        time.process_time() - start, record, hit,
    )  # fmt: skip


def _code_digest() -> str:
    import goalbayes.peers
    import goalbayes.sim
    from goalbayes.workflow.cache import source_digest

    return source_digest(goalbayes.peers, goalbayes.sim)


def infer(
    demonstration: Trajectory,
    method: str = "npe",
    *,
    body: Pendulum | None = None,
    prior: Any = None,
    grid: Any = None,
    num_simulations: int = 380,
    seed: int = 0,
    settings: PeerSettings | None = None,
    cache: Any = None,
    trial: int | None = None,
    symbols: Any = None,
) -> GoalPosterior:
    """Posterior over the goal G of a demonstration from a simulation-based-inference peer.

    Args:
        demonstration: One observed movement (a one-trial Trajectory, transient dropped).
        method: ``"npe"``, ``"npe_embed"``, ``"nle"`` or ``"abc"`` (module docstring).
        body: The imitator's pendulum, which every simulation uses; ``None``: the
            demonstration's own.
        prior: Uniform prior of G: ``None`` (Uniform(0, 0.9)), ``(low, high)`` or a
            ``torch.distributions.Uniform``.
        grid: Goals of the returned posterior; default the 0.05-rad grid over the prior
            with the barrier added.
        num_simulations: The simulation budget (>= 20): movements simulated for training
            (NPE, NLE) or as ABC's reference table.
        seed: Seed of the simulations and of the training.
        settings: :class:`PeerSettings` (networks, training, ABC tolerance).
        cache: Optional :class:`goalbayes.workflow.cache.Cache` for the amortised peers'
            trained weights.
        trial: Which trial of a multi-trial demonstration to use.
        symbols: NLE: the :class:`~goalbayes.symbols.MethodConfig` of the demonstration's
            alphabet (``None``: the shared :data:`goalbayes.symbols.DEFAULT`).

    Returns:
        A grid :class:`~goalbayes.inference.GoalPosterior` over G; ``prob_infeasible()``
        is P(G < theta_min) of the imitator's body; ``settings`` record the budget, the
        training and ``posterior_cpu_seconds`` (per demonstration, training excluded for
        the amortised peers, included for NLE).

    Raises:
        ValueError: for an unknown method, a non-uniform prior, a bad budget, grid, body or
            settings, or a multi-trial demonstration.
    """
    n, seed, settings = _check(method, num_simulations, seed, settings)
    demo = one_trial(demonstration, trial, what="demonstration")
    body = _check_body(body, demo)
    lo, hi = check_prior(prior)
    goal_grid(grid, (lo, hi), float(body.theta_min))  # validate before any work
    if method in AMORTISED:
        peer = train(
            method, body=body, num_steps=demo.num_steps, dt=demo.dt, prior=(lo, hi),
            num_simulations=n, seed=seed, settings=settings, cache=cache,
        )  # fmt: skip
        return peer.posterior(demo, grid)
    with seeded(seed):
        return _nle(demo, body, (lo, hi), grid, n, seed, settings, symbols)


def _nle(
    demo: Trajectory, body: Pendulum, prior: tuple[float, float], grid: Any, n: int, seed: int,
    settings: PeerSettings, symbols: Any,
) -> GoalPosterior:  # fmt: skip
    from goalbayes.peers import nle
    from goalbayes.symbols.likelihood import DoFLikelihood
    from goalbayes.symbols.method import DEFAULT, MethodConfig

    _sbi()
    start = time.process_time()
    tm = float(body.theta_min)
    g = goal_grid(grid, prior, tm)
    symbols = DEFAULT if symbols is None else symbols
    if not isinstance(symbols, MethodConfig):
        raise ValueError(f"symbols must be a goalbayes.symbols.MethodConfig, got {symbols!r}")
    lik = DoFLikelihood.fit(demo, method=symbols, random_state=0)
    goals = _bank_goals(*prior, n, seed)
    bank = simulate_bank(
        body, goals, num_steps=demo.num_steps, dt=demo.dt, transient=settings.transient,
        seed=seed, backend=settings.backend,
    )  # fmt: skip
    m = lik.n_symbols
    counts = lik.counts(bank).reshape(n, m, m)
    demo_counts = lik.counts(demo).reshape(m, m)
    ll, record = nle.train_and_score(
        goals, counts, demo_counts, g, _box_prior(*prior), settings=settings, seed=seed
    )
    post = grid_posterior(
        g, ll, log_lik=ll[:, None], method="nle", theta_min=tm,
        settings={"num_simulations": n, "simulation_seed": seed, **record}
        | {f"peer_{k}": v for k, v in settings.to_dict().items()}
        | {f"body_{k}": v for k, v in _body_key(body).items()},
        observed={"summary": demo_counts[None]},
    )  # fmt: skip
    return with_settings(post, posterior_cpu_seconds=time.process_time() - start)
