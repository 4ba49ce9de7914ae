"""The completion experiments' settings: the imitator bodies, :class:`CompletionConfig` and
:class:`CompletionStudyConfig` (with the body-invariance option of Fig. 10's study).

See :mod:`goalbayes.studies.completion` (docs/science.md §3-4) and
:mod:`goalbayes.symbols.invariance` (notes/body_invariance_report.md).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from numbers import Integral, Real
from typing import TYPE_CHECKING, Any, ClassVar

import numpy as np

from goalbayes._validation import interval, one_of, subset_of
from goalbayes.symbols.method import DEFAULT, MethodConfig
from goalbayes.workflow.config import DemonstrationConfig, regular_grid
from goalbayes.workflow.seeds import child_seed

if TYPE_CHECKING:
    from goalbayes.sim import Pendulum, Trajectory

__all__ = [
    "BODY_INVARIANCE",
    "CONDITIONS",
    "INVARIANCE_MEASURES",
    "CompletionConfig",
    "CompletionStudyConfig",
]

#: The imitator's pendulums of paper 4.3: condition -> (mass, length).
CONDITIONS: dict[str, tuple[float, float]] = {
    "same": (1.0, 1.0),
    "mass4": (4.0, 1.0),
    "length2": (1.0, 2.0),
}


#: Which imitator bodies the body-invariance measures apply to (:class:`CompletionStudyConfig`).
BODY_INVARIANCE = ("none", "different", "all")
#: The measures of :mod:`goalbayes.symbols.invariance`.
INVARIANCE_MEASURES = ("alphabet", "noise", "time")


# =========================================================================== configs
_METHOD = DEFAULT


@dataclasses.dataclass(frozen=True)
class CompletionConfig(DemonstrationConfig):
    """Settings shared by the completion experiments (paper 4.1-4.3, docs/science.md §3-4).

    Attributes:
        demo_goal: The demonstrator's goal (0: the goal-failed demonstrator).
        goal_step: Step of the candidate goal grid ``0, step, ..., goal_max`` (rad).
        goal_max: Largest candidate goal (rad).
        num_actions: Simulated actions per candidate goal and imitator body.
        conditions: Imitator bodies: same, mass4 (m = 4), length2 (l = 2).
        embedding_lags: Delay-embedding lags k of the positions (2 k dimensions).
        n_neighbors: K of the Weibull-gamma mixture.
        max_components: Largest number of mixture components tried by AIC.
        pseudocount: Dirichlet pseudocount of the transition probabilities (> 0).
        common_random_numbers: Reuse the same simulation trials for every goal.
    """

    _parameter_constraints: ClassVar[Mapping[str, Any]] = {
        "goal_step": interval(Real, 0, None, closed="neither"),
        "goal_max": interval(Real, 0, None, closed="left"),
        "num_actions": interval(Integral, 1, None, closed="left"),
        "embedding_lags": interval(Integral, 1, None, closed="left"),
        "n_neighbors": interval(Integral, 1, None, closed="left"),
        "max_components": interval(Integral, 1, None, closed="left"),
        "pseudocount": interval(Real, 0, None, closed="neither"),
        "conditions": subset_of(*CONDITIONS),
    }
    # Seconds-long settings: 15-s actions, 7 goals, 2 actions each, 3 components.
    SMOKE: ClassVar[Mapping[str, Any]] = {
        "duration": 20.0,
        "transient": 5.0,
        "goal_step": 0.15,
        "num_actions": 2,
        "max_components": 3,
        "embedding_lags": 10,
    }

    demo_goal: float = 0.0
    goal_step: float = 0.05
    goal_max: float = 0.9
    num_actions: int = _METHOD.num_actions
    conditions: tuple[str, ...] = ("same", "mass4", "length2")
    # The method settings are the shared goalbayes.symbols.DEFAULT (the values completion
    # ran before, TASK_SETTINGS["completion"]), chosen by evidence, not the paper's
    # (lags 20, K 10): over demonstration seeds 1-3 of
    # Fig. 10 (20 actions per goal), lags 20 / K 10 gave the wrong sign for the (4, 1) and
    # (1, 2) imitators on 3 of 4 condition-seeds measured, lags 5 / K 20 the right sign on
    # 8 of 9 with the same-pendulum t unchanged (37-67). See completion_ablations, and
    # completion_seeds for the held-out check.
    embedding_lags: int = _METHOD.embedding_lags
    n_neighbors: int = _METHOD.n_neighbors
    max_components: int = _METHOD.max_components
    pseudocount: float = _METHOD.pseudocount
    common_random_numbers: bool = False
    seed: int = 10000  # held out (docs/seeds.md); the settings were chosen on seeds 1-3

    @property
    def goals(self) -> np.ndarray:
        """The candidate goal grid ``0, step, ..., max`` (paper: 0, 0.05, ..., 0.9)."""
        return regular_grid(self.goal_step, self.goal_max)

    def method(self) -> MethodConfig:
        """The method settings as a :class:`~goalbayes.symbols.MethodConfig` (for records)."""
        return DEFAULT.replace(
            embedding_lags=self.embedding_lags,
            n_neighbors=self.n_neighbors,
            max_components=self.max_components,
            pseudocount=self.pseudocount,
            num_actions=self.num_actions,
        )

    def imitator_body(
        self, condition: str, theta_min: float | None = None, noise_std: float | None = None
    ) -> Pendulum:
        """The imitator's pendulum of ``condition``, with its own (hypothetical) bound and
        torque noise (default: the demonstrator's ``noise_std``)."""
        from goalbayes.sim import Pendulum

        mass, length = CONDITIONS[condition]
        tm = self.theta_min if theta_min is None else theta_min
        noise = self.noise_std if noise_std is None else noise_std
        return Pendulum(mass=mass, length=length, theta_min=tm, noise_std=noise)

    def demo_seed(self, goal: float) -> int:
        """Seed of the demonstration with goal ``goal``."""
        return child_seed(self.seed, "demo", repr(float(goal)))

    def demo_actions(
        self, goal: float | None = None, num_trials: int = 1, duration: float | None = None
    ) -> Trajectory:
        """The completion demonstration (seed :meth:`demo_seed`), transient dropped."""
        g = self.demo_goal if goal is None else goal
        return self.demonstration(g, self.demo_seed(g), num_trials=num_trials, duration=duration)


@dataclasses.dataclass(frozen=True)
class CompletionStudyConfig(CompletionConfig):
    """Fig. 10's study settings: :class:`CompletionConfig` plus the body-invariance option.

    The option (:mod:`goalbayes.symbols.invariance`, notes/body_invariance_report.md) is
    what the imitator does when its body differs from the demonstrator's: it sets its
    torque noise from the demonstration's observed angular noise (``"noise"``), samples its
    actions in natural time (``"time"``: every ``dt sqrt(l / l_demo)``), and symbolises
    with an alphabet fitted on the demonstration's and its candidates' K-NN distance rows
    together (``"alphabet"``). With ``body_invariance = "none"`` the study is exactly
    :func:`~goalbayes.studies.completion.completion_study` of :class:`CompletionConfig`;
    the default ``"different"`` leaves the same-body imitator exactly as with ``"none"``.

    Attributes:
        body_invariance: Which imitator bodies use the measures: none (the
            demonstration's alphabet, the demonstrator's noise and the simulation's
            sampling for every body, the method before issue 14), different (the default:
            bodies whose mass or length differ from the demonstrator's; the same body as
            with none), all (every body, the same one too).
        invariance_measures: Which measures: alphabet, noise, time (any non-empty subset).
    """

    # "different" is the default by issue 14's decision rule: on the held-out demonstrations
    # 11000-11019 (20 actions per goal, same candidate random numbers) it gave the correct
    # sign on 20/20 seeds for mass 4 and length 2 with median t 67.9 and 68.3, against
    # 17/20 (median 43.5) and 20/20 (43.0) with "none", higher t on 19 of 20 seeds in each
    # (notes/body_invariance_report.md). Nothing was chosen on those seeds: the measures
    # come from the study on tuning seeds 1000-1004 (options b-d of the same note; their
    # combination was never chosen on those seeds alone), the cubic-spline resampling from
    # unit-test simulations (seeds 5 and 7). Whether a body counts as "different" uses the
    # condition's known body (the label of Fig. 10's conditions), not an estimate.
    _parameter_constraints: ClassVar[Mapping[str, Any]] = {
        "body_invariance": one_of(*BODY_INVARIANCE),
        "invariance_measures": subset_of(*INVARIANCE_MEASURES),
    }

    body_invariance: str = "different"
    invariance_measures: tuple[str, ...] = INVARIANCE_MEASURES

    def invariance_measures_of(self, condition: str) -> frozenset[str]:
        """The measures applied to the imitator of ``condition`` (empty: today's method)."""
        demo = self.demo_body()
        same = CONDITIONS[condition] == (float(demo.mass), float(demo.length))
        if self.body_invariance == "all" or (self.body_invariance == "different" and not same):
            return frozenset(self.invariance_measures)
        return frozenset()
