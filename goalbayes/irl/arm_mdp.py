"""Tile models of the reaching arm's hand for MaxEnt IRL (docs/science.md §5; notes/irl_report.md).

The IRL observer of the arm (experiments/arm_completion.py) sees the hand and models it as a
deterministic tile MDP in which the wall blocks every move beyond it. Three state spaces:

* ``"hand_xy"``: square tiles of the hand position ``(x, y)``; nine actions move to a
  neighbouring tile or stay;
* ``"reach_x"``: tiles of the reach coordinate ``x`` alone; three actions, back, stay,
  forward;
* ``"reach_xv"``: the reach coordinate and its velocity, like the pendulum's
  ``(angle, velocity)`` tiles (Fig. 13): state ``(i, k)`` is column ``i`` reached by a
  displacement of ``k`` columns in the last step of ``every`` samples; an action changes
  ``k`` by -1, 0 or +1, then ``i <- i + k``; a step that would cross the wall (or the
  grid's start) ends on the last (first) column with ``k = 0``, the inelastic contact
  (all three built by :func:`hand_mdp`).

Every model puts the wall through the middle of its last column (the reachable side ends
there), and a blocked move keeps the hand where it is: for the MaxEnt model of the
demonstrator the wall itself explains part of the time spent against it (docs in
notes/irl_report.md). :func:`hand_states` maps a demonstration to each model's state
indices. Pure numpy/scipy.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
import scipy.sparse as sp

from goalbayes._validation import check_choice, check_int, check_real
from goalbayes.irl.mdp import TabularMDP

__all__ = ["HAND_MODELS", "HandTiles", "hand_mdp", "hand_states"]

#: The state spaces of the module docstring.
HAND_MODELS = ("hand_xy", "reach_x", "reach_xv")


@dataclass(frozen=True)
class HandTiles:
    """The tiles of one hand model.

    Args:
        model: One of :data:`HAND_MODELS`.
        wall_x: The wall (m); it runs through the middle of the last column.
        tile: Tile side (m).
        x_min: The grid's first column holds ``x_min`` (m).
        y_centre, half_height: ``hand_xy`` rows cover ``y_centre +- half_height`` (m).
        every: ``reach_xv``: samples per MDP step.
        max_speed: ``reach_xv``: largest displacement, in columns per step.
        beyond: Columns added beyond the wall's: ``0`` (default) ends the grid at the wall
            (the observer's model knows the wall); ``> 0`` models free space past it (the
            demonstration never visits it), the control of notes/irl_report.md.
    """

    model: str
    wall_x: float
    tile: float
    x_min: float = 0.0
    y_centre: float = 0.25
    half_height: float = 0.25
    every: int = 4
    max_speed: int = 6
    beyond: int = 0

    def __post_init__(self) -> None:
        check_choice("model", self.model, HAND_MODELS, caller="HandTiles")
        check_real("tile", self.tile, min=0.0, closed="neither", caller="HandTiles")
        check_real("wall_x", self.wall_x, min=self.x_min, closed="neither", caller="HandTiles")
        check_int("every", self.every, min=1, caller="HandTiles")
        check_int("max_speed", self.max_speed, min=1, caller="HandTiles")
        check_int("beyond", self.beyond, min=0, caller="HandTiles")

    @property
    def x0(self) -> float:
        """Left edge of the first column: the wall is in the middle of the last one."""
        w = self.tile
        n = int(np.floor((self.wall_x - self.x_min) / w + 0.5))
        return self.wall_x - (n + 0.5) * w

    @property
    def wall_column(self) -> int:
        """Index of the column the wall runs through."""
        return int(round((self.wall_x - self.x0) / self.tile - 0.5))

    @property
    def nx(self) -> int:
        """Columns: up to the wall's, then :attr:`beyond`."""
        return self.wall_column + 1 + self.beyond

    @property
    def ny(self) -> int:
        return int(np.ceil(2 * self.half_height / self.tile)) if self.model == "hand_xy" else 1

    @property
    def nv(self) -> int:
        return 2 * self.max_speed + 1 if self.model == "reach_xv" else 1

    def x_centres(self) -> np.ndarray:
        """``(nx,)`` column centres (m)."""
        return self.x0 + (np.arange(self.nx) + 0.5) * self.tile

    def centres(self) -> np.ndarray:
        """``(S, 3)`` state centres ``(x, y, v)``: hand x and y (m), velocity (m/s per
        ``dt = 1``, i.e. columns per step times the tile; 0 where the model has none)."""
        i, j, k = np.meshgrid(
            np.arange(self.nx), np.arange(self.ny), np.arange(self.nv), indexing="ij"
        )
        x = self.x0 + (i.ravel() + 0.5) * self.tile
        y = (
            self.y_centre - self.half_height + (j.ravel() + 0.5) * self.tile
            if self.model == "hand_xy"
            else np.full(x.shape, self.y_centre)
        )
        v = (k.ravel() - (self.nv - 1) // 2) * self.tile
        return np.stack([x, y, v], axis=1)


def _xy(t: HandTiles) -> sp.csr_matrix:
    ii, jj = np.meshgrid(np.arange(t.nx), np.arange(t.ny), indexing="ij")
    ii, jj = ii.ravel(), jj.ravel()
    cols = []
    for di in (-1, 0, 1):
        for dj in (-1, 0, 1):
            ni, nj = ii + di, jj + dj
            ok = (ni >= 0) & (ni < t.nx) & (nj >= 0) & (nj < t.ny)
            cols.append(np.where(ok, ni * t.ny + nj, ii * t.ny + jj))
    return _deterministic(np.stack(cols, axis=1))


def _x(t: HandTiles) -> sp.csr_matrix:
    i = np.arange(t.nx)
    return _deterministic(np.stack([np.clip(i + d, 0, t.nx - 1) for d in (-1, 0, 1)], axis=1))


def _xv(t: HandTiles) -> sp.csr_matrix:
    i, k = np.meshgrid(np.arange(t.nx), np.arange(t.nv), indexing="ij")
    i, k = i.ravel(), k.ravel()
    c = t.max_speed  # index of zero velocity
    cols = []
    for a in (-1, 0, 1):
        kn = np.clip(k + a, 0, t.nv - 1)
        ni = i + (kn - c)
        hit = (ni > t.nx - 1) | (ni < 0)
        ni = np.clip(ni, 0, t.nx - 1)
        kn = np.where(hit, c, kn)
        cols.append(ni * t.nv + kn)
    return _deterministic(np.stack(cols, axis=1))


def _deterministic(successor: np.ndarray) -> sp.csr_matrix:
    """``(S, A)`` successor states -> the ``(S * A, S)`` transition matrix."""
    s, a = successor.shape
    rows = np.arange(s * a)
    return sp.csr_matrix((np.ones(s * a), (rows, successor.ravel())), shape=(s * a, s))


def hand_mdp(tiles: HandTiles) -> TabularMDP:
    """The deterministic tile MDP of ``tiles.model`` (module docstring)."""
    build = {"hand_xy": (_xy, 9), "reach_x": (_x, 3), "reach_xv": (_xv, 3)}[tiles.model]
    return TabularMDP(build[0](tiles), build[1], info={"model": tiles.model, "tile": tiles.tile})


def hand_states(tiles: HandTiles, hand: Any) -> np.ndarray:
    """The states a hand path visits.

    Args:
        tiles: The model.
        hand: ``(T, 2)`` hand positions (m), ``dt`` apart.

    Returns:
        ``(T,)`` state indices (``hand_xy``, ``reach_x``) or ``(ceil(T / every),)`` for
        ``reach_xv`` (every ``every``-th sample; the first state's velocity is 0). Positions
        outside the grid go to its nearest tile.
    """
    h = np.asarray(hand, dtype=np.float64)
    i = np.clip(np.floor((h[:, 0] - tiles.x0) / tiles.tile).astype(np.int64), 0, tiles.nx - 1)
    if tiles.model == "reach_x":
        return i
    if tiles.model == "hand_xy":
        y0 = tiles.y_centre - tiles.half_height
        j = np.clip(np.floor((h[:, 1] - y0) / tiles.tile).astype(np.int64), 0, tiles.ny - 1)
        return i * tiles.ny + j
    i = i[:: tiles.every]
    k = np.concatenate([[0], np.diff(i)])
    k = np.clip(k, -tiles.max_speed, tiles.max_speed) + tiles.max_speed
    return i * tiles.nv + k
