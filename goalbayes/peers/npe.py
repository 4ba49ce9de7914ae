"""The NPE peers (sbi ``NPE``): an amortised posterior over G from the fixed summary
(``"npe"``) or from the downsampled angle series through a small convolutional embedding
network (``"npe_embed"``).

The density estimator is sbi's mixture density network (the goal is one-dimensional, where
a flow adds nothing). Trained once per body, prior, budget and seed; a demonstration's
posterior is the estimator's density evaluated on the goal grid (normalised there: no
leakage correction is needed, the grid lies inside the prior's support).

Pure: no I/O (the caller's cache stores the weights as raw arrays).
"""

from __future__ import annotations

from typing import Any

import numpy as np
import torch

from goalbayes.peers._core import (
    NullTracker,
    PeerSettings,
    load_arrays,
    seeded,
    state_arrays,
    train_estimator,
)

__all__ = ["build_estimator", "log_posterior", "train"]


def _builder(embed: bool, x_dim: int, settings: PeerSettings):
    from sbi.neural_nets import posterior_nn

    if embed:
        from sbi.neural_nets.embedding_nets import CNNEmbedding

        net: torch.nn.Module = CNNEmbedding(
            input_shape=(x_dim,),
            in_channels=1,
            out_channels_per_layer=[8, 8],
            num_conv_layers=2,
            num_linear_layers=1,
            num_linear_units=32,
            output_dim=settings.embedding_dim,
            kernel_size=5,
            pool_kernel_size=4,
        )
    else:
        net = torch.nn.Identity()
    return posterior_nn(
        "mdn",
        hidden_features=settings.hidden_features,
        num_components=settings.num_components,
        embedding_net=net,
    )


def _tensors(goals: np.ndarray, x: np.ndarray) -> tuple[torch.Tensor, torch.Tensor]:
    return (
        torch.as_tensor(goals, dtype=torch.float32).reshape(-1, 1),
        torch.as_tensor(x, dtype=torch.float32),
    )


def train(
    goals: np.ndarray, x: np.ndarray, prior: Any, *, embed: bool, settings: PeerSettings, seed: int
) -> tuple[torch.nn.Module, dict[str, Any]]:
    """Train the posterior estimator on ``(goals (N,), x (N, d))``; returns it and its
    state as arrays plus the epochs trained."""
    from sbi.inference import NPE

    theta, xt = _tensors(goals, x)
    with seeded(seed):
        inference = NPE(
            prior=prior,
            density_estimator=_builder(embed, xt.shape[-1], settings),
            show_progress_bars=False,
            tracker=NullTracker(),
        )
        est = train_estimator(inference, theta, xt, settings)
    epochs = int(inference.summary.get("epochs_trained", [0])[-1])
    return est, {"state": state_arrays(est), "epochs": epochs}


def build_estimator(
    goals: np.ndarray, x: np.ndarray, state: dict[str, np.ndarray], *, embed: bool,
    settings: PeerSettings, seed: int,
) -> torch.nn.Module:  # fmt: skip
    """The trained estimator rebuilt from its stored arrays (same architecture)."""
    theta, xt = _tensors(goals, x)
    with seeded(seed):
        est = _builder(embed, xt.shape[-1], settings)(theta, xt)
    load_arrays(est, state)
    est.eval()
    return est


def log_posterior(
    est: torch.nn.Module, prior: Any, grid: np.ndarray, x_o: np.ndarray
) -> np.ndarray:
    """``(S,)`` log q(G | x_o) on the grid (unnormalised over the grid)."""
    from sbi.inference import DirectPosterior

    lo = float(prior.base_dist.low.reshape(-1)[0])
    hi = float(prior.base_dist.high.reshape(-1)[0])
    eps = 1e-6 * (hi - lo)
    g = torch.as_tensor(np.clip(grid, lo + eps, hi - eps), dtype=torch.float32).reshape(-1, 1)
    post = DirectPosterior(posterior_estimator=est, prior=prior)
    with torch.no_grad():
        lp = post.log_prob(
            g, x=torch.as_tensor(x_o, dtype=torch.float32).reshape(1, -1), norm_posterior=False
        )
    return lp.numpy().astype(np.float64).reshape(-1)
