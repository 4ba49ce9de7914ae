"""The work and memory a config asks for, estimated before a run starts (docs/design.md §2).

:func:`check_budget` refuses a goal grid that ends below the actor's bound (the hypotheses
``G < theta_min`` / ``G >= theta_min`` need goals on both sides) and a config that cannot
fit this machine (a goal grid of
millions of points, simulations whose arrays exceed the available memory, a mixture with
more components than its data can support) with a :class:`ConfigError` that says what
would fit; what is merely long runs, with a progress bar.

The estimate reads the settings every experiment names alike (``goal_step``/``goal_max``,
``duration``/``candidate_duration``/``dt``, ``num_actions``/``num_trials``, ``conditions``,
``max_components``, ``embedding_lags``); a config may instead define ``workload() ->
Workload`` itself.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any

from goalbayes._memory import available_memory, gib
from goalbayes.workflow.config import ConfigError

__all__ = [
    "MAX_CELLS",
    "MAX_COMPONENTS",
    "MAX_GOALS",
    "MAX_SIMULATED_STEPS",
    "Workload",
    "available_memory",
    "check_budget",
    "estimate",
]

#: Largest goal grid (points) a run may ask for.
MAX_GOALS = 5_000
#: Largest number of grid cells (goals x bodies).
MAX_CELLS = 20_000
#: Largest total of simulated time steps (all candidates of all cells): about a day of
#: compute at the numba backend's rate on one core.
MAX_SIMULATED_STEPS = 50_000_000_000
#: Largest number of mixture components the AIC search may try.
MAX_COMPONENTS = 64
#: Samples a mixture needs per component (3 parameters, ten samples each).
SAMPLES_PER_COMPONENT = 30
#: The coarsest step a memory hint suggests (s): beyond it a pendulum of the paper's time
#: scale (0.3 s) cannot be integrated (:func:`goalbayes.sim.check_step_size`).
MAX_HINT_DT = 0.05
#: Bytes held per simulated step of one trial (angle, velocity, noise, clamp flag, copies).
BYTES_PER_STEP = 40


@dataclasses.dataclass(frozen=True)
class Workload:
    """What a run will compute.

    Attributes:
        goals: Points of the goal grid (0 without one).
        cells: Grid cells (goals x bodies).
        steps_per_trial: Simulated steps of the longest trial.
        trials_per_cell: Trials simulated in one cell (or in the demonstration).
        simulated_steps: Total simulated steps of the run.
        peak_bytes: Memory of the largest single simulation held at once.
        samples: Samples of the demonstration the mixture is fitted on.
    """

    goals: int = 0
    cells: int = 0
    steps_per_trial: int = 0
    trials_per_cell: int = 0
    simulated_steps: float = 0.0
    peak_bytes: float = 0.0
    samples: int = 0


def _num(config: Any, *names: str) -> float | None:
    for name in names:
        value = getattr(config, name, None)
        if isinstance(value, (int, float)) and not isinstance(value, bool):
            return float(value)
    return None


def estimate(config: Any) -> Workload:
    """The :class:`Workload` of ``config`` (its own ``workload()`` when it has one)."""
    own = getattr(config, "workload", None)
    if callable(own):
        return own()
    step, top = _num(config, "goal_step"), _num(config, "goal_max")
    goals = 0
    if step is not None and top is not None and step > 0 and top >= 0:
        goals = int(math.floor(top / step + 1e-9)) + 1
    conditions = getattr(config, "conditions", None)
    bodies = len(conditions) if isinstance(conditions, tuple) and conditions else 1
    cells = goals * bodies
    dt = _num(config, "dt")
    durations = [_num(config, n) for n in ("duration", "candidate_duration")]
    durations = [d for d in durations if d is not None]
    steps = int(max(durations) / dt) + 1 if dt and dt > 0 and durations else 0
    trials = int(_num(config, "num_actions", "num_trials") or 1)
    demo_trials = int(_num(config, "num_trials") or 1)
    simulated = float(steps) * trials * max(cells, 1)
    peak = float(steps) * max(trials, demo_trials) * BYTES_PER_STEP
    transient = _num(config, "transient") or 0.0
    duration = _num(config, "duration")
    samples = 0
    if duration is not None and dt and dt > 0:
        samples = max(int((duration - transient) / dt), 0) * demo_trials
    return Workload(
        goals=goals,
        cells=cells,
        steps_per_trial=steps,
        trials_per_cell=trials,
        simulated_steps=simulated,
        peak_bytes=peak,
        samples=samples,
    )


def check_budget(config: Any, *, memory: int | None = None) -> Workload:
    """Refuse a config that cannot fit this machine.

    Args:
        config: An experiment config.
        memory: Bytes available (default :func:`available_memory`).

    Returns:
        The estimated :class:`Workload` (when it fits).

    Raises:
        ConfigError: One line saying what is too large and what would fit.
    """
    top, bound = _num(config, "goal_max"), _num(config, "theta_min")
    if top is not None and bound is not None and _num(config, "goal_step") and top < bound:
        raise ConfigError(
            f"goal_max = {top:g} is below theta_min = {bound:g}: the goal grid holds no goal "
            "at or beyond the bound, so P(G < theta_min) is not defined; use goal_max >= "
            "theta_min"
        )
    work = estimate(config)
    memory = available_memory() if memory is None else int(memory)
    if work.goals > MAX_GOALS:
        step, top = _num(config, "goal_step"), _num(config, "goal_max")
        if step is None or top is None:
            raise ConfigError(f"the goal grid has {work.goals:,} points, more than {MAX_GOALS:,}")
        raise ConfigError(
            f"goal_step = {step:g} gives a goal grid of {work.goals:,} points, more than "
            f"{MAX_GOALS:,}; use goal_step >= {top / (MAX_GOALS - 1):.3g}"
        )
    if work.cells > MAX_CELLS:
        raise ConfigError(
            f"the run has {work.cells:,} grid cells, more than {MAX_CELLS:,}; use a coarser "
            "goal_step or fewer conditions"
        )
    if work.peak_bytes > 0.8 * memory:
        dt = _num(config, "dt") or 0.0
        shrink = 0.8 * memory / work.peak_bytes
        fit = dt / shrink
        longest = max(
            (d for d in (_num(config, n) for n in ("duration", "candidate_duration")) if d),
            default=0.0,
        )
        hints = [f"durations of at most {longest * shrink:.3g} s"] if longest else []
        if 0 < fit <= MAX_HINT_DT:  # a coarser step only where a pendulum can still be integrated
            hints.insert(0, f"dt >= {fit:.3g} s")
        raise ConfigError(
            f"one simulation of {work.steps_per_trial:,} steps x {work.trials_per_cell} trials "
            f"needs about {gib(work.peak_bytes)}, more than the {gib(memory)} available; "
            f"use {' or '.join(hints) or 'a smaller config'}"
        )
    if work.simulated_steps > MAX_SIMULATED_STEPS:
        raise ConfigError(
            f"the run would simulate {work.simulated_steps:.3g} time steps (more than "
            f"{MAX_SIMULATED_STEPS:.0e}, about a day of compute); use fewer goals, actions "
            "or a larger dt"
        )
    components = _num(config, "max_components")
    if components is not None:
        limit = MAX_COMPONENTS
        if work.samples:
            limit = min(limit, max(1, work.samples // SAMPLES_PER_COMPONENT))
        if components > limit:
            if limit < MAX_COMPONENTS:
                dt, duration = _num(config, "dt"), _num(config, "duration")
                transient = _num(config, "transient") or 0.0
                trials = int(_num(config, "num_trials") or 1)
                per = f" x {trials} trials" if trials > 1 else ""
                source = (
                    f" ((duration - transient) / dt{per} = ({duration:g} - {transient:g}) / "
                    f"{dt:g}{per})"
                    if dt and duration is not None
                    else ""
                )
                raise ConfigError(
                    f"the demonstration has only {work.samples:,} samples{source}, enough for "
                    f"at most {limit} mixture components ({SAMPLES_PER_COMPONENT} each) where "
                    f"max_components = {int(components)}; use a finer dt or a longer duration "
                    f"(or max_components <= {limit})"
                )
            raise ConfigError(
                f"max_components = {int(components)} is too large: the AIC search tries at "
                f"most {MAX_COMPONENTS}; use max_components <= {limit}"
            )
    return work
