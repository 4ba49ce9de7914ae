"""The tile coding of the pendulum's state space (paper section 4.4, docs/science.md §5).

The paper's IRL baseline discretises the state ``(theta, omega) in (-pi, pi] x (-2 pi, 2 pi]``
into 64 x 64 equal tiles. Tiles: velocities outside the range go to the edge tiles. A value
within ``1e-9`` tile widths of an edge counts as on it (so rounding does not decide its
tile). An angle on an edge belongs to the tile on the side of the top
(``angle_edge_rule="toward_zero"``): with 64 angle tiles ``pi/8`` is an edge, and a
pendulum clamped at ``+theta_min`` lies in ``(3 pi/32, pi/8]`` and one clamped at
``-theta_min`` in ``[-pi/8, -3 pi/32)``, mirror images (the pendulum and the barrier are
symmetric). Velocity tiles are right-closed, ``(e_j, e_{j+1}]``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import torch

from goalbayes._validation import check_int
from goalbayes.sim import DTYPE

__all__ = ["TileCoding", "tiles_pair"]

_EDGE_SNAP_DECIMALS = 9  # a coordinate within 1e-9 tile widths of an edge is on it


def tiles_pair(tiles: Any) -> tuple[int, int]:
    """``(n_angle, n_velocity)`` checked to be two positive integers."""
    if isinstance(tiles, (str, bytes)) or not isinstance(tiles, Sequence) or len(tiles) != 2:
        raise ValueError(f"tiles must be a pair of positive integers, got {tiles!r}")
    return (check_int("tiles[0]", tiles[0], min=1), check_int("tiles[1]", tiles[1], min=1))


def _wrap_right_closed(theta: np.ndarray) -> np.ndarray:
    """Angles wrapped into ``(-pi, pi]`` (the tiles' angle range is right-closed)."""
    return math.pi - np.remainder(math.pi - theta, 2.0 * math.pi)


@dataclass(frozen=True)
class TileCoding:
    """Equal tiles over ``(angle_low, angle_high] x (velocity_low, velocity_high]``.

    Args:
        tiles: ``(n_angle, n_velocity)`` numbers of tiles; the paper uses ``(64, 64)``.
        angle_range: ``(low, high)``; angles are wrapped to ``(-pi, pi]`` first, then
            clipped into the range. The paper's (and default) range is ``(-pi, pi)``.
        velocity_range: ``(low, high)``; velocities outside go to the edge tiles.
            The paper's (and default) range is ``(-2 pi, 2 pi)``.
        angle_edge_rule: Which tile owns an angle exactly on an edge. ``"right"``: tiles
            are right-closed, ``(e_i, e_{i+1}]``. ``"toward_zero"`` (default): the tile on
            the side of the top, i.e. right-closed for positive angles and left-closed,
            ``[e_i, e_{i+1})``, for negative ones, so that the tiling is mirror-symmetric
            like the pendulum and its barrier (with 64 tiles ``theta_min = pi/8`` is an
            edge, and a pendulum clamped at ``+theta_min`` and one clamped at
            ``-theta_min`` fall in mirror-image tiles). Velocity tiles are right-closed.

    The flat tile index is angle-major: ``s = i_angle * n_velocity + i_velocity``, so a
    per-tile array of shape ``(S,)`` reshapes to ``(n_angle, n_velocity)``.
    """

    tiles: tuple[int, int] = (64, 64)
    angle_range: tuple[float, float] = (-math.pi, math.pi)
    velocity_range: tuple[float, float] = (-2.0 * math.pi, 2.0 * math.pi)
    angle_edge_rule: str = "toward_zero"

    def __post_init__(self) -> None:
        object.__setattr__(self, "tiles", tiles_pair(self.tiles))
        if self.angle_edge_rule not in ("toward_zero", "right"):
            raise ValueError(
                f"angle_edge_rule must be 'toward_zero' or 'right', got {self.angle_edge_rule!r}"
            )
        for name in ("angle_range", "velocity_range"):
            rng = getattr(self, name)
            try:
                lo, hi = (float(v) for v in rng)
            except (TypeError, ValueError) as exc:
                raise ValueError(f"{name} must be a pair (low, high), got {rng!r}") from exc
            if not (math.isfinite(lo) and math.isfinite(hi) and lo < hi):
                raise ValueError(f"{name} must be finite with low < high, got {rng!r}")
            object.__setattr__(self, name, (lo, hi))

    @property
    def num_tiles(self) -> int:
        """``S = n_angle * n_velocity``."""
        return self.tiles[0] * self.tiles[1]

    @property
    def angle_edges(self) -> np.ndarray:
        """``(n_angle + 1,)`` tile edges in angle."""
        return np.linspace(*self.angle_range, self.tiles[0] + 1)

    @property
    def velocity_edges(self) -> np.ndarray:
        """``(n_velocity + 1,)`` tile edges in velocity."""
        return np.linspace(*self.velocity_range, self.tiles[1] + 1)

    @property
    def angle_centers(self) -> np.ndarray:
        """``(n_angle,)`` tile centres in angle."""
        e = self.angle_edges
        return 0.5 * (e[1:] + e[:-1])

    @property
    def velocity_centers(self) -> np.ndarray:
        """``(n_velocity,)`` tile centres in velocity."""
        e = self.velocity_edges
        return 0.5 * (e[1:] + e[:-1])

    @staticmethod
    def _axis_index(
        x: np.ndarray, lo: float, hi: float, n: int, toward_zero: bool = False
    ) -> np.ndarray:
        u = np.round((x - lo) / ((hi - lo) / n), _EDGE_SNAP_DECIMALS)
        idx = np.ceil(u).astype(np.int64) - 1  # right-closed tiles (e_i, e_{i+1}]
        if toward_zero:  # negative values: left-closed [e_i, e_{i+1}), mirroring x > 0
            idx = np.where(x < 0, np.floor(u).astype(np.int64), idx)
        return np.clip(idx, 0, n - 1)

    def angle_index(self, theta: Any) -> np.ndarray:
        """Angle-tile index of (unwrapped) angles; same shape as ``theta``."""
        th = np.asarray(theta, dtype=np.float64)
        wrapped = _wrap_right_closed(th)
        return self._axis_index(
            wrapped, *self.angle_range, self.tiles[0], self.angle_edge_rule == "toward_zero"
        )

    def velocity_index(self, omega: Any) -> np.ndarray:
        """Velocity-tile index; same shape as ``omega``."""
        om = np.asarray(omega, dtype=np.float64)
        return self._axis_index(om, *self.velocity_range, self.tiles[1])

    def index(self, theta: Any, omega: Any) -> np.ndarray:
        """Flat tile index of states.

        Args:
            theta: Angles (rad), any shape, unwrapped allowed.
            omega: Velocities (rad/s), the same shape.

        Returns:
            ``int64`` array of the common shape, values in ``[0, S)``.

        Raises:
            ValueError: on shape mismatch or non-finite values.
        """
        th = np.asarray(theta, dtype=np.float64)
        om = np.asarray(omega, dtype=np.float64)
        if th.shape != om.shape:
            raise ValueError(f"theta {th.shape} and omega {om.shape} must have the same shape")
        if not (np.isfinite(th).all() and np.isfinite(om).all()):
            raise ValueError("theta and omega must be finite (got NaN or inf)")
        return self.angle_index(th) * self.tiles[1] + self.velocity_index(om)

    def tile_of(self, theta: float, omega: float) -> tuple[int, int]:
        """``(i_angle, i_velocity)`` of one state."""
        s = int(self.index(np.float64(theta), np.float64(omega)))
        return divmod(s, self.tiles[1])

    def interpolation_weights(self, theta: Any, omega: Any) -> tuple[np.ndarray, np.ndarray]:
        """Bilinear weights of states on the four nearest tile centres.

        The angle axis is periodic; in velocity, states beyond the outermost centres put
        all their weight on the edge row. Weights are non-negative and sum to 1.

        Args:
            theta: ``(N,)`` angles (rad).
            omega: ``(N,)`` velocities (rad/s).

        Returns:
            ``(tiles, weights)``, each ``(N, 4)``: flat tile indices and weights.
        """
        th = np.asarray(theta, dtype=np.float64).ravel()
        om = np.asarray(omega, dtype=np.float64).ravel()
        if th.shape != om.shape or not (np.isfinite(th).all() and np.isfinite(om).all()):
            raise ValueError("theta and omega must be finite arrays of the same size")
        na, nv = self.tiles
        (alo, ahi), (vlo, vhi) = self.angle_range, self.velocity_range
        wrapped = _wrap_right_closed(th)
        ua = (wrapped - alo) / ((ahi - alo) / na) - 0.5
        uv = np.clip((om - vlo) / ((vhi - vlo) / nv) - 0.5, 0.0, nv - 1.0)
        ia = np.floor(ua).astype(np.int64)
        fa = ua - ia
        iv = np.minimum(np.floor(uv).astype(np.int64), nv - 2) if nv > 1 else np.zeros_like(ia)
        fv = uv - iv if nv > 1 else np.zeros_like(uv)
        ia0, ia1 = np.mod(ia, na), np.mod(ia + 1, na)
        iv1 = np.minimum(iv + 1, nv - 1)
        tiles = np.stack([ia0 * nv + iv, ia0 * nv + iv1, ia1 * nv + iv, ia1 * nv + iv1], axis=1)
        weights = np.stack([(1 - fa) * (1 - fv), (1 - fa) * fv, fa * (1 - fv), fa * fv], axis=1)
        return tiles, weights

    def sample_uniform(self, per_tile: int, generator: torch.Generator) -> tuple[torch.Tensor, ...]:
        """States drawn uniformly inside every tile.

        Args:
            per_tile: Number of states per tile.
            generator: The torch generator to draw from.

        Returns:
            ``(theta, omega)``, each a float64 tensor of shape ``(S, per_tile)``; row ``s``
            lies in tile ``s``.
        """
        na, nv = self.tiles
        a_lo, v_lo = self.angle_edges[:-1], self.velocity_edges[:-1]
        wa = (self.angle_range[1] - self.angle_range[0]) / na
        wv = (self.velocity_range[1] - self.velocity_range[0]) / nv
        u = torch.rand(2, self.num_tiles, per_tile, generator=generator, dtype=DTYPE)
        theta = torch.as_tensor(np.repeat(a_lo, nv))[:, None] + wa * u[0]
        omega = torch.as_tensor(np.tile(v_lo, na))[:, None] + wv * u[1]
        return theta, omega
