"""Shared pieces of the peers: settings, the prior, seeding, the grid posterior, weights.

Pure: no I/O; imports only the engine (sbi and torch are imported by the callers).
"""

from __future__ import annotations

import contextlib
import dataclasses
import math
from collections.abc import Iterator, Mapping
from typing import Any

import numpy as np
import torch

from goalbayes.inference import EngineResult, GoalPosterior

__all__ = ["PeerSettings", "check_prior", "goal_grid", "grid_posterior", "seeded", "with_settings"]


@dataclasses.dataclass(frozen=True)
class PeerSettings:
    """Settings of the peers (network sizes, training, ABC tolerance).

    Chosen on tuning seeds 5000-5999 (docs/seeds.md), see notes/peers_report.md.

    Attributes:
        transient: Seconds dropped at the start of every simulation (as the
            demonstration's).
        smooth: Block size (samples) of the fixed summary's block mean.
        downsample: Block size (samples) of the embedding network's input series.
        hidden_features: Hidden units of the density estimators.
        num_components: Mixture components of the NPE mixture density network.
        num_transforms: Flow transforms of the NLE density estimator.
        embedding_dim: Output features of the embedding network.
        max_num_epochs: Most training epochs (sbi stops earlier on the validation loss).
        stop_after_epochs: Epochs without validation improvement before stopping.
        training_batch_size: Training batch size.
        abc_quantile: Fraction of the simulations that rejection ABC accepts.
        nle_components: Principal components of the NLE statistic (the log transition
            frequencies under the demonstration's alphabet).
        backend: Simulator backend.
    """

    transient: float = 10.0
    smooth: int = 5
    downsample: int = 10
    hidden_features: int = 50
    num_components: int = 5
    num_transforms: int = 3
    embedding_dim: int = 8
    max_num_epochs: int = 300
    stop_after_epochs: int = 20
    training_batch_size: int = 64
    abc_quantile: float = 0.1
    nle_components: int = 4
    backend: str = "numba"

    def __post_init__(self) -> None:
        ints = (
            "smooth", "downsample", "hidden_features", "num_components", "num_transforms",
            "embedding_dim", "max_num_epochs", "stop_after_epochs", "training_batch_size",
            "nle_components",
        )  # fmt: skip
        for name in ints:
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int) or v < 1:
                raise ValueError(f"PeerSettings.{name} must be an int >= 1, got {v!r}")
        if not 0 < self.abc_quantile < 1:
            raise ValueError(
                f"PeerSettings.abc_quantile must be in (0, 1), got {self.abc_quantile}"
            )
        if not self.transient >= 0:
            raise ValueError(f"PeerSettings.transient must be >= 0, got {self.transient}")

    def to_dict(self) -> dict[str, Any]:
        return dataclasses.asdict(self)


def check_prior(prior: Any) -> tuple[float, float]:
    """``(low, high)`` of the uniform prior of G: ``None`` (0, 0.9), a pair, or a
    ``torch.distributions.Uniform``; anything else is a ValueError."""
    if prior is None or (isinstance(prior, str) and prior == "uniform"):
        return 0.0, 0.9
    if isinstance(prior, torch.distributions.Uniform):
        lo, hi = float(prior.low.reshape(-1)[0]), float(prior.high.reshape(-1)[0])
    elif isinstance(prior, (tuple, list)) and len(prior) == 2:
        lo, hi = (float(v) for v in prior)
    else:
        raise ValueError(
            f"the peers take a uniform prior of G: None, (low, high) or "
            f"torch.distributions.Uniform; got {type(prior).__name__}"
        )
    if not (0 <= lo < hi < math.pi):
        raise ValueError(f"the prior of G needs 0 <= low < high < pi, got ({lo}, {hi})")
    return lo, hi


def goal_grid(grid: Any, prior: tuple[float, float], theta_min: float) -> np.ndarray:
    """The grid the peers' posteriors live on: ``grid``, or the paper's 0.05-rad grid over
    the prior's support with the barrier added."""
    if grid is None:
        lo, hi = prior
        n = int(round((hi - lo) / 0.05)) + 1
        g = np.round(lo + 0.05 * np.arange(n), 10)
        g = g[g <= hi + 1e-9]
        if g[0] < theta_min < g[-1] and not np.isclose(g, theta_min, atol=1e-9).any():
            g = np.sort(np.append(g, theta_min))
        return g
    g = np.asarray(grid, dtype=np.float64).reshape(-1)
    if g.size < 2 or not np.isfinite(g).all() or np.any(np.diff(g) <= 0):
        raise ValueError("grid must hold >= 2 finite, strictly increasing goals")
    if g[0] < prior[0] - 1e-9 or g[-1] > prior[1] + 1e-9:
        raise ValueError(f"grid {g[0]}..{g[-1]} leaves the prior's support {prior}")
    return g


