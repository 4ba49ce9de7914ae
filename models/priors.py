"""Priors of the goal models: the bounded Beta, prior checks, grid masses (docs/science.md §4.3).

Every documented prior works with every engine:

* ``None`` or ``"uniform"`` -- uniform over the axis' range (every grid point, the upper
  end included, gets the same mass on the grid engine);
* a bounded continuous ``torch.distributions`` or ``pyro.distributions`` distribution whose
  support lies inside the range the likelihood table covers, e.g. a plain
  ``torch.distributions.Uniform(0.0, 0.9)``, ``pyro.distributions.Uniform(a, b)`` or
  :class:`ScaledBeta` (a torch distribution is given Pyro's sampling interface by
  :func:`as_pyro`; its float32 bounds are compared with a float32 tolerance; grid points
  outside its support get zero prior mass on the grid engine);
* ``Categorical(probs)`` with one probability per grid point (grid engine only);
* a text (:func:`parse_prior`, the command line's ``--prior``): ``uniform``,
  ``uniform:A,B`` or ``beta:A,B`` (Beta(A, B) scaled to the goal range).

Pure: no I/O.
"""

from __future__ import annotations

import copy
from typing import Any

import numpy as np
import pyro.distributions as dist
import torch
from pyro.distributions import constraints
from pyro.distributions.torch_distribution import TorchDistributionMixin

__all__ = [
    "PRIOR_NAMES",
    "PRIOR_SYNTAX",
    "ScaledBeta",
    "as_pyro",
    "check_prior",
    "grid_prior_probs",
    "parse_prior",
    "resolve_prior",
]

DTYPE = torch.float64
PRIOR_NAMES = ("uniform",)
#: The text forms of a prior (:func:`parse_prior`), as the command line documents them.
PRIOR_SYNTAX = "uniform | uniform:A,B | beta:A,B"


def _tolerance(lo: float, hi: float) -> float:
    """Slack of a support comparison: float32 bounds (``Uniform(0., 0.9)`` stores 0.9 as
    0.89999998) must not push an end grid point outside."""
    return 1e-6 * max(1.0, abs(hi - lo))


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


def as_pyro(prior: Any) -> Any:
    """A ``torch.distributions`` distribution with Pyro's interface (callable, ``expand``).

    ``pyro.sample`` calls its distribution, which a plain torch distribution is not; the
    same object with Pyro's mixin (the same parameters, nothing copied but the reference)
    is. Pyro distributions and anything else are returned unchanged.
    """
    if not isinstance(prior, torch.distributions.Distribution) or isinstance(
        prior, TorchDistributionMixin
    ):
        return prior
    kind = type(prior)
    if kind not in _WRAPPED:  # Pyro's own classes of the same names keep other state
        _WRAPPED[kind] = type(kind.__name__, (kind, TorchDistributionMixin), {})
    out = copy.copy(prior)
    out.__class__ = _WRAPPED[kind]
    return out


_WRAPPED: dict[type, type] = {}


def parse_prior(text: str, goal_range: tuple[float, float]) -> dist.Distribution | None:
    """The prior a text names (:data:`PRIOR_SYNTAX`), over the goal range ``(lo, hi)``.

    * ``uniform``: uniform over the range (``None``: the default);
    * ``uniform:A,B``: ``Uniform(A, B)``, inside the range;
    * ``beta:A,B``: ``Beta(A, B)`` scaled to the range (``beta:1,3`` favours small goals).

    Raises:
        ValueError: one line naming the syntax, for anything else.
    """
    head, _, rest = str(text).strip().lower().partition(":")
    lo, hi = map(float, goal_range)
    if head == "uniform" and not rest:
        return None
    try:
        args = [float(x) for x in rest.split(",")] if rest else []
    except ValueError:
        args = []
    if head in ("uniform", "beta") and len(args) == 2 and all(np.isfinite(args)):
        a, b = args
        if head == "beta" and a > 0 and b > 0:
            return ScaledBeta(a, b, lo, hi)
        tol = _tolerance(lo, hi)
        if head == "uniform" and lo - tol <= a < b <= hi + tol:
            return dist.Uniform(torch.tensor(a, dtype=DTYPE), torch.tensor(b, dtype=DTYPE))
    raise ValueError(
        f"cannot read the prior {text!r}: use {PRIOR_SYNTAX} (beta: A, B > 0, scaled to "
        f"[{lo:g}, {hi:g}]; uniform: {lo:g} <= A < B <= {hi:g})"
    )


def resolve_prior(prior: Any, name: str, grid: np.ndarray) -> dist.Distribution:
    """The distribution a user's prior argument stands for (``None``/"uniform" -> uniform;
    another text as :func:`parse_prior` reads it; a torch distribution through
    :func:`as_pyro`).

    Raises:
        ValueError: for an unknown prior name.
    """
    if prior is None or (isinstance(prior, str) and prior.strip().lower() == "uniform"):
        if len(grid) == 1:
            return dist.Categorical(torch.ones(1, dtype=DTYPE))
        return dist.Uniform(torch.tensor(grid[0], dtype=DTYPE), torch.tensor(grid[-1], dtype=DTYPE))
    if isinstance(prior, str):
        if ":" in prior:
            return resolve_prior(parse_prior(prior, (grid[0], grid[-1])), name, grid)
        raise ValueError(
            f"unknown prior {prior!r} for {name}; use one of {', '.join(PRIOR_NAMES)}, "
            f"{PRIOR_SYNTAX}, or a distribution (e.g. ScaledBeta, Uniform, Categorical on the "
            f"grid)"
        )
    return as_pyro(prior)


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
    tol = _tolerance(lo, hi)
    if lower < lo - tol or upper > hi + tol:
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
    yet the uniform prior gives G = 0.9 the same mass as every other grid point). Grid
    points outside the support (beyond a float32 tolerance) get zero mass, so a prior
    narrower than a given table's grid works on the grid engine as on the others.

    Returns:
        ``(n,)`` probabilities summing to one.

    Raises:
        ValueError: if every grid point has zero mass.
    """
    if isinstance(prior, torch.distributions.Categorical):
        return prior.probs.to(DTYPE) / prior.probs.sum()
    g = torch.as_tensor(grid, dtype=DTYPE)
    lower, upper = support_bounds(prior)
    lo = -np.inf if lower is None else lower
    hi = np.inf if upper is None else upper
    tol = _tolerance(lo, hi) if np.isfinite(lo) and np.isfinite(hi) else 1e-9
    outside = (g < lo - tol) | (g > hi + tol)
    if bool(outside.all()):
        raise ValueError(
            f"the prior of {name} (support [{lo:g}, {hi:g}]) gives zero mass to every grid "
            f"point of {name} ({float(grid[0]):g} ... {float(grid[-1]):g})"
        )
    if np.isfinite(lo) and np.isfinite(hi):
        eps = 1e-6 * (hi - lo)  # above float32 resolution (Uniform(0.0, 0.9) is float32)
        g = g.clamp(lo + eps, hi - eps)
    logp = prior.log_prob(g.to(_dtype(prior))).to(DTYPE)
    logp = torch.where(outside, torch.tensor(-torch.inf, dtype=DTYPE), logp)
    if not torch.isfinite(logp).any():
        raise ValueError(f"the prior of {name} gives zero mass to every grid point")
    return torch.softmax(logp, 0)


def _dtype(prior: dist.Distribution) -> torch.dtype:
    """The floating dtype of a distribution's parameters (float32 for ``Uniform(0., 0.9)``)."""
    for value in vars(prior).values():
        if isinstance(value, torch.Tensor) and value.is_floating_point():
            return value.dtype
    return DTYPE
