"""Priors of the goal models: the bounded Beta, prior checks, grid masses (docs/science.md §4.3).

Every documented prior works with every engine:

* ``None`` or ``"uniform"`` -- uniform over the axis' range (every grid point, the upper
  end included, gets the same mass on the grid engine);
* a bounded continuous distribution whose support lies inside the range the likelihood
  table covers, e.g. ``Uniform(a, b)`` or :class:`ScaledBeta`;
* ``Categorical(probs)`` with one probability per grid point (grid engine only).

Pure: no I/O.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pyro.distributions as dist
import torch
from pyro.distributions import constraints

__all__ = ["PRIOR_NAMES", "ScaledBeta", "check_prior", "grid_prior_probs", "resolve_prior"]

DTYPE = torch.float64
PRIOR_NAMES = ("uniform",)


class ScaledBeta(dist.TransformedDistribution):
    """``low + (high - low) * Beta(a, b)`` with its support declared as ``[low, high]``.

    (A plain affine-transformed Beta reports the real line as its support, which the prior
    check would reject.) Supports ``expand`` so that the sampling engines can use it.

    Args:
        concentration1, concentration0: The Beta's ``a`` and ``b`` (> 0).
        low, high: The interval, ``low < high``.
    """

    arg_constraints: dict = {}

    def __init__(
        self,
        concentration1: float | torch.Tensor,
        concentration0: float | torch.Tensor,
        low: float,
        high: float,
        validate_args: bool | None = None,
    ):
        self.low, self.high = float(low), float(high)
        if not self.low < self.high:
            raise ValueError(f"ScaledBeta needs low < high, got [{low}, {high}]")
        base = dist.Beta(
            torch.as_tensor(concentration1, dtype=DTYPE),
            torch.as_tensor(concentration0, dtype=DTYPE),
        )
        super().__init__(
            base,
            [dist.transforms.AffineTransform(self.low, self.high - self.low)],
            validate_args=validate_args,
        )

    @constraints.dependent_property
    def support(self):  # noqa: D102
        return constraints.interval(self.low, self.high)

    def expand(self, batch_shape, _instance=None):  # noqa: D102
        new = self._get_checked_instance(ScaledBeta, _instance)
        new.low, new.high = self.low, self.high
        return super().expand(batch_shape, _instance=new)


def resolve_prior(prior: Any, name: str, grid: np.ndarray) -> dist.Distribution:
    """The distribution a user's prior argument stands for (``None``/"uniform" -> uniform).

    Raises:
        ValueError: for an unknown prior name.
    """
    if prior is None or (isinstance(prior, str) and prior.lower() == "uniform"):
        if len(grid) == 1:
            return dist.Categorical(torch.ones(1, dtype=DTYPE))
        return dist.Uniform(torch.tensor(grid[0], dtype=DTYPE), torch.tensor(grid[-1], dtype=DTYPE))
    if isinstance(prior, str):
        raise ValueError(
            f"unknown prior {prior!r} for {name}; use one of {', '.join(PRIOR_NAMES)} or a "
            f"distribution (e.g. ScaledBeta, Uniform, Categorical on the grid)"
        )
    return prior


def check_prior(prior: Any, name: str, grid: np.ndarray) -> dist.Distribution:
    """Validate a user's prior for axis ``name`` against its grid.

    Accepted: ``None``/``"uniform"``; a continuous distribution whose support is an interval
    inside ``[grid[0], grid[-1]]`` (the range the likelihood table covers); or a Categorical
    with one probability per grid point (a prior on the grid).

    Returns:
        The (resolved) distribution.

    Raises:
        ValueError: naming the axis, when the prior is not a distribution, is not scalar,
            its support does not fit the parameter's range, or a grid point lies outside it.
    """
    prior = resolve_prior(prior, name, grid)
    if not isinstance(prior, torch.distributions.Distribution):
        raise ValueError(
            f"prior of {name} must be a torch/Pyro distribution, got {type(prior).__name__}"
        )
    if prior.batch_shape != torch.Size() or prior.event_shape != torch.Size():
        raise ValueError(f"prior of {name} must be scalar, got batch {tuple(prior.batch_shape)}")
    lo, hi = float(grid[0]), float(grid[-1])
    if isinstance(prior, torch.distributions.Categorical):
        if prior.probs.shape[-1] != len(grid):
            raise ValueError(
                f"a Categorical prior of {name} must have one probability per grid point "
                f"({len(grid)}), got {prior.probs.shape[-1]}"
            )
        return prior
    lower, upper = support_bounds(prior)
    if prior.has_enumerate_support or lower is None or upper is None:
        raise ValueError(
            f"prior of {name} has support {prior.support}, which does not fit the parameter's "
            f"range [{lo:g}, {hi:g}]; use a bounded continuous prior (e.g. Uniform, ScaledBeta) "
            f"or a Categorical on the grid"
        )
    if lower < lo - 1e-9 or upper > hi + 1e-9:
        raise ValueError(
            f"prior of {name} has support [{lower:g}, {upper:g}], outside the parameter's range "
            f"[{lo:g}, {hi:g}] covered by the likelihood"
        )
    return prior


def support_bounds(prior: dist.Distribution) -> tuple[float | None, float | None]:
    """``(lower, upper)`` of an interval support (``None`` where unbounded or unknown)."""
    support = prior.support
    base = getattr(support, "base_constraint", support)
    lower = getattr(base, "lower_bound", None)
    upper = getattr(base, "upper_bound", None)
    return (
        None if lower is None else float(lower),
        None if upper is None else float(upper),
    )


def grid_prior_probs(prior: dist.Distribution, name: str, grid: np.ndarray) -> torch.Tensor:
    """Prior probabilities of the grid points: the density at each point, normalised.

    The support is taken as closed: a grid point on an end of the interval gets the
    density's one-sided limit there (``Uniform(0, 0.9).log_prob(0.9)`` is ``-inf`` in torch,
    yet the uniform prior gives G = 0.9 the same mass as every other grid point).

    Returns:
        ``(n,)`` probabilities summing to one.

    Raises:
        ValueError: if a grid point lies outside the prior's support or all have zero mass.
    """
    if isinstance(prior, torch.distributions.Categorical):
        return prior.probs.to(DTYPE) / prior.probs.sum()
    g = torch.as_tensor(grid, dtype=DTYPE)
    lower, upper = support_bounds(prior)
    lo = -np.inf if lower is None else lower
    hi = np.inf if upper is None else upper
    outside = (g < lo - 1e-9) | (g > hi + 1e-9)
    if bool(outside.any()):
        bad = grid[outside.numpy()]
        raise ValueError(f"grid points of {name} outside the prior's support: {bad.tolist()}")
    if np.isfinite(lo) and np.isfinite(hi):
        eps = 1e-6 * (hi - lo)  # above float32 resolution (Uniform(0.0, 0.9) is float32)
        g = g.clamp(lo + eps, hi - eps)
    logp = prior.log_prob(g).to(DTYPE)
    if not torch.isfinite(logp).any():
        raise ValueError(f"the prior of {name} gives zero mass to every grid point")
    return torch.softmax(logp, 0)
