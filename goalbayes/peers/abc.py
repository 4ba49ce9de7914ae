"""The ABC peer: sbi's rejection ABC (``MCABC``) on the fixed summary, the classical
baseline.

The simulations are the same bank the NPE peer trains on (a reference table: sbi's
``MCABC`` receives the bank's goals as its prior draws and the bank's summaries as its
simulator output, in one batch), so ABC is amortised over demonstrations like NPE. The
summaries are scaled by the bank's standard deviations (the l2 distance would otherwise
be the largest summary's); the accepted goals (``abc_quantile`` of the bank) are smoothed
onto the goal grid with a Gaussian kernel (Scott's bandwidth, at least 0.01 rad).

Pure: no I/O.
"""

from __future__ import annotations

import numpy as np
import torch

__all__ = ["accepted_goals", "log_posterior"]


class _BankPrior(torch.distributions.Distribution):
    """Hands MCABC the bank's goals as its "prior draws" (in order)."""

    arg_constraints: dict = {}

    def __init__(self, theta: torch.Tensor) -> None:
        super().__init__(batch_shape=torch.Size(), event_shape=theta.shape[1:], validate_args=False)
        self.theta = theta

    def sample(self, sample_shape=()) -> torch.Tensor:
        n = int(torch.Size(sample_shape).numel())
        if n != len(self.theta):
            raise ValueError(f"rejection ABC asked for {n} draws; the bank holds {len(self.theta)}")
        return self.theta.clone()


def accepted_goals(
    goals: np.ndarray, x: np.ndarray, x_o: np.ndarray, quantile: float
) -> np.ndarray:
    """The bank's goals whose scaled summaries are nearest the demonstration's."""
    from sbi.inference import MCABC

    scale = x.std(0)
    scale = np.where(scale > 1e-12, scale, 1.0)
    bank_theta = torch.as_tensor(goals, dtype=torch.float32).reshape(-1, 1)
    bank_x = torch.as_tensor(x / scale, dtype=torch.float32)

    def simulator(theta: torch.Tensor) -> torch.Tensor:
        if theta.shape != bank_theta.shape or not torch.equal(theta, bank_theta):
            raise ValueError("internal: MCABC simulated goals outside the bank")
        return bank_x

    abc = MCABC(
        simulator=simulator,
        prior=_BankPrior(bank_theta),
        distance="l2",
        simulation_batch_size=len(goals),
        show_progress_bars=False,
    )
    abc.logger.disabled = True
    kept = abc(
        torch.as_tensor(x_o / scale, dtype=torch.float32).reshape(1, -1),
        num_simulations=len(goals),
        quantile=quantile,
    )
    return kept.numpy().astype(np.float64).reshape(-1)


def log_posterior(kept: np.ndarray, grid: np.ndarray) -> np.ndarray:
    """``(S,)`` log of the accepted goals' Gaussian-kernel density on the grid."""
    n = len(kept)
    sd = float(kept.std()) if n > 1 else 0.0
    h = max(1.06 * sd * n ** (-0.2), 0.01)
    z = (grid[:, None] - kept[None, :]) / h
    dens = np.exp(-0.5 * z**2).sum(1)
    with np.errstate(divide="ignore"):
        return np.log(dens)
