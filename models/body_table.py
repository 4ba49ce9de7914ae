"""The DoF goal model's likelihood table for any body of the Body protocol (docs/design.md §1).

:func:`build_body_table` is :func:`goalbayes.models.goal_table.build_likelihood_table` written
against :class:`goalbayes.sim.Body` instead of the pendulum: the same observation model
(docs/science.md §4.2-4.3; the module docstring of :mod:`goalbayes.models.goal_table`), built
from what the protocol offers:

* the demonstration's observed positions (:meth:`Body.positions`) fit the
  :class:`~goalbayes.symbols.likelihood.DoFLikelihood` (one :class:`MethodConfig`);
* the demonstration is cut into its movement cycles (:func:`cycle_starts`: the body's optional
  ``cycle_starts`` member, the pendulum's bottom passages), each cycle one observation ``H_n``;
* the candidates are one batched, common-random-numbers call of :meth:`Body.simulate` over the
  goal grid (default :meth:`Body.default_goals`), symbolised by the demonstration's mixture;
* the concentrations come from the table's dispersion model
  (:func:`~goalbayes.models.goal_table.chain_concentration`: by default the variance
  inflation and kernel average over G, ``dispersion="estimated"`` the estimated model),
  within each side of the feasibility boundary that :meth:`Body.is_infeasible` draws.

The result is a :class:`~goalbayes.models.goal_table.LikelihoodTable` over the one axis
``"G"`` (the body's goal parameter, whatever its :attr:`Body.goal_name`), which the Pyro
programs of :mod:`goalbayes.models.goal` enter unchanged. For
:class:`~goalbayes.sim.PendulumBody` the table equals the pendulum builder's (same
concentrations and log-likelihoods; tests/unit/models/test_body_table.py).

Pure: no I/O.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
import torch

from goalbayes.features import bottom_passages
from goalbayes.models.goal_table import (
    LikelihoodTable,
    assemble_table,
    check_candidate_length,
    matched_duration,
    resolve_method,
)
from goalbayes.models.other_body import imitate_body
from goalbayes.sim import Body, PendulumBody, Trajectory, one_trial
from goalbayes.symbols.likelihood import DoFLikelihood
from goalbayes.symbols.method import MethodConfig
from goalbayes.symbols.transitions import transition_counts

__all__ = [
    "build_body_table",
    "cycle_observations",
    "cycle_starts",
    "feasibility_boundary",
    "one_movement",
]

DTYPE = torch.float64


def one_movement(traj: Any, trial: int | None = None, *, what: str = "demonstration") -> Any:
    """One trial of any body's trajectory (a pendulum :class:`Trajectory`: :func:`one_trial`).

    Args:
        traj: A trajectory with ``batch_shape`` (and ``trial(*index)`` to pick a trial).
        trial: Flat index of the trial in the batch; None accepts only a one-trial,
            unbatched trajectory.
        what: How the trajectory is named in the error message.

    Raises:
        ValueError: for several trials and no ``trial``, or ``trial`` out of range.
    """
    if isinstance(traj, Trajectory):
        return one_trial(traj, trial, what=what)
    shape = tuple(getattr(traj, "batch_shape", ()))
    count = int(np.prod(shape)) if shape else 1
    if trial is None:
        if count == 1 and len(shape) <= 1:
            return traj
        raise ValueError(
            f"{what} holds {count} trials (batch shape {shape}); pass trial=N (0 <= N < {count})"
        )
    if not 0 <= int(trial) < count:
        raise ValueError(f"trial must be in [0, {count}), got {trial}")
    return traj.trial(*(int(i) for i in np.unravel_index(int(trial), shape)))


def cycle_starts(body: Any, traj: Any) -> np.ndarray:
    """The samples at which a one-trial trajectory starts a new movement cycle.

    The body's optional ``cycle_starts(traj)`` member (:mod:`goalbayes.sim.protocol`); for a
    pendulum :class:`Trajectory` the bottom passages
    (:func:`goalbayes.features.bottom_passages`: a swing runs from one to the next).

    Returns:
        Sorted ``(n,)`` int64 sample indices; empty when the body declares no cycles.
    """
    member = getattr(body, "cycle_starts", None)
    if member is not None:
        starts = np.asarray(member(traj), dtype=np.int64).reshape(-1)
    elif isinstance(traj, Trajectory):
        starts = bottom_passages(traj.theta.reshape(-1).numpy()).astype(np.int64)
    else:
        starts = np.zeros(0, dtype=np.int64)
    if starts.size > 1 and np.any(np.diff(starts) <= 0):
        raise ValueError(f"the cycle starts of {type(body).__name__} must be increasing")
    return starts


def cycle_observations(likelihood: DoFLikelihood, starts: np.ndarray) -> np.ndarray:
    """Transition counts of each complete cycle of the (one-movement) demonstration.

    Args:
        likelihood: Fitted on the demonstration.
        starts: ``(n,)`` cycle starts (:func:`cycle_starts`); symbol ``i`` belongs to sample
            ``i`` (the start of its embedding window), the partial first and last cycles are
            dropped. Empty: the whole demonstration is one observation.

    Returns:
        ``(n_obs, M, M)`` int counts.

    Raises:
        ValueError: if the cycle starts leave fewer than two complete cycles.
    """
    symbols, m = likelihood.demo_symbols[0], likelihood.n_symbols
    if len(starts) == 0:
        return transition_counts(symbols, m)[None]
    edges = starts[(starts > 0) & (starts < len(symbols))]
    segments = [s for s in np.split(symbols, edges)[1:-1] if len(s) >= 2]
    if len(segments) < 2:
        raise ValueError(
            f"the demonstration has {len(segments)} complete cycle(s); at least 2 are needed"
        )
    return np.stack([transition_counts(s, m) for s in segments])


def feasibility_boundary(goals: np.ndarray, infeasible: np.ndarray) -> float:
    """A value between the two sides of the grid that :meth:`Body.is_infeasible` splits.

    :func:`~goalbayes.models.goal_table.smooth_over_goals` pools counts within the sides
    ``G < boundary`` and ``G >= boundary``; this is the midpoint between the last goal before
    the switch of feasibility and the first after it (``inf`` when the grid has one side).

    Raises:
        ValueError: if the feasibility switches more than once along the grid.
    """
    flags = np.asarray(infeasible, dtype=bool)
    switch = np.flatnonzero(flags[1:] != flags[:-1])
    if switch.size == 0:
        return float("inf")
    if switch.size > 1:
        raise ValueError(
            "pooling over goals needs one feasibility boundary on the grid; "
            "pass goal_bandwidth=0 for a grid that crosses it several times"
        )
    i = int(switch[0])
    return 0.5 * float(goals[i] + goals[i + 1])


def build_body_table(
    demonstration: Any,
    body: Body,
    *,
    goals: Sequence[float] | None = None,
    likelihood: DoFLikelihood | None = None,
    method: MethodConfig | None = None,
    num_trials: int | None = None,
    duration: float | None = None,
    transient: float = 10.0,
    goal_bandwidth: float | None = None,
    tempering: float = 1.0,
    seed: int = 0,
    candidates: Any = None,
    candidate_counts: np.ndarray | None = None,
    body_invariance: str = "different",
    invariance_measures: Sequence[str] | None = None,
    alphabet_share: float = 1.0,
) -> LikelihoodTable:
    """Simulate a body's candidates over its goal grid and build the cycle likelihood.

    Args:
        demonstration: One observed movement of the body (a one-trial trajectory, transient
            dropped).
        body: The imitator's body (:class:`goalbayes.sim.Body`).
        goals: ``(n_G,)`` increasing grid of the goal; default :meth:`Body.default_goals`.
        likelihood: A DoFLikelihood already fitted on the demonstration (its own symbol
            settings then apply).
        method: The method settings; ``None``: :data:`goalbayes.symbols.DEFAULT`.
        num_trials: Mental simulations per goal (>= 2 to estimate the inflation);
            ``None``: ``method.num_actions``.
        duration: Seconds per simulated action; ``None`` (the default) keeps exactly the
            demonstration's samples after the transient, at the body's ``dt``
            (:func:`~goalbayes.models.goal_table.matched_duration`); another value warns.
        transient: Seconds dropped from the start of every candidate.
        goal_bandwidth: Kernel sd (in the goal's unit) pooling candidate counts over
            neighbouring goals on the same side of the feasibility boundary; 0 keeps every
            goal's own candidates. ``None``: for a :class:`~goalbayes.sim.PendulumBody` the
            dispersion model's default (the kernel average's 0.2 rad; chosen per side by
            held-out-trial likelihood under ``dispersion="estimated"``), 0 for other
            bodies.
        tempering: Exponent in (0, 1]; 1 (the default) is the stated model itself.
        seed: Seed of the candidates (every goal shares trial ``j``'s random numbers).
        candidates: The candidates already simulated (to share them between
            demonstrations): a trajectory of ``body.simulate`` over ``goals`` or its
            ``(n_G, n_trials, T, D)`` positions; ``None`` simulates them (``seed``,
            ``method.num_actions`` trials, ``duration``, ``transient``).
        candidate_counts: ``(n_G, n_trials, M, M)`` transition counts of the candidates
            under ``likelihood`` (given with it): skips simulating and symbolising them.
        body_invariance, invariance_measures, alphabet_share: The different-body measures
            (:mod:`goalbayes.models.other_body`; a body of the protocol takes the pooled
            alphabet only); ``"none"`` is the plain method. Recorded in
            ``info["body_invariance"]``.

    Returns:
        The table over ``{"G": goals}``, ``log_lik`` of shape ``(n_G, n_cycles)``.

    Raises:
        ValueError: for a non-increasing or non-finite grid, a NaN demonstration, a bad
            tempering or bandwidth, or fewer than two complete cycles.
    """
    if isinstance(tempering, str) or not 0 < float(tempering) <= 1:
        raise ValueError(f"tempering must be a float in (0, 1], got {tempering!r}")
    if goal_bandwidth is None and not isinstance(body, PendulumBody):
        goal_bandwidth = 0.0  # no pooling chosen in another body's goal units
    if goal_bandwidth is not None and not float(goal_bandwidth) >= 0:
        raise ValueError(f"goal_bandwidth must be >= 0, got {goal_bandwidth!r}")
    grid = body.default_goals() if goals is None else goals
    g = np.asarray(torch.as_tensor(grid, dtype=DTYPE), dtype=np.float64).reshape(-1)
    if g.size == 0 or not np.isfinite(g).all() or np.any(np.diff(g) <= 0):
        raise ValueError("the goal grid must be non-empty, finite and strictly increasing")
    method = resolve_method(method, num_actions=num_trials)
    pos = body.positions(demonstration)
    if not bool(torch.isfinite(pos).all()):
        raise ValueError("the demonstration contains NaN or inf")
    demo_steps = int(pos.shape[-2])
    demo_dt = getattr(demonstration, "dt", None)
    if demo_dt is not None and not np.isclose(float(demo_dt), float(body.dt)):
        raise ValueError(
            f"the demonstration is sampled every {float(demo_dt):g} s, the body simulates at "
            f"{float(body.dt):g} s: give the body the demonstration's dt"
        )
    duration, matched = matched_duration(demo_steps, float(body.dt), transient, duration)
    given = likelihood is not None
    if likelihood is None:
        likelihood = DoFLikelihood.fit(pos, method=method, random_state=0)
    candidates, likelihood, invariance = imitate_body(
        demonstration, body, pos, likelihood, candidates,
        lambda: _simulate(body, torch.as_tensor(g, dtype=DTYPE), method, seed, duration, transient),
        given_likelihood=given, body_invariance=body_invariance,
        invariance_measures=invariance_measures, alphabet_share=alphabet_share, seed=seed,
    )  # fmt: skip
    obs = cycle_observations(likelihood, cycle_starts(body, demonstration))
    goal_t = torch.as_tensor(g, dtype=DTYPE)
    if candidate_counts is not None:
        counts = _given_counts(candidate_counts, likelihood, g.size, given)
        cand_steps = demo_steps  # symbolised by the caller, who chose their length
    else:
        cand = _candidates(body, goal_t, candidates, method, seed, duration, transient)
        cand_steps = int(cand.shape[-2])
        if candidates is not None and cand_steps != demo_steps:
            matched_duration(demo_steps, float(body.dt), 0.0, cand_steps * float(body.dt))
        else:
            check_candidate_length(cand_steps, demo_steps, matched)
        counts = likelihood.counts(cand)  # (G, trials, M, M)
    infeasible = np.asarray(body.is_infeasible(goal_t), dtype=bool)
    switches = int(np.count_nonzero(infeasible[1:] != infeasible[:-1]))
    if goal_bandwidth is None or goal_bandwidth > 0 or switches == 1:
        boundary = feasibility_boundary(g, infeasible)  # one boundary, or a one-line error
    else:
        boundary = None  # no boundary on the grid, or several: the continuous model blends
    if boundary is not None and isinstance(body, PendulumBody):
        boundary = float(body.pendulum.theta_min)  # the exact barrier, as the pendulum's
    describe = getattr(body, "to_dict", None)
    info = {
        "body": describe() if callable(describe) else {"type": type(body).__name__},
        "goal_name": str(body.goal_name),
        "method": likelihood.info.get("method", method.to_dict()),
        "barrier": boundary if boundary is not None and np.isfinite(boundary) else None,
        "body_invariance": invariance.record(),
    }
    return assemble_table(
        {"G": g},
        counts,
        obs,
        likelihood,
        side=infeasible,
        goal_bandwidth=None if goal_bandwidth is None else float(goal_bandwidth),
        tempering=tempering,
        info=info,
        settings={
            "duration": duration,
            "transient": transient,
            "candidate_seed": seed,
            "dt": float(body.dt),
            "demo_steps": demo_steps,
            "candidate_steps": cand_steps,
        },
    )


def _candidates(body, goals, candidates, method, seed, duration, transient) -> torch.Tensor:
    """``(n_G, n_trials, T, D)`` positions of the (simulated or given) candidates."""
    if candidates is None:
        candidates = _simulate(body, goals, method, seed, duration, transient)
    cand = candidates if isinstance(candidates, torch.Tensor) else body.positions(candidates)
    if cand.ndim != 4 or cand.shape[0] != goals.numel():
        raise ValueError(
            f"candidates must be (n_G={goals.numel()}, n_trials, T, D) positions, got "
            f"{tuple(cand.shape)}"
        )
    return cand


def _simulate(body, goals, method, seed, duration, transient):
    """The body's candidates over ``goals`` (common random numbers)."""
    return body.simulate(
        body.controller(goals),
        duration=duration,
        num_trials=method.num_actions,
        seed=seed,
        drop=transient,
    )


def _given_counts(counts: Any, likelihood: DoFLikelihood, n_goals: int, given: bool):
    """Checked ``(n_G, n_trials, M, M)`` candidate counts."""
    if not given:
        raise ValueError("candidate_counts need the likelihood that symbolised them")
    c = np.asarray(counts)
    m = likelihood.n_symbols
    if c.ndim != 4 or c.shape[0] != n_goals or c.shape[2:] != (m, m):
        raise ValueError(f"candidate_counts must be (n_G={n_goals}, n, {m}, {m}), got {c.shape}")
    return c
