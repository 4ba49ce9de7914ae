"""Maximum-entropy inverse reinforcement learning on a tile-coded pendulum (paper section 4.4).

The paper's IRL baseline (Fig. 13) discretises the pendulum's state
``(theta, omega) in (-pi, pi] x (-2 pi, 2 pi]`` into 64 x 64 equal tiles, samples the
observed state sequence every 3 simulator steps, and fits a reward with the MaxEnt IRL of
Ziebart et al. (2008). Being a frequency-matching method, it puts the highest reward on
the most visited tiles: for the goal-failed demonstrator those where the pendulum rests at
the bounds of the infeasible region, ``(+-theta_min, 0)``, and none at the unobserved goal.

Pieces, each usable on its own:

* :class:`TileCoding` -- the state discretisation (angle-major flat tile index
  ``s = i_angle * n_velocity + i_velocity``).
* :class:`TabularMDP` -- a finite MDP with a sparse ``(S * A, S)`` transition matrix (row
  ``s * A + a`` holds ``P(. | s, a)``).
* :func:`build_pendulum_mdp` -- the pendulum MDP: discretised constant-torque actions, each
  held for ``every`` simulator steps; transitions estimated by simulating, with the batched
  torch physics of :mod:`goalbayes.sim.pendulum` (barrier included), from states drawn
  uniformly inside each tile.
* :func:`soft_backward_pass`, :func:`forward_visitation`, :func:`maxent_irl` -- the MaxEnt
  IRL engine on any :class:`TabularMDP` with tile-indicator (one weight per state) rewards.
* :func:`fit_maxent_irl` -- the public entry point on a :class:`~goalbayes.pendulum.Trajectory`.

Design choices (see ``notes/irl_report.md`` for the measurements behind them):

* Transitions are estimated by *simulation from states drawn uniformly inside each tile*
  (one MDP step = ``every`` simulator steps under a constant torque), not from the
  observed transitions: the demonstration visits only part of the state space and shows
  one (the demonstrator's) action per state, whereas MaxEnt IRL needs ``P(s' | s, a)``
  for every state and every action; IRL assumes known dynamics, and we have the
  simulator. The body's torque noise is simulated, so transitions are stochastic, and
  every action of a tile shares the start states and noise (common random numbers).
  Uniform start states make the MDP a model of the body alone; the option
  ``start_states="occupancy"`` uses the demonstration's own states in the tiles it visits
  (the aggregation weights of state aggregation), which reproduces the demonstrated flow
  much better but lets the demonstrator's behaviour into the dynamics model.
* Tiles: ``(-pi, pi] x (-2 pi, 2 pi]``; velocities outside the range go to the edge
  tiles. A value within ``1e-9`` tile widths of an edge counts as on it (so rounding does
  not decide its tile). An angle on an edge belongs to the tile on the side of the top
  (``angle_edge_rule="toward_zero"``): with 64 angle tiles ``pi/8`` is an edge, and a
  pendulum clamped at ``+theta_min`` lies in ``(3 pi/32, pi/8]`` and one clamped at
  ``-theta_min`` in ``[-pi/8, -3 pi/32)``, mirror images (the pendulum and the barrier
  are symmetric). Velocity tiles are right-closed, ``(e_j, e_{j+1}]``.
* The long demonstration is cut into windows of ``horizon`` consecutive sampled states
  (overlapping, every ``stride`` samples); Ziebart's finite-horizon MaxEnt model is fitted
  to them: the empirical feature expectation is the mean count of each tile per window,
  the initial-state distribution that of the windows' first states.
* The backward pass is the soft Bellman recursion in log space (values, never partition
  functions) with a time-varying policy; the forward pass propagates state-visitation
  frequencies; both are sparse matrix-vector products. The default backup is the
  maximum-causal-entropy one (``Q = r + E[V']``), the exact gradient of a concave
  objective under stochastic dynamics; Ziebart et al.'s (2008) ``Q = r + log E[exp V']``
  is available (``backup="ziebart2008"``, plain gradient ascent only).
* The per-step objective ``J(r) = (r . f_emp - sum_s D0(s) V_0(s)) / H - l2 / 2 |r|^2``
  has gradient ``g = (f_emp - E_r[f]) / H - l2 r``; it is maximised with L-BFGS (or plain
  gradient ascent) until ``|g|_1 <= tol``. With ``l2 = 0`` that is feature matching
  within ``tol`` (L1 distance of the visitation frequencies), reachable when the MDP can
  produce the demonstrated visitation (the gridworld tests). A tile MDP of a continuous
  system generally cannot (the demonstration's thin energy shell diffuses across tiles),
  so the unregularised objective is unbounded and the reward diverges (finitely, no
  NaN); the default ``l2 = 1e-4`` gives the bounded MAP reward under a Gaussian prior and
  the remaining frequency mismatch is reported (``feature_mismatch``).
* The reward is identified only up to an additive constant, and not at all on tiles the
  model never reaches (e.g. inside the infeasible region). Starting from ``r = 0`` with
  zero-sum gradients, the fitted reward has mean 0 and never-reached tiles keep the
  prior value 0.
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import scipy.optimize
import scipy.sparse as sp
import torch

from goalbayes.sim.pendulum import DTYPE, Pendulum, Trajectory

__all__ = [
    "IRLResult",
    "MaxEntResult",
    "TabularMDP",
    "TileCoding",
    "boltzmann_log_policy",
    "build_pendulum_mdp",
    "default_actions",
    "demonstration_mdp",
    "discretise_actions",
    "empirical_visitation",
    "fit_maxent_irl",
    "forward_visitation",
    "maxent_irl",
    "observed_state_actions",
    "soft_backward_pass",
]

_EDGE_SNAP_DECIMALS = 9  # a coordinate within 1e-9 tile widths of an edge is on it


# --------------------------------------------------------------------------- validation
def _positive_int(name: str, value: Any) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 1:
        raise ValueError(f"{name} must be a positive integer, got {value!r}")
    return int(value)


def _nonneg_float(name: str, value: Any) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise ValueError(f"{name} must be a finite number >= 0, got {value!r}")
    v = float(value)
    if not math.isfinite(v) or v < 0:
        raise ValueError(f"{name} must be a finite number >= 0, got {value!r}")
    return v


def _positive_float(name: str, value: Any) -> float:
    v = _nonneg_float(name, value)
    if v <= 0:
        raise ValueError(f"{name} must be a finite number > 0, got {value!r}")
    return v


def _tiles_pair(tiles: Any) -> tuple[int, int]:
    if isinstance(tiles, (str, bytes)) or not isinstance(tiles, Sequence) or len(tiles) != 2:
        raise ValueError(f"tiles must be a pair of positive integers, got {tiles!r}")
    return (_positive_int("tiles[0]", tiles[0]), _positive_int("tiles[1]", tiles[1]))


# --------------------------------------------------------------------------- tile coding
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
        object.__setattr__(self, "tiles", _tiles_pair(self.tiles))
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
        wrapped = math.pi - np.remainder(math.pi - th, 2.0 * math.pi)  # into (-pi, pi]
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
        wrapped = math.pi - np.remainder(math.pi - th, 2.0 * math.pi)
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


# --------------------------------------------------------------------------- tabular MDP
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
        a = _positive_int("num_actions", self.num_actions)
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


# --------------------------------------------------------------------------- pendulum MDP
def default_actions(torque: Any, num_actions: int = 9) -> np.ndarray:
    """``num_actions`` evenly spaced torques over ``+-max |torque|`` (0 included if odd).

    Args:
        torque: Observed control torques, any shape.
        num_actions: Number of levels (>= 2).

    Returns:
        ``(num_actions,)`` array.
    """
    n = _positive_int("num_actions", num_actions)
    if n < 2:
        raise ValueError(f"num_actions must be >= 2, got {n}")
    t = np.asarray(torque, dtype=np.float64)
    if t.size == 0 or not np.isfinite(t).all():
        raise ValueError("torque must be a non-empty finite array")
    top = float(np.abs(t).max())
    if top == 0.0:
        top = 1.0
    return np.linspace(-top, top, n)


def _validate_actions(actions: Any) -> np.ndarray:
    a = np.asarray(actions, dtype=np.float64)
    if a.ndim != 1 or a.size < 1 or not np.isfinite(a).all():
        raise ValueError(f"actions must be a non-empty finite 1-D sequence, got {actions!r}")
    if np.unique(a).size != a.size:
        raise ValueError("actions must be distinct")
    return a


def _scalar_body(body: Pendulum) -> Pendulum:
    if not isinstance(body, Pendulum):
        raise ValueError(f"body must be a Pendulum, got {type(body).__name__}")
    if body.batch_size is not None:
        raise ValueError("the MDP needs one body: every Pendulum parameter must be a scalar")
    return body


def _constant_torque_step(
    theta: torch.Tensor,
    omega: torch.Tensor,
    torque: torch.Tensor,
    mgl: float,
    ml2: float,
    theta_min: float,
    dt: float,
) -> tuple[torch.Tensor, torch.Tensor]:
    """One simulator step under an external torque (control + noise), barrier included.

    The equations of :mod:`goalbayes.sim.pendulum`: semi-implicit Euler on
    ``m l^2 theta'' = m g l sin(theta) + torque``; a step that would end strictly inside
    ``[-theta_min, theta_min]`` (wrapped) ends on the bound of the side it came from with
    zero velocity. (Re-implemented rather than imported: the simulator's step is private
    and fuses the controller; ``tests/test_irl.py`` checks the two agree.)
    """
    omega_new = omega + dt * (mgl * torch.sin(theta) + torque) / ml2
    theta_new = theta + dt * omega_new
    wrapped = torch.remainder(theta_new + math.pi, 2.0 * math.pi) - math.pi
    clamped = wrapped.abs() < theta_min
    before = torch.remainder(theta + math.pi, 2.0 * math.pi) - math.pi
    tmin = torch.tensor(theta_min, dtype=theta.dtype)  # a float would make float32 here
    bound = torch.where(before >= 0.0, tmin, -tmin)
    theta_new = torch.where(clamped, theta_new - wrapped + bound, theta_new)
    omega_new = torch.where(clamped, torch.zeros_like(omega_new), omega_new)
    return theta_new, omega_new


def _occupancy_starts(
    tiling: TileCoding,
    occupancy: tuple[Any, Any],
    theta0: torch.Tensor,
    omega0: torch.Tensor,
    gen: torch.Generator,
) -> tuple[torch.Tensor, torch.Tensor, int]:
    """Replace the uniform start states of visited tiles by observed states of that tile.

    Each visited tile gets ``per_tile`` draws, with replacement, from the observed states
    that fall in it (its empirical occupancy); the other rows are returned unchanged.
    """
    try:
        th_obs, om_obs = occupancy
    except (TypeError, ValueError) as exc:
        raise ValueError("occupancy must be a pair (theta, omega) of arrays") from exc
    th_obs = np.asarray(th_obs, dtype=np.float64).ravel()
    om_obs = np.asarray(om_obs, dtype=np.float64).ravel()
    if th_obs.size == 0:
        raise ValueError("occupancy must contain at least one state")
    tile = tiling.index(th_obs, om_obs)  # validates shapes and finiteness
    order = np.argsort(tile, kind="stable")
    counts = np.bincount(tile, minlength=tiling.num_tiles)
    first = np.concatenate([[0], np.cumsum(counts)[:-1]])
    rows = np.flatnonzero(counts)
    per_tile = theta0.shape[1]
    u = torch.rand(rows.size, per_tile, generator=gen, dtype=DTYPE).numpy()
    pick = order[first[rows, None] + np.floor(u * counts[rows, None]).astype(np.int64)]
    theta0, omega0 = theta0.clone(), omega0.clone()
    theta0[rows] = torch.as_tensor(th_obs[pick])
    omega0[rows] = torch.as_tensor(om_obs[pick])
    return theta0, omega0, int(rows.size)


def build_pendulum_mdp(
    body: Pendulum,
    actions: Any,
    *,
    tiling: TileCoding | None = None,
    every: int = 3,
    dt: float = 0.01,
    samples_per_tile: int = 32,
    seed: int = 0,
    occupancy: tuple[Any, Any] | None = None,
    successors: str = "tile",
) -> TabularMDP:
    """The tile-coded pendulum MDP with constant-torque actions and the barrier.

    One MDP step is ``every`` simulator steps of length ``dt`` with the action's torque
    held constant; each step adds the body's torque noise ``N(0, noise_std^2)`` and applies
    the barrier clamp exactly as :mod:`goalbayes.sim.pendulum` does (the same ``_step``).
    ``P(s' | s, a)`` is the fraction of ``samples_per_tile`` states, drawn uniformly in tile
    ``s``, that end in tile ``s'``. All actions of a tile share start states and noise.

    Args:
        body: A scalar :class:`~goalbayes.pendulum.Pendulum` (its ``theta_min`` is the
            barrier, its ``noise_std`` the per-step torque noise).
        actions: ``(A,)`` torque levels.
        tiling: The :class:`TileCoding`; default 64 x 64 over the paper's range.
        every: Simulator steps per MDP step (the observation subsampling), >= 1.
        dt: Simulator step (s), > 0.
        samples_per_tile: Start states per tile (and action), >= 1.
        seed: Seed of the start states and the noise.

    Returns:
        A :class:`TabularMDP` with ``S = tiling.num_tiles`` states and ``A`` actions.

    Raises:
        ValueError: for a batched body, bad actions or non-positive counts.
    """
    body = _scalar_body(body)
    acts = _validate_actions(actions)
    tiling = TileCoding() if tiling is None else tiling
    if not isinstance(tiling, TileCoding):
        raise ValueError(f"tiling must be a TileCoding, got {type(tiling).__name__}")
    every = _positive_int("every", every)
    dt = _positive_float("dt", dt)
    n = _positive_int("samples_per_tile", samples_per_tile)
    if successors not in ("tile", "interpolated"):
        raise ValueError(f"successors must be 'tile' or 'interpolated', got {successors!r}")
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise ValueError(f"seed must be an integer >= 0, got {seed!r}")
    s_count, a_count = tiling.num_tiles, acts.size

    gen = torch.Generator().manual_seed(int(seed))
    theta0, omega0 = tiling.sample_uniform(n, gen)  # (S, n)
    visited = 0
    if occupancy is not None:
        theta0, omega0, visited = _occupancy_starts(tiling, occupancy, theta0, omega0, gen)
    noise = torch.randn(every, s_count, 1, n, generator=gen, dtype=DTYPE)
    m, l_, g = float(body.mass), float(body.length), float(body.gravity)
    mgl, ml2 = m * g * l_, m * l_ * l_
    sigma, tmin = float(body.noise_std), float(body.theta_min)
    torque = torch.as_tensor(acts, dtype=DTYPE)[None, :, None]  # (1, A, 1)
    theta = theta0[:, None, :].expand(s_count, a_count, n)
    omega = omega0[:, None, :].expand(s_count, a_count, n)
    with torch.no_grad():
        for k in range(every):
            theta, omega = _constant_torque_step(
                theta, omega, torque + sigma * noise[k], mgl, ml2, tmin, dt
            )
    rows = np.repeat(np.arange(s_count * a_count), n)
    if successors == "tile":
        cols = tiling.index(theta.numpy(), omega.numpy()).ravel()
        weights = np.full(rows.size, 1.0 / n)
    else:
        cols, w4 = tiling.interpolation_weights(theta.numpy().ravel(), omega.numpy().ravel())
        rows = np.repeat(rows, 4)
        cols, weights = cols.ravel(), w4.ravel() / n
    p = sp.coo_matrix((weights, (rows, cols)), shape=(s_count * a_count, s_count)).tocsr()
    p.sum_duplicates()
    return TabularMDP(
        p,
        a_count,
        action_values=acts,
        tiling=tiling,
        info={
            "estimation": (
                "simulated from states uniform in each tile"
                if occupancy is None
                else "simulated from observed states (visited tiles) / uniform (others)"
            ),
            "tiles_with_observed_starts": int(visited),
            "samples_per_tile": n,
            "every": every,
            "dt": dt,
            "seed": int(seed),
            "body": body.to_dict(),
        },
    )


# --------------------------------------------------------------------------- observations
def _trajectory_arrays(trajectory: Trajectory) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    if not isinstance(trajectory, Trajectory):
        raise ValueError(f"trajectory must be a Trajectory, got {type(trajectory).__name__}")
    if trajectory.batched:
        raise ValueError(
            "trajectory must be unbatched (num_trials, steps); pick one grid point with "
            "trajectory.trial(b, j)"
        )
    th = trajectory.theta.detach().numpy().astype(np.float64)
    om = trajectory.omega.detach().numpy().astype(np.float64)
    tq = trajectory.torque.detach().numpy().astype(np.float64)
    for name, arr in (("theta", th), ("omega", om), ("torque", tq)):
        if arr.ndim != 2:
            raise ValueError(f"trajectory.{name} must have shape (num_trials, steps)")
        if not np.isfinite(arr).all():
            raise ValueError(f"trajectory.{name} contains NaN or inf")
    return th, om, tq


def observed_state_actions(
    trajectory: Trajectory, tiling: TileCoding, actions: Any, *, every: int = 3
) -> tuple[np.ndarray, np.ndarray]:
    """Tiles of the sampled states and the discretised control torque taken from each.

    Sample ``k`` of a trial is the state at simulator step ``k * every``; its action is the
    control torque averaged over steps ``k * every ... (k + 1) * every - 1`` (the torque the
    constant-action MDP holds over that interval), rounded to the nearest level. Only
    samples whose whole interval lies in the record are kept.

    Args:
        trajectory: Unbatched :class:`~goalbayes.pendulum.Trajectory`, ``(num_trials, steps)``.
        tiling: The :class:`TileCoding`.
        actions: ``(A,)`` torque levels.
        every: Subsampling step (>= 1).

    Returns:
        ``(states, action_indices)``, each ``int64`` of shape ``(num_trials, K)`` with
        ``K = steps // every``.
    """
    every = _positive_int("every", every)
    acts = _validate_actions(actions)
    th, om, tq = _trajectory_arrays(trajectory)
    k = th.shape[1] // every
    if k < 1:
        raise ValueError(f"trajectory has {th.shape[1]} steps, fewer than every={every}")
    states = tiling.index(th[:, : k * every : every], om[:, : k * every : every])
    mean_tq = tq[:, : k * every].reshape(th.shape[0], k, every).mean(axis=2)
    act_idx = discretise_actions(mean_tq, acts)
    return states, act_idx


def discretise_actions(torque: Any, actions: Any) -> np.ndarray:
    """Index of the nearest action level for each torque (ties go to the lower level)."""
    acts = _validate_actions(actions)
    t = np.asarray(torque, dtype=np.float64)
    if not np.isfinite(t).all():
        raise ValueError("torque contains NaN or inf")
    order = np.argsort(acts)
    srt = acts[order]
    mid = 0.5 * (srt[1:] + srt[:-1])
    return order[np.searchsorted(mid, t, side="left")].astype(np.int64)


def empirical_visitation(
    states: np.ndarray, num_states: int, horizon: int, stride: int = 1
) -> tuple[np.ndarray, np.ndarray, int]:
    """Feature expectations and initial distribution of windows of sampled states.

    Every trial (row of ``states``) is cut into windows of ``horizon`` consecutive states
    starting at ``0, stride, 2 stride, ...``; windows never cross trials.

    Args:
        states: ``(num_trials, K)`` or ``(K,)`` integer tile indices.
        num_states: ``S``.
        horizon: Window length ``H`` (>= 2).
        stride: Distance between window starts (>= 1).

    Returns:
        ``(visitation, initial, num_windows)``: ``visitation`` ``(S,)`` is the mean count
        of each state per window (sums to ``H``), ``initial`` ``(S,)`` the distribution of
        the windows' first states.
    """
    horizon = _positive_int("horizon", horizon)
    if horizon < 2:
        raise ValueError(f"horizon must be >= 2, got {horizon}")
    stride = _positive_int("stride", stride)
    st = np.atleast_2d(np.asarray(states))
    if st.ndim != 2 or not np.issubdtype(st.dtype, np.integer):
        raise ValueError("states must be an integer array of shape (num_trials, K)")
    if st.size and (st.min() < 0 or st.max() >= num_states):
        raise ValueError(f"states must lie in [0, {num_states})")
    k = st.shape[1]
    if k < horizon:
        raise ValueError(
            f"each trial has {k} sampled states, fewer than horizon={horizon}; use a "
            "shorter horizon or a longer demonstration"
        )
    starts = np.arange(0, k - horizon + 1, stride)
    windows = st[:, starts[:, None] + np.arange(horizon)]  # (trials, W, H)
    n_win = windows.shape[0] * windows.shape[1]
    visitation = np.bincount(windows.ravel(), minlength=num_states) / n_win
    initial = np.bincount(windows[:, :, 0].ravel(), minlength=num_states) / n_win
    return visitation.astype(np.float64), initial.astype(np.float64), int(n_win)


# --------------------------------------------------------------------------- Boltzmann policies
def boltzmann_log_policy(
    mdp: TabularMDP,
    rewards: Any,
    *,
    discount: float = 0.98,
    rationality: float = 1.0,
    action_cost: Any = None,
    tol: float = 1e-8,
    max_iter: int = 20_000,
) -> tuple[np.ndarray, np.ndarray, int]:
    """Log action probabilities of Boltzmann-rational agents, one per reward column.

    Optimal action values by value iteration on the discounted MDP,
    ``Q(s, a) = r(s) - c(a) + discount * sum_s' P(s' | s, a) max_a' Q(s', a')``, then
    ``log pi(a | s) = beta Q(s, a) - log sum_a' exp(beta Q(s, a'))`` with
    ``beta = rationality`` (Ramachandran & Amir 2007). All reward columns are iterated
    together (one sparse-dense product per sweep).

    Args:
        mdp: The :class:`TabularMDP`.
        rewards: ``(S,)`` or ``(S, K)`` finite per-state rewards (``K`` candidate rewards).
        discount: ``gamma`` in ``[0, 1)``.
        rationality: ``beta > 0``.
        action_cost: Optional ``(A,)`` non-negative cost ``c(a)`` of each action per step
            (an effort penalty); default none.
        tol: Stop when the sup-norm change of ``V`` times ``gamma / (1 - gamma)`` (a bound
            on the remaining error of ``Q``) is below ``tol``.
        max_iter: Maximum sweeps.

    Returns:
        ``(log_policy, q, sweeps)``: ``log_policy`` and ``q`` of shape ``(K, S, A)``
        (``K = 1`` for a 1-D ``rewards``), and the number of sweeps done.

    Raises:
        ValueError: for bad shapes, NaN rewards or out-of-range options, and when value
            iteration has not converged within ``max_iter`` sweeps.
    """
    s, a = mdp.num_states, mdp.num_actions
    r = np.asarray(rewards, dtype=np.float64)
    if r.ndim == 1:
        r = r[:, None]
    if r.ndim != 2 or r.shape[0] != s:
        raise ValueError(f"rewards must have shape ({s},) or ({s}, K), got {r.shape}")
    if not np.isfinite(r).all():
        raise ValueError("rewards must be finite (got NaN or inf)")
    gamma = _nonneg_float("discount", discount)
    if gamma >= 1.0:
        raise ValueError(f"discount must be in [0, 1), got {discount!r}")
    beta = _positive_float("rationality", rationality)
    tol = _positive_float("tol", tol)
    max_iter = _positive_int("max_iter", max_iter)
    k = r.shape[1]
    rep = np.repeat(r, a, axis=0)  # (S * A, K): r(s) on every row s * A + a
    if action_cost is not None:
        cost = np.asarray(action_cost, dtype=np.float64)
        if cost.shape != (a,) or not np.isfinite(cost).all() or (cost < 0).any():
            raise ValueError(f"action_cost must be {a} finite values >= 0")
        rep = rep - np.tile(cost, s)[:, None]
    v = r.copy()
    bound = gamma / (1.0 - gamma) if gamma > 0 else 0.0
    sweeps, converged = 0, False
    while not converged and sweeps < max_iter:
        q = rep + gamma * (mdp.transitions @ v)
        v_new = q.reshape(s, a, k).max(axis=1)
        converged = float(np.abs(v_new - v).max()) * bound <= tol
        v = v_new
        sweeps += 1
    if not converged:
        raise ValueError(f"value iteration did not converge in {max_iter} sweeps")
    q3 = np.moveaxis(q.reshape(s, a, k), 2, 0)  # (K, S, A)
    z = beta * q3
    zmax = z.max(axis=2, keepdims=True)
    log_pi = z - (np.log(np.exp(z - zmax).sum(axis=2, keepdims=True)) + zmax)
    return log_pi, q3, sweeps


# --------------------------------------------------------------------------- MaxEnt engine
def _check_vector(name: str, v: Any, size: int) -> np.ndarray:
    arr = np.asarray(v, dtype=np.float64)
    if arr.shape != (size,):
        raise ValueError(f"{name} must have shape ({size},), got {arr.shape}")
    if not np.isfinite(arr).all():
        raise ValueError(f"{name} must be finite (got NaN or inf)")
    return arr


BACKUPS = ("causal", "ziebart2008")


def soft_backward_pass(
    mdp: TabularMDP, reward: Any, horizon: int, *, backup: str = "causal"
) -> tuple[np.ndarray, np.ndarray]:
    """Finite-horizon soft value iteration: the backward pass of MaxEnt IRL, in log space.

    With ``V_{H-1}(s) = r(s)`` and for ``t = H-2, ..., 0``::

        V_t(s)       = log sum_a exp Q_t(s, a),   pi_t(a | s) = exp(Q_t(s, a) - V_t(s))
        "causal":      Q_t(s, a) = r(s) + sum_s' P(s' | s, a) V_{t+1}(s')
        "ziebart2008": Q_t(s, a) = r(s) + log sum_s' P(s' | s, a) exp V_{t+1}(s')

    ``"ziebart2008"`` is Algorithm 1 of Ziebart et al. (2008) (its partition functions
    ``Z = exp V`` kept as logarithms); ``"causal"`` is the maximum-causal-entropy form
    (Ziebart 2010). Both agree when the dynamics are deterministic; with stochastic
    dynamics only the causal form makes ``dV_0 / dr`` the expected visitation of the
    forward pass (so that :func:`maxent_irl` ascends an actual concave objective), and the
    2008 form is optimistic about the noise. Values stay finite for absorbing, unreachable
    and very-low-reward states (the action sum is a shifted log-sum-exp; the 2008
    successor sum uses :meth:`TabularMDP.log_expect_exp`).

    Args:
        mdp: The :class:`TabularMDP`.
        reward: ``(S,)`` finite per-state reward.
        horizon: Number of states per path ``H`` (>= 2).
        backup: ``"causal"`` (default) or ``"ziebart2008"``.

    Returns:
        ``(policy, value0)``: ``policy`` ``(H - 1, S, A)`` time-varying action
        probabilities (rows sum to 1; ``policy[t]`` acts on the state at time ``t``),
        ``value0`` ``(S,)`` the soft value ``V_0``.
    """
    horizon = _positive_int("horizon", horizon)
    if horizon < 2:
        raise ValueError(f"horizon must be >= 2, got {horizon}")
    if backup not in BACKUPS:
        raise ValueError(f"backup must be one of {BACKUPS}, got {backup!r}")
    s, a = mdp.num_states, mdp.num_actions
    r = _check_vector("reward", reward, s)
    policy = np.empty((horizon - 1, s, a))
    v = r.copy()
    p = mdp.transitions
    for t in range(horizon - 2, -1, -1):
        nxt = p @ v if backup == "causal" else mdp.log_expect_exp(v)
        q = r[:, None] + nxt.reshape(s, a)
        qmax = q.max(axis=1, keepdims=True)
        e = np.exp(q - qmax)
        z = e.sum(axis=1, keepdims=True)
        policy[t] = e / z
        v = (np.log(z) + qmax)[:, 0]
    return policy, v


def forward_visitation(mdp: TabularMDP, policy: np.ndarray, initial: Any) -> np.ndarray:
    """Expected state-visitation counts of the time-varying policy (the forward pass).

    ``D_0 = initial``, ``D_{t+1}(s') = sum_{s, a} D_t(s) pi_t(a | s) P(s' | s, a)``.

    Args:
        mdp: The :class:`TabularMDP`.
        policy: ``(H - 1, S, A)`` from :func:`soft_backward_pass`.
        initial: ``(S,)`` initial-state distribution.

    Returns:
        ``(S,)`` ``sum_{t < H} D_t``; sums to ``H * sum(initial)``.
    """
    s = mdp.num_states
    d = _check_vector("initial", initial, s)
    pol = np.asarray(policy, dtype=np.float64)
    if pol.ndim != 3 or pol.shape[1:] != (s, mdp.num_actions):
        raise ValueError(f"policy must have shape (H - 1, {s}, {mdp.num_actions})")
    total = d.copy()
    pt = mdp.transposed
    for t in range(pol.shape[0]):
        d = pt @ (d[:, None] * pol[t]).ravel()
        total += d
    return total


@dataclass(frozen=True, eq=False)
class MaxEntResult:
    """Output of :func:`maxent_irl`.

    Attributes:
        reward: ``(S,)`` fitted per-state reward (mean 0 when started from 0).
        expected_visitation: ``(S,)`` expected counts per path under ``reward``.
        empirical_visitation: ``(S,)`` the target feature expectations (counts per path).
        residual: ``|g|_1`` with ``g = (f_emp - E_r[f]) / H - l2 r`` the gradient of the
            per-step objective, at the returned reward (the convergence criterion).
        feature_mismatch: ``|f_emp - E_r[f]|_1 / H``, the L1 distance between the
            empirical and expected state-visitation frequencies (``= residual`` if
            ``l2 = 0``; ``2 x`` total variation).
        tol: The tolerance on ``residual``.
        converged: ``residual <= tol``.
        n_iter: Optimiser iterations (L-BFGS iterations or gradient steps).
        n_evals: Backward + forward passes computed.
        history: ``(n_evals,)`` residual of every evaluation.
        seconds: Wall time of the fit.
        method: ``"lbfgs"`` or ``"gradient"``.
        backup: ``"causal"`` or ``"ziebart2008"``.
        horizon: ``H``.
        l2: The per-step Gaussian-prior precision.
        objective: The per-step objective ``J(r)`` at the returned reward.
    """

    reward: np.ndarray
    expected_visitation: np.ndarray
    empirical_visitation: np.ndarray
    residual: float
    feature_mismatch: float
    tol: float
    converged: bool
    n_iter: int
    n_evals: int
    history: np.ndarray
    seconds: float
    method: str
    backup: str
    horizon: int
    l2: float
    objective: float


def maxent_irl(
    mdp: TabularMDP,
    initial: Any,
    visitation: Any,
    *,
    horizon: int,
    l2: float = 0.0,
    tol: float = 1e-3,
    max_iter: int = 500,
    method: str = "lbfgs",
    learning_rate: float = 1.0,
    reward0: Any = None,
    backup: str = "causal",
) -> MaxEntResult:
    """Fit tile-indicator rewards so that expected and empirical visitations match.

    Maximises the per-step objective (the MaxEnt log-likelihood of paths of ``H`` states,
    divided by ``H``, with a Gaussian prior on the reward)::

        J(r) = (r . f_emp - sum_s D0(s) V_0(s)) / H - l2 / 2 |r|^2,
        g    = dJ / dr = (f_emp - E_r[f]) / H - l2 r,

    which is concave for the causal backup. Stops as soon as ``|g|_1 <= tol``. With
    ``l2 = 0`` this is exact feature matching, ``|f_emp - E_r[f]|_1 / H <= tol``, which is
    reachable only if ``f_emp`` is a visitation the MDP can produce from ``D0`` (true for
    expectations generated by the MDP itself; a discretised continuous system's
    demonstration generally is *not* exactly reproducible, the objective is then unbounded
    and the reward diverges without NaN). ``l2 > 0`` gives the bounded MAP reward, at which
    the frequency mismatch is ``l2 |r|_1`` (reported as ``feature_mismatch``).

    Args:
        mdp: The :class:`TabularMDP`.
        initial: ``(S,)`` initial-state distribution (sums to 1).
        visitation: ``(S,)`` empirical feature expectations (mean counts per path, sum H).
        horizon: ``H``, states per path (>= 2).
        l2: Per-step Gaussian-prior precision on the reward (>= 0; 0: feature matching).
        tol: Convergence tolerance on ``|g|_1`` (> 0).
        max_iter: Maximum optimiser iterations (>= 1).
        method: ``"lbfgs"`` (scipy L-BFGS-B on ``-J``) or ``"gradient"`` (fixed-step ascent
            ``r += learning_rate * g``, the update of Ziebart et al. 2008).
        learning_rate: Step of ``"gradient"`` (> 0). The curvature of ``J`` grows with the
            visitation frequencies, so the stable step is problem-dependent (5 works on
            the 4 x 4 gridworld of the tests); L-BFGS needs no step size.
        reward0: ``(S,)`` starting reward (default zeros).
        backup: ``"causal"`` or ``"ziebart2008"`` (see :func:`soft_backward_pass`); under
            stochastic dynamics the 2008 backup's visitation is not the gradient of its
            objective, so it needs ``method="gradient"``.

    Returns:
        A :class:`MaxEntResult`.

    Raises:
        ValueError: for bad shapes, NaNs, a non-distribution ``initial``, ``visitation``
            not summing to ``H``, or bad options.
    """
    s = mdp.num_states
    horizon = _positive_int("horizon", horizon)
    if horizon < 2:
        raise ValueError(f"horizon must be >= 2, got {horizon}")
    d0 = _check_vector("initial", initial, s)
    f_emp = _check_vector("visitation", visitation, s)
    if (d0 < 0).any() or abs(d0.sum() - 1.0) > 1e-8:
        raise ValueError("initial must be a probability distribution (>= 0, sums to 1)")
    if (f_emp < 0).any() or abs(f_emp.sum() - horizon) > 1e-6 * horizon:
        raise ValueError(f"visitation must be >= 0 and sum to horizon={horizon}")
    l2 = _nonneg_float("l2", l2)
    tol = _positive_float("tol", tol)
    max_iter = _positive_int("max_iter", max_iter)
    learning_rate = _positive_float("learning_rate", learning_rate)
    if method not in ("lbfgs", "gradient"):
        raise ValueError(f"method must be 'lbfgs' or 'gradient', got {method!r}")
    if backup not in BACKUPS:
        raise ValueError(f"backup must be one of {BACKUPS}, got {backup!r}")
    if backup == "ziebart2008" and method == "lbfgs":
        raise ValueError("backup='ziebart2008' needs method='gradient' (no exact objective)")
    r0 = np.zeros(s) if reward0 is None else _check_vector("reward0", reward0, s)

    start = time.perf_counter()
    history: list[float] = []
    cache: dict[str, Any] = {}

    def evaluate(r: np.ndarray) -> None:
        policy, v0 = soft_backward_pass(mdp, r, horizon, backup=backup)
        expected = forward_visitation(mdp, policy, d0)
        diff = (f_emp - expected) / horizon
        grad = diff - l2 * r
        obj = float((r @ f_emp - d0 @ v0) / horizon - 0.5 * l2 * (r @ r))
        res = float(np.abs(grad).sum())
        history.append(res)
        cache.update(
            x=r.copy(),
            grad=grad,
            expected=expected,
            obj=obj,
            res=res,
            mismatch=float(np.abs(diff).sum()),
        )

    n_iter = 0
    r = r0.copy()
    evaluate(r)
    if method == "gradient":
        while cache["res"] > tol and n_iter < max_iter:
            r = r + learning_rate * cache["grad"]
            n_iter += 1
            evaluate(r)
    elif cache["res"] > tol:

        def fun(x: np.ndarray) -> tuple[float, np.ndarray]:
            evaluate(np.asarray(x, dtype=np.float64))
            return -cache["obj"], -cache["grad"]

        def callback(intermediate_result: scipy.optimize.OptimizeResult) -> None:
            nonlocal n_iter
            n_iter += 1
            x = np.asarray(intermediate_result.x, dtype=np.float64)
            if not np.array_equal(cache["x"], x):
                evaluate(x)
            if cache["res"] <= tol:
                raise StopIteration

        out = scipy.optimize.minimize(
            fun,
            r0,
            jac=True,
            method="L-BFGS-B",
            callback=callback,
            options={"maxiter": max_iter, "gtol": 0.0, "ftol": 0.0, "maxcor": 20},
        )
        r = np.asarray(out.x, dtype=np.float64)
        if not np.array_equal(r, cache["x"]):
            evaluate(r)

    return MaxEntResult(
        reward=cache["x"],
        expected_visitation=cache["expected"],
        empirical_visitation=f_emp,
        residual=cache["res"],
        feature_mismatch=cache["mismatch"],
        tol=tol,
        converged=bool(cache["res"] <= tol),
        n_iter=n_iter,
        n_evals=len(history),
        history=np.asarray(history),
        seconds=time.perf_counter() - start,
        method=method,
        backup=backup,
        horizon=horizon,
        l2=l2,
        objective=cache["obj"],
    )


# --------------------------------------------------------------------------- entry point
@dataclass(frozen=True, eq=False)
class IRLResult:
    """MaxEnt IRL reward on the pendulum's tiles (output of :func:`fit_maxent_irl`).

    Attributes:
        reward: ``(n_angle, n_velocity)`` fitted reward (rows: angle tiles, columns:
            velocity tiles), mean 0; tiles the model never reaches keep 0.
        angle_edges: ``(n_angle + 1,)`` angle tile edges.
        velocity_edges: ``(n_velocity + 1,)`` velocity tile edges.
        converged: ``residual <= tol`` (the gradient of the regularised objective; with
            ``l2 = 0`` the visitation frequencies match within ``tol``).
        n_iter: Optimiser iterations.
        residual: ``|(f_emp - E[f]) / H - l2 r|_1`` at the end.
        feature_mismatch: ``|f_emp - E[f]|_1 / H``, L1 distance of the empirical and
            expected visitation frequencies.
        tol: Tolerance used.
        empirical_frequency: ``(n_angle, n_velocity)`` empirical visitation frequency
            (sums to 1).
        expected_frequency: ``(n_angle, n_velocity)`` the fitted model's (sums to 1).
        actions: ``(A,)`` torque levels of the MDP.
        horizon: States per window.
        num_windows: Number of windows in the empirical expectations.
        mdp: The :class:`TabularMDP` used.
        fit: The underlying :class:`MaxEntResult`.
        seconds: Wall time of the whole call (MDP construction included).
    """

    reward: np.ndarray
    angle_edges: np.ndarray
    velocity_edges: np.ndarray
    converged: bool
    n_iter: int
    residual: float
    feature_mismatch: float
    tol: float
    empirical_frequency: np.ndarray
    expected_frequency: np.ndarray
    actions: np.ndarray
    horizon: int
    num_windows: int
    mdp: TabularMDP
    fit: MaxEntResult
    seconds: float

    @property
    def tiling(self) -> TileCoding:
        """The :class:`TileCoding` of the reward."""
        assert self.mdp.tiling is not None
        return self.mdp.tiling

    def describe_tile(self, i: int, j: int) -> dict[str, Any]:
        """Index, centre, edges and reward of tile ``(i, j)`` (angle, velocity)."""
        ae, ve = self.angle_edges, self.velocity_edges
        return {
            "tile": (int(i), int(j)),
            "angle": float(0.5 * (ae[i] + ae[i + 1])),
            "velocity": float(0.5 * (ve[j] + ve[j + 1])),
            "angle_interval": (float(ae[i]), float(ae[i + 1])),
            "velocity_interval": (float(ve[j]), float(ve[j + 1])),
            "reward": float(self.reward[i, j]),
        }

    def top_tiles(self, k: int = 1) -> list[dict[str, Any]]:
        """The ``k`` highest-reward tiles, best first (see :meth:`describe_tile`)."""
        k = _positive_int("k", k)
        order = np.argsort(-self.reward.ravel(), kind="stable")[:k]
        return [self.describe_tile(*divmod(int(f), self.reward.shape[1])) for f in order]

    def argmax(self) -> dict[str, Any]:
        """The highest-reward tile (see :meth:`describe_tile`)."""
        return self.top_tiles(1)[0]

    def reward_at(self, theta: float, omega: float) -> float:
        """Reward of the tile containing ``(theta, omega)``."""
        i, j = self.tiling.tile_of(theta, omega)
        return float(self.reward[i, j])

    def rank_of(self, theta: float, omega: float) -> dict[str, Any]:
        """Rank by reward of the tile containing ``(theta, omega)`` (1 = highest).

        Ties share the best rank, ``rank = 1 + #{tiles with strictly higher reward}``;
        ``ties`` counts the other tiles with exactly the same reward (e.g. the tiles the
        model never reaches, which all keep the starting reward 0).
        """
        i, j = self.tiling.tile_of(theta, omega)
        v = self.reward[i, j]
        return {
            **self.describe_tile(i, j),
            "rank": int((self.reward > v).sum()) + 1,
            "ties": int((self.reward == v).sum()) - 1,
            "num_tiles": int(self.reward.size),
        }


START_STATES = ("occupancy", "uniform")


def demonstration_mdp(
    trajectory: Trajectory,
    *,
    tiles: tuple[int, int] = (64, 64),
    every: int = 3,
    actions: Any = None,
    num_actions: int = 9,
    samples_per_tile: int = 32,
    start_states: str = "uniform",
    seed: int = 0,
) -> TabularMDP:
    """The tabular pendulum MDP of a demonstration's body (see :func:`build_pendulum_mdp`).

    Actions default to ``num_actions`` torques spanning the demonstration's observed
    control torques; ``start_states="occupancy"`` samples transitions from the
    demonstration's own states instead of uniformly inside each tile.
    """
    th, om, tq = _trajectory_arrays(trajectory)
    acts = default_actions(tq, num_actions) if actions is None else _validate_actions(actions)
    return build_pendulum_mdp(
        trajectory.body,
        acts,
        tiling=TileCoding(_tiles_pair(tiles)),
        every=every,
        dt=trajectory.dt,
        samples_per_tile=samples_per_tile,
        seed=seed,
        occupancy=(th, om) if start_states == "occupancy" else None,
    )


def fit_maxent_irl(
    trajectory: Trajectory,
    *,
    tiles: tuple[int, int] = (64, 64),
    every: int = 3,
    horizon: int = 60,
    stride: int = 1,
    actions: Any = None,
    num_actions: int = 9,
    samples_per_tile: int = 32,
    start_states: str = "uniform",
    l2: float = 1e-4,
    tol: float = 1e-3,
    max_iter: int = 500,
    method: str = "lbfgs",
    backup: str = "causal",
    seed: int = 0,
    mdp: TabularMDP | None = None,
) -> IRLResult:
    """MaxEnt IRL reward of a pendulum demonstration on tile-indicator features (Fig. 13).

    Builds the tile MDP of the demonstration's body (:func:`build_pendulum_mdp`), cuts the
    sampled state sequence into windows (:func:`empirical_visitation`) and fits the
    reward (:func:`maxent_irl`).

    Args:
        trajectory: Unbatched demonstration ``(num_trials, steps)`` (transient already
            dropped); its ``body`` defines the MDP's dynamics and barrier, ``dt`` its step.
        tiles: ``(n_angle, n_velocity)`` tiles over ``(-pi, pi] x (-2 pi, 2 pi]``.
        every: Observe every ``every``-th simulator step; one MDP step = ``every * dt``.
        horizon: States per window (path length of the MaxEnt model), >= 2. The default
            60 (1.8 s at dt = 0.01, every = 3) spans about one swing between the bounds.
        stride: Sampled states between window starts (1: every window).
        actions: ``(A,)`` torque levels; default :func:`default_actions` of the
            demonstration's control torque with ``num_actions`` levels.
        num_actions: Number of levels when ``actions`` is None.
        samples_per_tile: Simulated start states per tile for the transitions.
        start_states: ``"uniform"`` (default): transitions simulated from states drawn
            uniformly inside every tile, a model of the body alone; ``"occupancy"``: in the
            tiles the demonstration visits, from its own states there (every simulator
            step), which makes the dynamics model depend on the demonstrator.
        l2: Per-step Gaussian-prior precision on the reward (0: pure feature matching,
            which diverges on a demonstration the tile MDP cannot reproduce exactly).
        tol: Tolerance on the gradient ``|(f_emp - E[f]) / H - l2 r|_1``.
        max_iter: Maximum optimiser iterations.
        method: ``"lbfgs"`` or ``"gradient"`` (see :func:`maxent_irl`).
        backup: ``"causal"`` or ``"ziebart2008"`` (see :func:`soft_backward_pass`).
        seed: Seed of the MDP's simulated transitions.
        mdp: A prebuilt :class:`TabularMDP` (with ``tiling``) to reuse; then ``actions``,
            ``samples_per_tile``, ``start_states`` and ``seed`` are not used.

    Returns:
        An :class:`IRLResult` with ``.reward`` of shape ``tiles`` (angle x velocity).

    Raises:
        ValueError: for a batched or non-finite trajectory, tiles that are not two positive
            integers, ``every < 1``, a demonstration shorter than ``horizon`` samples, or
            bad options.
    """
    start = time.perf_counter()
    tiles = _tiles_pair(tiles)
    every = _positive_int("every", every)
    if start_states not in START_STATES:
        raise ValueError(f"start_states must be one of {START_STATES}, got {start_states!r}")
    th, om, tq = _trajectory_arrays(trajectory)
    if mdp is None:
        mdp = demonstration_mdp(
            trajectory,
            tiles=tiles,
            every=every,
            actions=actions,
            num_actions=num_actions,
            samples_per_tile=samples_per_tile,
            start_states=start_states,
            seed=seed,
        )
    elif not isinstance(mdp, TabularMDP) or mdp.tiling is None:
        raise ValueError("mdp must be a TabularMDP with a tiling")
    elif mdp.tiling.tiles != tiles:
        raise ValueError(f"mdp has tiles {mdp.tiling.tiles}, but tiles={tiles}")
    tiling = mdp.tiling
    states = tiling.index(th[:, ::every], om[:, ::every])
    f_emp, d0, n_win = empirical_visitation(states, tiling.num_tiles, horizon, stride)
    fit = maxent_irl(
        mdp,
        d0,
        f_emp,
        horizon=horizon,
        l2=l2,
        tol=tol,
        max_iter=max_iter,
        method=method,
        backup=backup,
    )
    shape = tiling.tiles
    return IRLResult(
        reward=fit.reward.reshape(shape),
        angle_edges=tiling.angle_edges,
        velocity_edges=tiling.velocity_edges,
        converged=fit.converged,
        n_iter=fit.n_iter,
        residual=fit.residual,
        feature_mismatch=fit.feature_mismatch,
        tol=fit.tol,
        empirical_frequency=(f_emp / horizon).reshape(shape),
        expected_frequency=(fit.expected_visitation / horizon).reshape(shape),
        actions=np.asarray(mdp.action_values) if mdp.action_values is not None else np.array([]),
        horizon=horizon,
        num_windows=n_win,
        mdp=mdp,
        fit=fit,
        seconds=time.perf_counter() - start,
    )
