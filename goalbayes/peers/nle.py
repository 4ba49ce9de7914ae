"""The NLE peer (sbi ``NLE``): goalbayes' statistic, a learned likelihood.

Everything but the likelihood is goalbayes' own: the alphabet is the Weibull-gamma mixture
fitted on the demonstration (:class:`goalbayes.symbols.likelihood.DoFLikelihood`, the
shared method :data:`goalbayes.symbols.DEFAULT`), the simulations are the imitator's
movements, and the statistic is the movement's transition counts under that alphabet
(their sufficient statistic for a first-order chain). Where goalbayes writes the
likelihood by hand (a shared-chain Dirichlet-multinomial over swings), NLE learns the
density of the statistic given G from the simulations: the log transition frequencies
(counts + 1/2, normalised), reduced to their leading ``nle_components`` principal
components over the simulations (a flow on the M^2 cells would need far more than a few
hundred simulations). The posterior is that learned likelihood times the prior on the
goal grid. Not amortised: the alphabet, hence the statistic, is the demonstration's.

Pure: no I/O.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import torch

from goalbayes.peers._core import NullTracker, PeerSettings, seeded, train_estimator

__all__ = ["log_frequencies", "principal_axes", "train_and_score"]


def log_frequencies(counts: np.ndarray) -> np.ndarray:
    """``(N, M, M) -> (N, M^2)`` log of the smoothed transition frequencies."""
    c = np.asarray(counts, dtype=np.float64).reshape(len(counts), -1) + 0.5
    return np.log(c / c.sum(-1, keepdims=True))


def principal_axes(stats: np.ndarray, k: int) -> tuple[np.ndarray, np.ndarray]:
    """``(mean (D,), axes (D, k))`` of the leading principal components (SVD, signs fixed
    so the largest loading of each axis is positive: deterministic)."""
    mean = stats.mean(0)
    _, _, vt = np.linalg.svd(stats - mean, full_matrices=False)
    axes = vt[: min(k, vt.shape[0])].T
    signs = np.sign(axes[np.abs(axes).argmax(0), np.arange(axes.shape[1])])
    return mean, axes * np.where(signs == 0, 1.0, signs)


def train_and_score(
    goals: np.ndarray,
    counts: np.ndarray,
    demo_counts: np.ndarray,
    grid: np.ndarray,
    prior: Any,
    *,
    settings: PeerSettings,
    seed: int,
) -> tuple[np.ndarray, dict[str, Any]]:
    """Train NLE on the simulations' statistic and score the demonstration's on the grid.

    Args:
        goals: ``(N,)`` simulated goals (drawn from the prior).
        counts: ``(N, M, M)`` their transition counts under the demonstration's alphabet.
        demo_counts: ``(M, M)`` the demonstration's.
        grid: ``(S,)`` goals to score.
        prior: sbi's BoxUniform prior of G.
        settings: Network and training settings.
        seed: Seed of the training (torch's generator).

    Returns:
        ``(S,)`` learned log-likelihood of the demonstration's statistic, and a record
        (epochs trained, statistic dimension).
    """
    from sbi.inference import NLE
    from sbi.neural_nets import likelihood_nn

    stats = log_frequencies(counts)
    mean, axes = principal_axes(stats, settings.nle_components)
    x = (stats - mean) @ axes
    x_o = (log_frequencies(demo_counts[None]) - mean) @ axes
    theta = torch.as_tensor(goals, dtype=torch.float32).reshape(-1, 1)
    xt = torch.as_tensor(x, dtype=torch.float32)
    with seeded(seed):
        builder = likelihood_nn(
            "maf",
            hidden_features=settings.hidden_features,
            num_transforms=settings.num_transforms,
        )
        inference = NLE(
            prior=prior, density_estimator=builder, show_progress_bars=False,
            tracker=NullTracker(),
        )  # fmt: skip
        est = train_estimator(inference, theta, xt, settings)
    g = torch.as_tensor(grid, dtype=torch.float32).reshape(-1, 1)
    xo = torch.as_tensor(x_o, dtype=torch.float32).reshape(1, 1, -1).expand(1, len(grid), -1)
    with torch.no_grad():
        ll = est.log_prob(xo, condition=g).reshape(-1).numpy().astype(np.float64)
    epochs = int(inference.summary.get("epochs_trained", [0])[-1])
    return ll, {
        "epochs": epochs,
        "statistic_dim": int(x.shape[1]),
        "n_symbols": int(counts.shape[-1]),
    }
