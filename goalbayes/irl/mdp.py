"""A finite MDP with a sparse transition matrix (docs/science.md §5, Fig. 13).

Row ``s * A + a`` of the ``(S * A, S)`` matrix holds ``P(. | s, a)``; the soft backups of
:mod:`goalbayes.irl.policy` and the MaxEnt fit of :mod:`goalbayes.irl.maxent` work on any
such MDP, the pendulum's (:mod:`goalbayes.irl.pendulum_mdp`) or a gridworld.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
import scipy.sparse as sp

from goalbayes._validation import check_int
from goalbayes.irl.tiles import TileCoding

__all__ = ["TabularMDP"]


@dataclass(frozen=True, eq=False)
class TabularMDP:
    """A finite MDP with ``S`` states and ``A`` actions.

    Args:
        transitions: ``(S * A, S)`` sparse (or dense) row-stochastic matrix; row
            ``s * A + a`` is ``P(. | s, a)``. Converted to CSR with explicit zeros removed.
        num_actions: ``A``.
        action_values: Optional ``(A,)`` physical value of each action (torques for the
            pendulum MDP).
        tiling: Optional :class:`TileCoding` that defines the states.
        info: Free-form provenance (how the transitions were estimated).

    Raises:
        ValueError: when the shape is not ``(S * A, S)``, an entry is negative or not
            finite, or a row does not sum to 1 (within ``1e-8``). An absorbing state is a
            row with all its mass on itself; a state with no successor is not allowed.
    """

    transitions: Any
    num_actions: int
    action_values: np.ndarray | None = None
    tiling: TileCoding | None = None
    info: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        a = check_int("num_actions", self.num_actions, min=1)
        p = sp.csr_matrix(self.transitions, dtype=np.float64)
        p.eliminate_zeros()
        p.sort_indices()
        rows, s = p.shape
        if rows != s * a:
            raise ValueError(
                f"transitions must have shape (S * A, S) = ({s} * {a}, {s}), got {p.shape}"
            )
        if not np.isfinite(p.data).all() or (p.data < 0).any():
            raise ValueError("transition probabilities must be finite and >= 0")
        sums = np.asarray(p.sum(axis=1)).ravel()
        bad = np.flatnonzero(np.abs(sums - 1.0) > 1e-8)
        if bad.size:
            st, ac = divmod(int(bad[0]), a)
            raise ValueError(
                f"every row of transitions must sum to 1; {bad.size} do not, e.g. state "
                f"{st} action {ac} sums to {sums[bad[0]]:.6g}"
            )
        if self.action_values is not None:
            av = np.asarray(self.action_values, dtype=np.float64)
            if av.shape != (a,):
                raise ValueError(f"action_values must have shape ({a},), got {av.shape}")
            object.__setattr__(self, "action_values", av)
        if self.tiling is not None and self.tiling.num_tiles != s:
            raise ValueError(f"tiling has {self.tiling.num_tiles} tiles but the MDP {s} states")
        object.__setattr__(self, "num_actions", a)
        object.__setattr__(self, "transitions", p)
        object.__setattr__(self, "_transposed", p.T.tocsr())
        object.__setattr__(self, "_row_starts", p.indptr[:-1].copy())

    @property
    def num_states(self) -> int:
        """``S``."""
        return int(self.transitions.shape[1])

    @property
    def transposed(self) -> sp.csr_matrix:
        """``(S, S * A)`` CSR of the transpose, for the forward pass."""
        return self._transposed  # type: ignore[attr-defined]

    def log_expect_exp(self, values: np.ndarray) -> np.ndarray:
        """``log sum_s' P(s' | s, a) exp(values[s'])`` for every row, stably.

        A global shift by ``max(values)`` makes one sparse product; rows whose sum
        underflows (successors far below the maximum) are redone with their own maximum,
        so the result is finite whenever ``values`` is.

        Args:
            values: ``(S,)`` or ``(S, K)`` finite array.

        Returns:
            ``(S * A,)`` or ``(S * A, K)`` array.
        """
        v = np.asarray(values, dtype=np.float64)
        m = v.max(axis=0)
        with np.errstate(divide="ignore"):
            out = np.log(self.transitions @ np.exp(v - m)) + m
        bad = ~np.isfinite(out) | (out - m < -600.0)
        if bad.any():
            rows = np.unique(np.nonzero(bad)[0])
            p = self.transitions[rows]
            seg = p.indptr[:-1]
            vals = v[p.indices]  # (nnz,) or (nnz, K)
            vmax = np.maximum.reduceat(vals, seg, axis=0)
            rep = np.repeat(np.arange(rows.size), np.diff(p.indptr))
            w = p.data if v.ndim == 1 else p.data[:, None]
            s = np.add.reduceat(w * np.exp(vals - vmax[rep]), seg, axis=0)
            out[rows] = np.log(s) + vmax
        return out
