"""``TransitionRows``: the observation distribution of a swing's transition counts.

Each row ``i`` of an ``M x M`` count matrix (the transitions out of symbol ``i``) is
Dirichlet-multinomial given its total, independently over rows (docs/science.md §4.2-4.3;
the model that uses it is stated in :mod:`goalbayes.models.goal_table`).

Pure: no I/O.
"""

from __future__ import annotations

import torch
from pyro.distributions import TorchDistribution, constraints

__all__ = ["SharedChainSwings", "TransitionRows"]


class TransitionRows(TorchDistribution):
    """Rows of an ``M x M`` transition-count matrix, each Dirichlet-multinomial.

    ``value[..., i, :] ~ DirichletMultinomial(total_count[..., i], concentration[..., i, :])``
    independently over rows; the row totals are given (the model is conditional on how
    often each symbol was left).

    Args:
        concentration: ``(..., M, M)`` positive concentrations.
        total_count: ``(..., M)`` row totals (non-negative integers, as floats).

    Shapes: ``batch_shape`` broadcasts ``concentration.shape[:-2]`` with
    ``total_count.shape[:-1]``; ``event_shape = (M, M)``.
    """

    arg_constraints: dict = {}
    support = constraints.independent(constraints.nonnegative_integer, 2)

    def __init__(
        self,
        concentration: torch.Tensor,
        total_count: torch.Tensor,
        validate_args: bool | None = None,
    ):
        m = concentration.shape[-1]
        batch = torch.broadcast_shapes(concentration.shape[:-2], total_count.shape[:-1])
        self.concentration = concentration.expand(batch + (m, m))
        self.total_count = total_count.expand(batch + (m,))
        super().__init__(batch, torch.Size((m, m)), validate_args=validate_args)

    def expand(self, batch_shape, _instance=None):  # noqa: D102
        new = self._get_checked_instance(TransitionRows, _instance)
        batch_shape = torch.Size(batch_shape)
        m = self.event_shape[0]
        new.concentration = self.concentration.expand(batch_shape + (m, m))
        new.total_count = self.total_count.expand(batch_shape + (m,))
        super(TransitionRows, new).__init__(batch_shape, self.event_shape, validate_args=False)
        new._validate_args = self._validate_args
        return new

    def log_prob(self, value: torch.Tensor) -> torch.Tensor:
        """``(...)`` log-probability, the sum of the rows' Dirichlet-multinomial terms.

        Cells with a zero count contribute nothing to ``lgamma(x + a) - lgamma(a)``; when
        ``value`` has no leading dimensions beyond the distribution's (the usual observed
        site), only its non-zero cells are evaluated.
        """
        a = self.concentration
        n = value.sum(-1)
        a0 = a.sum(-1)
        coef = torch.lgamma(n + 1) - torch.lgamma(value + 1).sum(-1)
        shape = a.shape[:-2]
        if value.dim() >= 2 and value.shape == a.shape[len(a.shape) - value.dim() :]:
            mask = value > 0
            lead = a.reshape((-1,) + tuple(value.shape))
            cells = lead[:, mask]  # (L, K)
            term = torch.lgamma(value[mask] + cells) - torch.lgamma(cells)
            row_of = torch.arange(mask[..., 0].numel()).reshape(mask.shape[:-1])
            rows = torch.zeros(lead.shape[0], row_of.numel(), dtype=a.dtype)
            rows = rows.index_add(1, row_of.unsqueeze(-1).expand(mask.shape)[mask], term)
            cell_sum = rows.reshape(shape + value.shape[-2:-1])
        else:
            cell_sum = (torch.lgamma(value + a) - torch.lgamma(a)).sum(-1)
        row = torch.lgamma(a0) - torch.lgamma(n + a0) + cell_sum + coef
        return row.sum(-1)

    def sample(self, sample_shape=()) -> torch.Tensor:
        """Counts with the given row totals: ``q ~ Dirichlet``, then binomial stick-breaking."""
        sample_shape = torch.Size(sample_shape)
        shape = self._extended_shape(sample_shape)
        with torch.no_grad():
            q = torch.distributions.Dirichlet(self.concentration).sample(sample_shape)
            return multinomial_rows(q, self.total_count, shape)


def multinomial_rows(q: torch.Tensor, total_count: torch.Tensor, shape: torch.Size) -> torch.Tensor:
    """``shape`` counts, row ``i`` multinomial with ``total_count[..., i]`` and ``q[..., i, :]``.

    Binomial stick-breaking over the columns; ``q`` and ``total_count`` broadcast to
    ``shape`` and ``shape[:-1]``.
    """
    q = q.expand(shape)
    left = total_count.expand(shape[:-1]).clone()
    rest = torch.ones_like(left)
    out = torch.zeros(shape, dtype=q.dtype)
    m = shape[-1]
    for j in range(m - 1):
        pj = (q[..., j] / rest.clamp_min(1e-300)).clamp(0.0, 1.0)
        xj = torch.distributions.Binomial(left, probs=pj).sample()
        out[..., j] = xj
        left = left - xj
        rest = rest - q[..., j]
    out[..., m - 1] = left
    return out


class SharedChainSwings(TransitionRows):
    """The swings of one demonstration, all realisations of one uncertain chain.

    The chain's rows are ``P_i ~ Dirichlet(concentration[..., i, :])`` and every swing ``n``
    (the last batch dimension, the observation plate) has rows ``Multinomial(n_ni, P_i)``.
    Integrating ``P`` out, swing ``n`` given the swings before it is Dirichlet-multinomial
    with concentration ``concentration + sum_{m<n} value_m`` (a Polya urn), so

    * :meth:`log_prob` returns, per swing, that sequential term *of the value it scores*
      (the terms sum to the exact joint of all swings);
    * :meth:`sample` draws one chain ``P`` per batch element and then every swing from it:
      a draw from the joint, each swing conditioned on the *drawn* earlier swings, never on
      observed ones.

    Args:
        concentration: ``(..., M, M)`` the chain's concentrations, constant along the
            observation plate (its slot of size 1, or absent).
        total_count: ``(..., n_obs, M)`` row totals of the swings.

    Shapes: ``batch_shape`` broadcasts ``concentration.shape[:-2]`` with
    ``total_count.shape[:-1]`` (last dimension: the swings); ``event_shape = (M, M)``.
    """

    def __init__(
        self,
        concentration: torch.Tensor,
        total_count: torch.Tensor,
        validate_args: bool | None = None,
    ):
        self.chain = concentration
        super().__init__(concentration, total_count, validate_args=validate_args)

    def expand(self, batch_shape, _instance=None):  # noqa: D102
        new = self._get_checked_instance(SharedChainSwings, _instance)
        new.chain = self.chain
        return super().expand(batch_shape, _instance=new)

    def log_prob(self, value: torch.Tensor) -> torch.Tensor:
        """``(..., n_obs)``: ``log p(value_n | value_{<n})`` for every swing ``n``."""
        before = torch.cumsum(value, dim=-3) - value
        return TransitionRows(self.chain + before, self.total_count).log_prob(value)

    def sample(self, sample_shape=()) -> torch.Tensor:
        """One chain per batch element (shared by its swings), then every swing from it."""
        sample_shape = torch.Size(sample_shape)
        shape = self._extended_shape(sample_shape)
        chain = self.chain
        pad = len(self.batch_shape) - (chain.dim() - 2)
        chain = chain.reshape((1,) * pad + tuple(chain.shape)) if pad > 0 else chain
        with torch.no_grad():
            q = torch.distributions.Dirichlet(chain).sample(sample_shape)
            return multinomial_rows(q, self.total_count, shape)
