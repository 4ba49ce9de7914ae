"""Maximum-entropy inverse reinforcement learning on a tile-coded pendulum (paper section 4.4).

The paper's IRL baseline (Fig. 13) discretises the pendulum's state
``(theta, omega) in (-pi, pi] x (-2 pi, 2 pi]`` into 64 x 64 equal tiles, samples the
observed state sequence every 3 simulator steps, and fits a reward with the MaxEnt IRL of
Ziebart et al. (2008). Being a frequency-matching method, it puts the highest reward on
the most visited tiles: for the goal-failed demonstrator those where the pendulum rests at
the bounds of the infeasible region, ``(+-theta_min, 0)``, and none at the unobserved goal.

The pipeline, one module each (docs/science.md §5, Fig. 13):

* :mod:`goalbayes.irl.tiles` -- :class:`TileCoding`, the state discretisation;
* :mod:`goalbayes.irl.mdp` -- :class:`TabularMDP`, a finite MDP;
* :mod:`goalbayes.irl.pendulum_mdp` -- the pendulum MDP built from the simulator's step;
* :mod:`goalbayes.irl.observations` -- a demonstration as tile visits;
* :mod:`goalbayes.irl.policy` -- Boltzmann policies and the soft backward/forward passes;
* this module -- :func:`maxent_irl` on any :class:`TabularMDP` with tile-indicator (one
  weight per state) rewards, and :func:`fit_maxent_irl`, the entry point on a
  :class:`~goalbayes.sim.Trajectory`.

Design choices (see ``notes/irl_report.md`` for the measurements behind them):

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

import time
from dataclasses import dataclass
from typing import Any

import numpy as np
import scipy.optimize

from goalbayes._validation import check_choice, check_int, check_real
from goalbayes.irl.mdp import TabularMDP
from goalbayes.irl.observations import empirical_visitation, trajectory_arrays
from goalbayes.irl.pendulum_mdp import START_STATES, demonstration_mdp
from goalbayes.irl.policy import BACKUPS, check_vector, forward_visitation, soft_backward_pass
from goalbayes.irl.tiles import TileCoding
from goalbayes.sim import Trajectory

__all__ = ["START_STATES", "IRLResult", "MaxEntResult", "fit_maxent_irl", "maxent_irl"]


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
    horizon = check_int("horizon", horizon, min=2)
    d0 = check_vector("initial", initial, s)
    f_emp = check_vector("visitation", visitation, s)
    if (d0 < 0).any() or abs(d0.sum() - 1.0) > 1e-8:
        raise ValueError("initial must be a probability distribution (>= 0, sums to 1)")
    if (f_emp < 0).any() or abs(f_emp.sum() - horizon) > 1e-6 * horizon:
        raise ValueError(f"visitation must be >= 0 and sum to horizon={horizon}")
    l2 = check_real("l2", l2, min=0.0)
    tol = check_real("tol", tol, min=0.0, closed="neither")
    max_iter = check_int("max_iter", max_iter, min=1)
    learning_rate = check_real("learning_rate", learning_rate, min=0.0, closed="neither")
    check_choice("method", method, ("lbfgs", "gradient"))
    check_choice("backup", backup, BACKUPS)
    if backup == "ziebart2008" and method == "lbfgs":
        raise ValueError("backup='ziebart2008' needs method='gradient' (no exact objective)")
    r0 = np.zeros(s) if reward0 is None else check_vector("reward0", reward0, s)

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
        k = check_int("k", k, min=1)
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
    every = check_int("every", every, min=1)
    mdp = demonstration_mdp(
        trajectory,
        tiles=tiles,
        every=every,
        actions=actions,
        num_actions=num_actions,
        samples_per_tile=samples_per_tile,
        start_states=start_states,
        seed=seed,
        mdp=mdp,
    )
    th, om, _ = trajectory_arrays(trajectory)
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
