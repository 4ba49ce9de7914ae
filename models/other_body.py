"""Goal inference by an imitator with another body: the different-body measures in the table.

The likelihood tables of :mod:`goalbayes.models.goal_table` (the pendulum) and
:mod:`goalbayes.models.body_table` (any body) score the demonstration's swings under the
imitator's mental simulations. When the imitator's body differs from the demonstrator's,
the plain method symbolises both with the demonstration's own alphabet, simulates the
candidates with the imitator's own torque noise and samples them every ``dt``: the
alphabet then separates noise levels and time scales as well as goals, and the posterior
can be confidently wrong (issue 29). The measures of :mod:`goalbayes.symbols.invariance`
(notes/body_invariance_report.md for completion, notes/other_body_report.md for the
posterior) remove these differences from what the imitator observes:

* ``"noise"`` (pendulum): the candidates' torque noise is the estimated one that makes the
  imitator's angles as noisy as the demonstrator's
  (:func:`~goalbayes.symbols.invariance.noise_factor` of the demonstration and of one
  calibration action per goal at noise 1, child seed ``"noise-calibration"`` of the
  candidate seed);
* ``"time"`` (pendulum): the candidates are sampled every ``dt sqrt(l / l_demo)``
  (:func:`~goalbayes.symbols.invariance.natural_time`), ``l_demo`` the mean radius of the
  demonstration's positions, with the demonstration's number of samples;
* ``"alphabet"`` (any body): the mixture is fitted on the demonstration's K-NN distance rows
  plus ``alphabet_share`` times as many rows drawn uniformly from every candidate action
  (generator ``numpy_rng(seed, "pooled-rows")``), each row's neighbours searched within its
  own action, and the demonstration's swings are counted in that alphabet
  (:func:`~goalbayes.symbols.invariance.pooled_likelihood`).

Which imitators use them (``body_invariance``): ``"different"`` (the default: an imitator
whose mass or length, for an arm its link lengths or masses, differ from the body the
demonstration records), ``"none"`` (the plain method for every body) or ``"all"``. With
latent body axes (``grid={"G": ..., "length": ...}``) the body is a hypothesis, not a given
difference, and the measures do not apply (one table, one alphabet, so the hypotheses are
compared on the same observations); a likelihood given to the table is its alphabet (no
pooling), so that posteriors built on it observe the same data.

A posterior's record (``post.settings["body_invariance"]``) says which measures applied,
the noise factor, the sampling step and the alphabet; every random draw comes from a child
seed of the candidate seed.

Pure: no I/O; imports only the engine.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
import torch

from goalbayes.features import delay_embed
from goalbayes.sim import Pendulum, Trajectory
from goalbayes.symbols.invariance import (
    angles_from_positions,
    calibration_trajectory,
    draw_rows,
    natural_step,
    natural_time,
    noise_factor,
    pooled_likelihood,
    row_distances,
)
from goalbayes.symbols.likelihood import DoFLikelihood, simulate_candidates
from goalbayes.workflow.seeds import child_seed, numpy_rng

__all__ = [
    "BODY_INVARIANCE",
    "DEFAULT_MEASURES",
    "INVARIANCE_MEASURES",
    "Invariance",
    "body_measures",
    "check_invariance",
    "infer_bodies",
    "pendulum_candidates",
    "pool_alphabet",
    "shared_alphabet",
]

#: Which imitator bodies use the measures.
BODY_INVARIANCE = ("none", "different", "all")
#: The measures of :mod:`goalbayes.symbols.invariance`.
INVARIANCE_MEASURES = ("alphabet", "noise", "time")
#: The default measures of a different body (notes/other_body_report.md).
DEFAULT_MEASURES = INVARIANCE_MEASURES
#: Measures that only the pendulum has (its angle and natural period).
PENDULUM_ONLY = ("noise", "time")
_PENDULUM_KEYS = ("mass", "length")
_ARM_KEYS = ("link1", "link2", "mass1", "mass2")


@dataclasses.dataclass(frozen=True)
class Invariance:
    """What the table did about the imitator's body (recorded in ``info["body_invariance"]``).

    Attributes:
        setting: ``body_invariance`` as asked (none, different, all).
        measures: The measures applied, sorted (empty: the plain method).
        reason: Why no measure applied, or "".
        noise_factor: The candidates' estimated torque noise (``"noise"``), or None.
        sample_step: The candidates' sampling step (s, ``"time"``), or None.
        alphabet: ``"demonstration"``, ``"pooled"`` or ``"given"`` (a likelihood passed in).
        alphabet_share: Candidate rows per demonstration row of the pooled alphabet.
        duration: Simulated seconds of each candidate (None: the table's own).
    """

    setting: str
    measures: tuple[str, ...] = ()
    reason: str = ""
    noise_factor: float | None = None
    sample_step: float | None = None
    alphabet: str = "demonstration"
    alphabet_share: float | None = None
    duration: float | None = None

    def record(self) -> dict[str, Any]:
        """JSON-able record."""
        return dataclasses.asdict(self) | {"measures": list(self.measures)}


def check_invariance(
    body_invariance: str, measures: Sequence[str] | None, alphabet_share: float
) -> tuple[str, tuple[str, ...]]:
    """Checked ``(body_invariance, measures)``; ``None`` measures: :data:`DEFAULT_MEASURES`.

    Raises:
        ValueError: for an unknown setting or measure, or a non-positive share.
    """
    if body_invariance not in BODY_INVARIANCE:
        raise ValueError(
            f"body_invariance must be one of {', '.join(BODY_INVARIANCE)} "
            f"('none' gives the plain method), got {body_invariance!r}"
        )
    chosen = DEFAULT_MEASURES if measures is None else tuple(measures)
    unknown = sorted(set(chosen) - set(INVARIANCE_MEASURES))
    if unknown or not chosen:
        raise ValueError(
            f"invariance_measures must be a non-empty subset of {', '.join(INVARIANCE_MEASURES)}"
            f", got {list(chosen)}"
        )
    if not float(alphabet_share) > 0:
        raise ValueError(f"alphabet_share must be > 0, got {alphabet_share!r}")
    return body_invariance, tuple(sorted(set(chosen)))


def _body_key(body: Any) -> tuple[float, ...] | None:
    body = getattr(body, "pendulum", body)  # a PendulumBody: its pendulum
    keys = _ARM_KEYS if all(hasattr(body, k) for k in _ARM_KEYS) else _PENDULUM_KEYS
    try:
        return tuple(float(getattr(body, k)) for k in keys)
    except (AttributeError, TypeError, ValueError):  # batched or unknown parameters
        return None


def body_measures(
    demonstrator: Any,
    imitator: Any,
    body_invariance: str,
    measures: Sequence[str],
    *,
    latent_body: bool = False,
    pendulum: bool = True,
) -> tuple[tuple[str, ...], str]:
    """The measures that apply to ``imitator`` observing ``demonstrator``, and why not.

    Args:
        demonstrator: The body the demonstration records (its ``body``).
        imitator: The imitator's body.
        body_invariance: none, different or all.
        measures: The measures asked for.
        latent_body: The grid has latent mass or length axes (no measure applies).
        pendulum: Whether the bodies are pendulums (noise and time apply only to them).

    Returns:
        ``(measures, reason)``: the sorted measures applied and, when none, the reason.
    """
    if body_invariance == "none":
        return (), "body_invariance='none'"
    if latent_body:
        return (), "latent body axes: the body is a hypothesis, one alphabet for all"
    if body_invariance == "different":
        a, b = _body_key(demonstrator), _body_key(imitator)
        if a is not None and a == b:
            return (), "same body as the demonstrator"
    applied = tuple(m for m in sorted(measures) if pendulum or m not in PENDULUM_ONLY)
    return applied, "" if applied else "no measure of this body type was asked for"


# --------------------------------------------------------------------------- pendulum
def observed_length(demonstration: Trajectory) -> float:
    """The demonstrator's length as the observer sees it: the mean radius of its positions."""
    pos = demonstration.positions().numpy()
    return float(np.linalg.norm(pos, axis=-1).mean())


def pendulum_candidates(
    demonstration: Trajectory,
    body: Pendulum,
    goals: np.ndarray,
    measures: Sequence[str],
    *,
    num_trials: int,
    seed: int,
    duration: float,
    transient: float,
    backend: str = "numba",
    sensor: Any = None,
) -> tuple[Trajectory, dict[str, Any]]:
    """The imitator's candidates under the pendulum's measures (common random numbers).

    Without ``"noise"`` and ``"time"`` this is exactly the plain
    :func:`~goalbayes.symbols.likelihood.simulate_candidates` call of the table.

    Args:
        demonstration: The one-trial demonstration (only its positions and ``dt`` are used).
        body: The imitator's pendulum, parameters per grid point allowed (``(B,)``).
        goals: ``(B,)`` goals of the flattened grid.
        measures: The measures that apply (:func:`body_measures`).
        num_trials, seed, duration, transient, backend: As the table's.
        sensor: The demonstration's sensor (:class:`~goalbayes.sim.sensor.Sensor` at its
            interval) or ``None``: the candidates are simulated at its integration step and
            observed through it (in natural time, its noise and quantisation only).

    Returns:
        The candidates ``(B, num_trials, T)`` and ``{"noise_factor", "sample_step",
        "duration"}`` (the simulated seconds: lengthened in natural time, and with
        ``"alphabet"`` to at least the demonstration's length, which the pooled rows need).
    """
    dt = float(demonstration.dt)
    step, factor = None, None
    n = int(demonstration.num_steps)
    if "time" in measures:
        length = float(torch.as_tensor(body.length).reshape(-1)[0])
        h = natural_step(dt, length, observed_length(demonstration))
        if not math.isclose(h, dt, rel_tol=1e-9):
            step = h
            transient = transient * h / dt
            # (n - 1) h after the first kept sample, plus two steps of margin
            duration = transient + n * h + 2 * dt
    if "alphabet" in measures and step is None and duration - transient < n * dt:
        # the pooled rows need candidates as long as the demonstration (one reference size)
        duration = transient + n * dt + 2 * dt
    if "noise" in measures:
        calibration = calibration_trajectory(
            body.replace(theta_min=float(torch.as_tensor(body.theta_min).reshape(-1)[0]))
            if body.batch_size is not None
            else body,
            np.unique(goals),
            seed=child_seed(seed, "noise-calibration"),
            duration=duration,
            transient=transient,
            dt=dt,
            sample_step=step,
            num_samples=n if step is not None else None,
            backend=backend,
        )
        factor = noise_factor(
            angles_from_positions(demonstration.positions()),
            angles_from_positions(calibration.positions()),
        )
        body = body.replace(noise_std=factor)
    cand = simulate_candidates(
        body,
        goals,
        num_trials=num_trials,
        seed=seed,
        duration=duration,
        transient=transient,
        dt=dt if sensor is None else sensor.integration_step(),
        common_random_numbers=True,
        backend=backend,
    )
    if step is not None:
        cand = natural_time(cand, step, n)
        if sensor is not None:  # already sampled as the demonstration: noise, rounding
            sensor = dataclasses.replace(sensor, interval=float(cand.dt))
    if sensor is not None:
        cand = sensor.observe(cand, seed=seed)  # what the demonstration's sensor records
    return cand, {"noise_factor": factor, "sample_step": step, "duration": float(duration)}


# --------------------------------------------------------------------------- alphabet
def pool_alphabet(
    likelihood: DoFLikelihood,
    demonstration: np.ndarray,
    candidates: Any,
    *,
    seed: int,
    share: float = 1.0,
) -> DoFLikelihood:
    """The demonstration's likelihood in the alphabet pooled with candidate rows.

    Args:
        likelihood: The demonstration's own likelihood (settings reused, not changed).
        demonstration: ``(T, D)`` the demonstration's observed positions.
        candidates: ``(..., T_c, D)`` candidate positions (any batch, ``T_c >= T``; each
            action is cut to its first ``T`` samples for the rows, so that every row has
            the demonstration's reference size); or a sequence of such arrays (one per
            imitator body, :func:`shared_alphabet`), which then share the rows equally.
        seed: Seed of the row draw (``numpy_rng(seed, "pooled-rows")``).
        share: Candidate rows per demonstration row (> 0; rounded, at least 1 row).

    Returns:
        The pooled :class:`DoFLikelihood`.

    Raises:
        ValueError: if a candidate action is shorter than the demonstration.
    """
    demo = np.asarray(demonstration, dtype=np.float64)
    lags = likelihood.embedding_lags
    t = demo.shape[-2]
    groups = [candidates] if not isinstance(candidates, (list, tuple)) else list(candidates)
    flat = []
    for c in groups:
        c = c.numpy() if isinstance(c, torch.Tensor) else np.asarray(c, dtype=np.float64)
        if c.shape[-2] < t:
            raise ValueError(
                f"the pooled alphabet needs candidates at least as long as the demonstration "
                f"({c.shape[-2]} < {t} samples): simulate longer candidates (duration)"
            )
        flat.append(c.reshape(-1, *c.shape[-2:])[:, :t])
    per_action = t - lags + 1
    total = max(int(round(share * per_action)), 1)
    rng = numpy_rng(seed, "pooled-rows")
    rows = []
    n_ref = None
    for g, actions in enumerate(flat):
        num = total // len(flat) + (1 if g < total % len(flat) else 0)
        if num == 0:
            continue
        picks = draw_rows(rng, [per_action] * len(actions), num)
        for action in np.unique(picks[:, 0]):
            embedded = delay_embed(actions[action], lags)
            dist, n_ref = row_distances(
                likelihood.mixture, embedded, picks[picks[:, 0] == action, 1]
            )
            rows.append(dist)
    return pooled_likelihood(likelihood, demo, np.concatenate(rows), int(n_ref))


def shared_alphabet(
    likelihood: DoFLikelihood,
    demonstration: np.ndarray,
    candidates: Mapping[str, Any],
    *,
    seed: int,
    share: float = 1.0,
) -> DoFLikelihood:
    """One pooled alphabet for several imitators: the rows shared equally among their
    candidates (:func:`pool_alphabet`), so that posteriors built on it
    (``infer_goal(..., likelihood=shared)``) observe the same swings and
    :func:`goalbayes.diagnostics.compare` can rank the imitators.

    Args:
        likelihood: The demonstration's own likelihood.
        demonstration: ``(T, D)`` its observed positions.
        candidates: ``name -> (..., T_c, D)`` each imitator's candidate positions (in
            name order).
        seed, share: As :func:`pool_alphabet`.
    """
    groups = [candidates[k] for k in sorted(candidates)]
    out = pool_alphabet(likelihood, demonstration, groups, seed=seed, share=share)
    out.info["shared_by"] = sorted(candidates)
    return out


# --------------------------------------------------------------------------- table glue
def imitate_pendulum(
    demonstration: Trajectory,
    body: Pendulum,
    goals: np.ndarray,
    likelihood: DoFLikelihood,
    *,
    given_likelihood: bool,
    latent_body: bool,
    body_invariance: str = "different",
    invariance_measures: Sequence[str] | None = None,
    alphabet_share: float = 1.0,
    num_trials: int,
    seed: int,
    duration: float,
    transient: float,
    backend: str = "numba",
    sensor: Any = None,
) -> tuple[Trajectory, DoFLikelihood, Invariance]:
    """The pendulum table's candidates and alphabet (:func:`goalbayes.models.goal_table
    .build_likelihood_table`'s one call).

    Args:
        demonstration: The one-trial demonstration (its ``body`` is the demonstrator's).
        body: The imitator's pendulum with the grid's parameters (``(B,)`` allowed).
        goals: ``(B,)`` goals of the flattened grid.
        likelihood: The demonstration's likelihood (fitted or given).
        given_likelihood: Whether the caller gave it (then it is the alphabet, not pooled).
        latent_body: Whether the grid has latent mass or length axes.
        body_invariance, invariance_measures, alphabet_share: See the module docstring.
        num_trials, seed, duration, transient, backend: The candidates' settings.

    Returns:
        ``(candidates (B, num_trials, T), likelihood, Invariance)``; with no measure the
        candidates are the plain method's, bit for bit.
    """
    setting, asked = check_invariance(body_invariance, invariance_measures, alphabet_share)
    measures, reason = body_measures(
        demonstration.body, body, setting, asked, latent_body=latent_body
    )
    cand, plan = pendulum_candidates(
        demonstration, body, goals, measures, num_trials=num_trials, seed=seed,
        duration=duration, transient=transient, backend=backend, sensor=sensor,
    )  # fmt: skip
    alphabet = "given" if given_likelihood else "demonstration"
    if "alphabet" in measures and not given_likelihood:
        likelihood = pool_alphabet(
            likelihood,
            demonstration.positions().numpy().reshape(-1, 2),
            cand.positions(),
            seed=seed,
            share=alphabet_share,
        )
        alphabet = "pooled"
    return cand, likelihood, _invariance(setting, measures, reason, plan, alphabet, alphabet_share)


def imitate_body(
    demonstration: Any,
    body: Any,
    positions: torch.Tensor,
    likelihood: DoFLikelihood,
    candidates: Any,
    simulate: Any,
    *,
    given_likelihood: bool,
    body_invariance: str = "different",
    invariance_measures: Sequence[str] | None = None,
    alphabet_share: float = 1.0,
    seed: int = 0,
) -> tuple[Any, DoFLikelihood, Invariance]:
    """Any body's alphabet (:func:`goalbayes.models.body_table.build_body_table`'s one call).

    Only ``"alphabet"`` applies to a body of the protocol (noise and time are the
    pendulum's); the candidates are simulated here (``simulate()``) when it pools.

    Args:
        demonstration: The one-movement demonstration.
        body: The imitator's body.
        positions: ``(T, D)`` the demonstration's observed positions.
        likelihood: The demonstration's likelihood (fitted or given).
        candidates: The candidates given to the table, or None.
        simulate: ``() -> candidates`` (the table's own simulation).
        given_likelihood: Whether the caller gave the likelihood (then not pooled).
        body_invariance, invariance_measures, alphabet_share, seed: As for the pendulum.

    Returns:
        ``(candidates or None, likelihood, Invariance)``.
    """
    setting, asked = check_invariance(body_invariance, invariance_measures, alphabet_share)
    demonstrator = getattr(demonstration, "body", None) or getattr(demonstration, "arm", None)
    measures, reason = body_measures(demonstrator, body, setting, asked, pendulum=False)
    alphabet = "given" if given_likelihood else "demonstration"
    if "alphabet" in measures and not given_likelihood:
        if candidates is None:
            candidates = simulate()
        cand = candidates if isinstance(candidates, torch.Tensor) else body.positions(candidates)
        likelihood = pool_alphabet(
            likelihood,
            np.asarray(positions, dtype=np.float64).reshape(-1, positions.shape[-1]),
            cand,
            seed=seed,
            share=alphabet_share,
        )
        alphabet = "pooled"
    plan = {"noise_factor": None, "sample_step": None}
    return (
        candidates,
        likelihood,
        _invariance(setting, measures, reason, plan, alphabet, alphabet_share),
    )


def _invariance(setting, measures, reason, plan, alphabet, share) -> Invariance:
    return Invariance(
        setting=setting,
        measures=tuple(measures),
        reason=reason,
        noise_factor=plan["noise_factor"],
        sample_step=plan["sample_step"],
        alphabet=alphabet,
        alphabet_share=float(share) if alphabet == "pooled" else None,
        duration=plan.get("duration") if measures else None,
    )


def infer_bodies(
    demonstration: Trajectory,
    bodies: Mapping[str, Pendulum],
    *,
    seed: int = 0,
    grid: Sequence[float] | None = None,
    method: Any = None,
    num_trials: int | None = None,
    duration: float = 60.0,
    transient: float = 10.0,
    body_invariance: str = "different",
    invariance_measures: Sequence[str] | None = None,
    alphabet_share: float = 1.0,
    backend: str = "numba",
    **infer_kwargs: Any,
) -> dict[str, Any]:
    """Goal posteriors of several imitator pendulums on one alphabet, for ``compare``.

    With a pooled alphabet per imitator the demonstration's swings are counted in a
    different alphabet for every imitator, so their posteriors observe different data and
    :func:`goalbayes.diagnostics.compare` refuses them. Here every imitator's candidates
    (with its noise and time measures) contribute an equal share of the rows of one
    alphabet (:func:`shared_alphabet`; rows seed ``numpy_rng(seed, "pooled-rows")``; the
    same body's plain candidates too, once any body pools), and
    every posterior is ``infer_goal(demonstration, body=b, likelihood=shared, ...)``: the
    same observations, so ``compare(infer_bodies(...))`` ranks the bodies by how well each
    predicts a left-out swing. The measures per body follow ``body_invariance`` as in
    ``infer_goal``; with ``"none"`` (or when no body is different) this is the plain
    method on the demonstration's own alphabet.

    Args:
        demonstration: One observed movement (a one-trial pendulum Trajectory).
        bodies: ``name -> imitator pendulum`` (scalar parameters).
        seed: Seed of the candidates (the same for every body) and of the rows.
        grid: The goal grid (default ``0, 0.05, ..., 0.9``).
        method, num_trials, duration, transient, backend: The table's settings.
        body_invariance, invariance_measures, alphabet_share: As in ``infer_goal``.
        **infer_kwargs: Further keywords of ``infer_goal`` (``prior``, ``engine``, ...).

    Returns:
        ``name -> GoalPosterior`` (``settings["body_invariance"]["alphabet"]`` is
        ``"given"``, ``settings["shared_alphabet"]`` names the bodies).
    """
    from goalbayes.models.goal import infer_goal
    from goalbayes.models.goal_table import default_goal_grid, resolve_method
    from goalbayes.sim import one_trial

    demonstration = one_trial(demonstration, what="demonstration")
    if not bodies:
        raise ValueError("bodies must name at least one imitator pendulum")
    setting, asked = check_invariance(body_invariance, invariance_measures, alphabet_share)
    method = resolve_method(method, num_actions=num_trials)
    goals = default_goal_grid() if grid is None else np.asarray(grid, dtype=np.float64)
    likelihood = DoFLikelihood.fit(demonstration, method=method, random_state=0)
    pooled = {}
    measures = {
        n: body_measures(demonstration.body, b, setting, asked)[0] for n, b in bodies.items()
    }
    if any("alphabet" in m for m in measures.values()):
        # every imitator contributes its share of rows (the same body too): one alphabet
        for name in sorted(bodies):
            cand, _ = pendulum_candidates(
                demonstration, bodies[name], goals, measures[name], num_trials=method.num_actions,
                seed=seed, duration=duration, transient=transient, backend=backend,
            )  # fmt: skip
            pooled[name] = cand.positions()
    if pooled:
        likelihood = shared_alphabet(
            likelihood,
            demonstration.positions().numpy().reshape(-1, 2),
            pooled,
            seed=seed,
            share=alphabet_share,
        )
    out = {}
    for name, body in bodies.items():
        post = infer_goal(
            demonstration, body=body, grid=goals, seed=seed, likelihood=likelihood,
            method=method, duration=duration, transient=transient, backend=backend,
            body_invariance=setting, invariance_measures=asked,
            alphabet_share=alphabet_share, **infer_kwargs,
        )  # fmt: skip
        post.settings["shared_alphabet"] = sorted(pooled)
        out[name] = post
    return out
