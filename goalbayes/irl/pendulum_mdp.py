"""The tile-coded pendulum MDP, built from the simulator's own step (docs/science.md §5).

Actions are discretised constant torques, each held for ``every`` simulator steps;
transitions are estimated by simulating, with the step rule of
:mod:`goalbayes.sim.dynamics` (barrier included, the very function the simulator uses),
from states drawn uniformly inside each tile.

Design choice (see ``notes/irl_report.md`` for the measurements behind it): transitions
are estimated by *simulation from states drawn uniformly inside each tile*, not from the
observed transitions: the demonstration visits only part of the state space and shows
one (the demonstrator's) action per state, whereas MaxEnt IRL needs ``P(s' | s, a)`` for
every state and every action; IRL assumes known dynamics, and we have the simulator. The
body's torque noise is simulated, so transitions are stochastic, and every action of a
tile shares the start states and noise (common random numbers). Uniform start states
make the MDP a model of the body alone; the option ``start_states="occupancy"`` uses the
demonstration's own states in the tiles it visits (the aggregation weights of state
aggregation), which reproduces the demonstrated flow much better but lets the
demonstrator's behaviour into the dynamics model.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import scipy.sparse as sp
import torch

from goalbayes._validation import check_choice, check_int, check_real
from goalbayes.irl.mdp import TabularMDP
from goalbayes.irl.observations import trajectory_arrays, validate_actions
from goalbayes.irl.tiles import TileCoding, tiles_pair
from goalbayes.sim import DTYPE, Pendulum, Trajectory, ZeroController
from goalbayes.sim.dynamics import step, step_constants

__all__ = ["START_STATES", "build_pendulum_mdp", "default_actions", "demonstration_mdp"]


def default_actions(torque: Any, num_actions: int = 9) -> np.ndarray:
    """``num_actions`` evenly spaced torques over ``+-max |torque|`` (0 included if odd).

    Args:
        torque: Observed control torques, any shape.
        num_actions: Number of levels (>= 2).

    Returns:
        ``(num_actions,)`` array.
    """
    n = check_int("num_actions", num_actions, min=2)
    t = np.asarray(torque, dtype=np.float64)
    if t.size == 0 or not np.isfinite(t).all():
        raise ValueError("torque must be a non-empty finite array")
    top = float(np.abs(t).max())
    if top == 0.0:
        top = 1.0
    return np.linspace(-top, top, n)


def _scalar_body(body: Pendulum) -> Pendulum:
    if not isinstance(body, Pendulum):
        raise ValueError(f"body must be a Pendulum, got {type(body).__name__}")
    if body.batch_size is not None:
        raise ValueError("the MDP needs one body: every Pendulum parameter must be a scalar")
    return body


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
    the barrier clamp with the simulator's own step (:func:`goalbayes.sim.dynamics.step`).
    ``P(s' | s, a)`` is the fraction of ``samples_per_tile`` states, drawn uniformly in tile
    ``s``, that end in tile ``s'``. All actions of a tile share start states and noise.

    Args:
        body: A scalar :class:`~goalbayes.sim.Pendulum` (its ``theta_min`` is the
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
    acts = validate_actions(actions)
    tiling = TileCoding() if tiling is None else tiling
    if not isinstance(tiling, TileCoding):
        raise ValueError(f"tiling must be a TileCoding, got {type(tiling).__name__}")
    every = check_int("every", every, min=1)
    dt = check_real("dt", dt, min=0.0, closed="neither")
    n = check_int("samples_per_tile", samples_per_tile, min=1)
    check_choice("successors", successors, ("tile", "interpolated"))
    seed = check_int("seed", seed, min=0)
    s_count, a_count = tiling.num_tiles, acts.size

    gen = torch.Generator().manual_seed(int(seed))
    theta0, omega0 = tiling.sample_uniform(n, gen)  # (S, n)
    visited = 0
    if occupancy is not None:
        theta0, omega0, visited = _occupancy_starts(tiling, occupancy, theta0, omega0, gen)
    noise = torch.randn(every, s_count, 1, n, generator=gen, dtype=DTYPE)
    constants = step_constants(body, ZeroController()).step_args()  # (1, 1) each
    sigma = float(body.noise_std)
    torque = torch.as_tensor(acts, dtype=DTYPE)[None, :, None]  # (1, A, 1)
    theta = theta0[:, None, :].expand(s_count, a_count, n)
    omega = omega0[:, None, :].expand(s_count, a_count, n)
    with torch.no_grad():
        for k in range(every):  # the action's torque plus the noise is the step's eps
            eps = torque + sigma * noise[k]
            theta, omega, _, _ = step(theta, omega, torch.cos(theta), eps, *constants, dt)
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


#: How the transitions' start states are drawn (see :func:`demonstration_mdp`).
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
    mdp: TabularMDP | None = None,
) -> TabularMDP:
    """The tabular pendulum MDP of a demonstration's body (see :func:`build_pendulum_mdp`).

    Actions default to ``num_actions`` torques spanning the demonstration's observed
    control torques; ``start_states="occupancy"`` samples transitions from the
    demonstration's own states instead of uniformly inside each tile.

    Args:
        trajectory: Unbatched demonstration ``(num_trials, steps)``.
        tiles, every, actions, num_actions, samples_per_tile, seed: As in
            :func:`build_pendulum_mdp` (``tiles`` are the :class:`TileCoding`'s).
        start_states: One of :data:`START_STATES`.
        mdp: A prebuilt MDP to reuse: returned after checking that it has a tiling of
            ``tiles``; ``actions``, ``samples_per_tile``, ``start_states`` and ``seed``
            are then not used.

    Returns:
        The :class:`TabularMDP`.
    """
    tiles = tiles_pair(tiles)
    check_choice("start_states", start_states, START_STATES)
    th, om, tq = trajectory_arrays(trajectory)
    if mdp is not None:
        if not isinstance(mdp, TabularMDP) or mdp.tiling is None:
            raise ValueError("mdp must be a TabularMDP with a tiling")
        if mdp.tiling.tiles != tiles:
            raise ValueError(f"mdp has tiles {mdp.tiling.tiles}, but tiles={tiles}")
        return mdp
    acts = default_actions(tq, num_actions) if actions is None else validate_actions(actions)
    return build_pendulum_mdp(
        trajectory.body,
        acts,
        tiling=TileCoding(tiles),
        every=every,
        dt=trajectory.dt,
        samples_per_tile=samples_per_tile,
        seed=seed,
        occupancy=(th, om) if start_states == "occupancy" else None,
    )
