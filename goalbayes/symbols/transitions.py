"""Symbol sequences, transition counts and transition probabilities (paper 4.2, eqs. 4.2-4.4).

A trajectory is turned into a sequence of symbols ``s_t`` in ``{0, ..., k-1}`` (the most
likely mixture component of each embedded point). Its transitions are counted into
``H[i, j] = #{t : s_t = i, s_{t+1} = j}``.

Zero counts must not give ``log 0 = -inf``: probabilities are smoothed with a symmetric
Dirichlet pseudocount ``alpha`` per cell, i.e. they are posterior means under a
``Dirichlet(alpha, ..., alpha)`` prior on the cells:

* joint (the paper's eq. 4.2): ``Q[i, j] = (n_ij + alpha) / (N + alpha k^2)``;
* conditional (a Markov chain's rows): ``P[i, j] = (n_ij + alpha) / (n_i. + alpha k)``.

The default ``alpha = 0.5`` is the Jeffreys prior of the multinomial; the ablation in
``fig10_completion`` reports its effect.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from scipy.special import gammaln

from goalbayes._validation import check_int, check_real

__all__ = [
    "DEFAULT_PSEUDOCOUNT",
    "conditional_probabilities",
    "joint_probabilities",
    "markov_log_likelihood",
    "multinomial_log_likelihood",
    "transition_counts",
]

DEFAULT_PSEUDOCOUNT = 0.5


def _check_pseudocount(alpha: float) -> float:
    return check_real("pseudocount", alpha, min=0.0, closed="right")


def transition_counts(symbols: Any, n_states: int) -> np.ndarray:
    """Count the transitions of one or many symbol sequences.

    Args:
        symbols: ``(..., T)`` integer symbols in ``[0, n_states)``, or a list of 1-D
            sequences of different lengths (counted separately).
        n_states: Number of symbols ``k``.

    Returns:
        ``(..., k, k)`` int64 counts (``(len(list), k, k)`` for a list); a sequence of
        length T contributes ``T - 1`` transitions.

    Raises:
        ValueError: for non-integer or out-of-range symbols, or ``n_states < 1``.
    """
    k = check_int("n_states", n_states, min=1)
    if isinstance(symbols, (list, tuple)) and symbols and np.ndim(symbols[0]) == 1:
        lengths = {len(s) for s in symbols}
        if len(lengths) > 1:
            return np.stack([transition_counts(np.asarray(s), k) for s in symbols])
    arr = np.asarray(symbols)
    if arr.ndim < 1:
        raise ValueError("symbols must have at least one (time) axis")
    if arr.size and not np.issubdtype(arr.dtype, np.integer):
        if not np.all(np.isfinite(arr)) or not np.all(arr == np.round(arr)):
            raise ValueError("symbols must be integers")
        arr = arr.astype(np.int64)
    if arr.size and (arr.min() < 0 or arr.max() >= k):
        raise ValueError(f"symbols must lie in [0, {k}), got range [{arr.min()}, {arr.max()}]")
    lead = arr.shape[:-1]
    flat = arr.reshape(-1, arr.shape[-1]).astype(np.int64)
    m = flat.shape[0]
    if flat.shape[1] < 2:
        return np.zeros((*lead, k, k), dtype=np.int64)
    codes = flat[:, :-1] * k + flat[:, 1:] + (np.arange(m)[:, None] * k * k)
    counts = np.bincount(codes.ravel(), minlength=m * k * k)
    return counts.reshape(*lead, k, k)


def joint_probabilities(counts: Any, pseudocount: float = DEFAULT_PSEUDOCOUNT) -> np.ndarray:
    """Smoothed joint transition probabilities ``Q`` (paper eq. 4.2); ``(..., k, k)``.

    Every cell of the last two axes sums to one together.
    """
    h = np.asarray(counts, dtype=np.float64)
    alpha = _check_pseudocount(pseudocount)
    k2 = h.shape[-1] * h.shape[-2]
    return (h + alpha) / (h.sum(axis=(-2, -1), keepdims=True) + alpha * k2)


def conditional_probabilities(counts: Any, pseudocount: float = DEFAULT_PSEUDOCOUNT) -> np.ndarray:
    """Smoothed Markov-chain rows ``P[i, j] = P(s_{t+1} = j | s_t = i)``; ``(..., k, k)``.

    A state never left (an all-zero row) gets the uniform row ``1/k``.
    """
    h = np.asarray(counts, dtype=np.float64)
    alpha = _check_pseudocount(pseudocount)
    return (h + alpha) / (h.sum(axis=-1, keepdims=True) + alpha * h.shape[-1])


def multinomial_log_likelihood(
    counts: Any, probabilities: Any, *, normalized: bool = False, coefficient: bool = True
) -> np.ndarray:
    """``log Multinomial(H | sum H, Q)`` over the k x k cells (paper eq. 4.4).

    Args:
        counts: ``(..., k, k)`` transition counts ``H``.
        probabilities: ``(..., k, k)`` joint probabilities ``Q`` (broadcast against H),
            strictly positive (smoothed).
        normalized: Divide by the number of transitions ``sum H`` (the paper's per-
            transition normalisation, comparable across trajectory lengths).
        coefficient: Include the multinomial coefficient ``C_H = log (N! / prod H_ij!)``.

    Returns:
        ``(...)`` log-likelihoods; a candidate with no transition gets 0 (normalised: 0).
    """
    h, ll, n = _cell_log_likelihood(counts, probabilities, "probabilities")
    if coefficient:
        ll = ll + gammaln(n + 1.0) - gammaln(h + 1.0).sum(axis=(-2, -1))
    return _per_transition(ll, n) if normalized else ll


def markov_log_likelihood(counts: Any, conditional: Any, *, normalized: bool = False) -> np.ndarray:
    """Log-probability of observed transitions under a Markov chain: ``sum H_ij log P_ij``.

    This is the log-likelihood of a symbol sequence given its first symbol (the model
    direction of docs/science.md §4.3), as a function of the counts alone.

    Args:
        counts: ``(..., k, k)`` observed transition counts.
        conditional: ``(..., k, k)`` chain rows (broadcast against counts), > 0.
        normalized: Divide by the number of transitions.
    """
    _, ll, n = _cell_log_likelihood(counts, conditional, "conditional")
    return _per_transition(ll, n) if normalized else ll


def _cell_log_likelihood(
    counts: Any, probabilities: Any, name: str
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Checked ``H`` ``(..., k, k)``, ``sum_ij H_ij log P_ij`` and ``sum_ij H_ij``, ``(...)``."""
    h = np.asarray(counts, dtype=np.float64)
    p = np.asarray(probabilities, dtype=np.float64)
    if h.shape[-2:] != p.shape[-2:]:
        raise ValueError(f"counts {h.shape} and {name} {p.shape} disagree in k x k")
    if not np.all(np.isfinite(p)) or np.any(p <= 0):
        raise ValueError(f"{name} must be finite and > 0 (smooth them with a pseudocount)")
    return h, (h * np.log(p)).sum(axis=(-2, -1)), h.sum(axis=(-2, -1))


def _per_transition(ll: np.ndarray, n: np.ndarray) -> np.ndarray:
    """``ll / n`` where there are transitions, 0 where there are none."""
    return np.where(n > 0, ll / np.maximum(n, 1.0), 0.0)