@contextlib.contextmanager
def seeded(seed: int) -> Iterator[None]:
    """Run a block with torch's global generator seeded (sbi draws from it) and one
    intra-op thread, restoring both afterwards so the caller's state is untouched.

    One thread makes the networks' sums run in one order: with torch's default thread
    count (the cores here, one in a process-pool worker) NPE's posterior moved in its 7th
    significant digit between ``goalbayes reproduce --executor serial`` and the pool. The
    networks are small, so the cost is slight.
    """
    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    try:
        with torch.random.fork_rng(devices=[]):
            torch.manual_seed(int(seed))
            yield
    finally:
        torch.set_num_threads(threads)


def grid_posterior(
    grid: np.ndarray,
    log_post: np.ndarray,
    *,
    log_lik: np.ndarray,
    method: str,
    theta_min: float,
    settings: Mapping[str, Any],
    observed: Mapping[str, np.ndarray],
) -> GoalPosterior:
    """A peer's posterior as a :class:`GoalPosterior` on the grid (uniform prior atoms).

    Args:
        grid: ``(S,)`` goals.
        log_post: ``(S,)`` unnormalised log posterior at the grid points.
        log_lik: ``(S, n_obs)`` log-likelihood (or its learned surrogate) per observation.
        method: The peer's name (``settings["model"]``).
        theta_min: The imitator's barrier: ``prob_infeasible()`` is ``P(G < theta_min)``.
        settings: Recorded in ``settings`` (arviz attrs).
        observed: The observed statistic (arviz observed_data).
    """
    lp = np.asarray(log_post, dtype=np.float64)
    if not np.isfinite(lp).any():
        raise ValueError(f"the {method} posterior is zero on every grid point")
    lp = np.where(np.isfinite(lp), lp, -np.inf)
    result = EngineResult(
        values={"G": grid},
        weights=np.exp(lp - lp.max()),
        log_lik=np.where(np.isfinite(log_lik), log_lik, -1e300),
        site_log_lik={},
        prior_values={"G": grid},
        prior_weights=np.ones(len(grid)),
        engine="grid",
        target="G",
    )
    return GoalPosterior.from_engine(
        result,
        observed={k: np.asarray(v) for k, v in observed.items()},
        infeasible=lambda v: np.asarray(v["G"]) < theta_min - 1e-9,
        settings={"model": method, "observation_site": "summary", **settings},
        constant_data={"grid_G": np.asarray(grid)},
    )


def with_settings(post: GoalPosterior, **settings: Any) -> GoalPosterior:
    """The posterior with ``settings`` added (a new frozen posterior)."""
    return dataclasses.replace(post, settings={**post.settings, **settings})


class NullTracker:
    """An sbi training tracker that records nothing (sbi's default writes TensorBoard logs
    into ``./sbi-logs`` of the working directory: a peer writes no file)."""

    log_dir = None

    def log_metric(self, name: str, value: float, step: int | None = None) -> None:
        pass

    def log_metrics(self, metrics: Mapping[str, float], step: int | None = None) -> None:
        pass

    def log_params(self, params: Mapping[str, Any]) -> None:
        pass

    def add_figure(self, name: str, figure: Any, step: int | None = None) -> None:
        pass

    def flush(self) -> None:
        pass


def train_estimator(inference: Any, theta: torch.Tensor, x: torch.Tensor, settings: Any) -> Any:
    """Train an sbi estimator (NPE or NLE) on ``(theta, x)`` with the peer settings' batch
    size and epochs; returns the density estimator in eval mode."""
    inference.append_simulations(theta, x)
    est = inference.train(
        training_batch_size=settings.training_batch_size,
        max_num_epochs=settings.max_num_epochs,
        stop_after_epochs=settings.stop_after_epochs,
        show_train_summary=False,
    )
    est.eval()
    return est


def state_arrays(module: torch.nn.Module) -> dict[str, np.ndarray]:
    """A module's state as plain arrays (stored by the pickle-free cache)."""
    return {k: v.detach().cpu().numpy().copy() for k, v in module.state_dict().items()}


def load_arrays(module: torch.nn.Module, arrays: Mapping[str, np.ndarray]) -> None:
    """Load :func:`state_arrays` back (strict: every tensor must be there)."""
    module.load_state_dict({k: torch.as_tensor(np.asarray(v)) for k, v in arrays.items()})
