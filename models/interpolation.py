"""Multilinear interpolation of a table on a parameter grid (the goal models' relaxation).

Pure: no I/O.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np
import torch
from pyro.ops.indexing import Vindex

__all__ = ["multilinear"]

DTYPE = torch.float64


def multilinear(
    table: np.ndarray | torch.Tensor,
    axes: Mapping[str, np.ndarray],
    values: Mapping[str, torch.Tensor],
) -> torch.Tensor:
    """Multilinear interpolation of ``table`` at continuous parameter values.

    Args:
        table: ``(*[n_a for each axis], *E)`` values on the grid (``E`` trailing dims).
        axes: Ordered ``name -> (n_a,)`` grids (the table's leading axes).
        values: ``name -> tensor`` for every axis, all of one shape ``S``; values outside
            an axis' grid are clamped to its end points.

    Returns:
        ``(*S, *E)``, differentiable in the values (piecewise linear).
    """
    tab = torch.as_tensor(table, dtype=DTYPE)
    trailing = tab.dim() - len(axes)
    corners: list[tuple[torch.Tensor, torch.Tensor, torch.Tensor]] = []
    for name, grid in axes.items():
        g = torch.as_tensor(grid, dtype=DTYPE)
        v = torch.as_tensor(values[name], dtype=DTYPE)
        if len(g) == 1:
            i0 = torch.zeros_like(v, dtype=torch.long)
            corners.append((i0, i0, torch.zeros_like(v)))
            continue
        v = v.clamp(g[0], g[-1])
        i0 = (torch.searchsorted(g, v.detach(), right=True) - 1).clamp(0, len(g) - 2)
        corners.append((i0, i0 + 1, (v - g[i0]) / (g[i0 + 1] - g[i0])))
    out = 0.0
    for bits in range(2 ** len(corners)):
        idx, weight = [], 1.0
        for a, (i0, i1, w) in enumerate(corners):
            hi = (bits >> a) & 1
            idx.append(i1 if hi else i0)
            weight = weight * (w if hi else 1.0 - w)
        out = out + weight[(...,) + (None,) * trailing] * Vindex(tab)[tuple(idx)]
    return out
