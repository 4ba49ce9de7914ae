"""Settings shared by the goal-inference experiments (docs/science.md §3, §4.3).

Three frozen config bases, each adding one layer to the demonstration settings of
:class:`~goalbayes.workflow.DemonstrationConfig`:

* :class:`GoalGridConfig` -- the grid of goals ``G = 0, goal_step, ..., goal_max`` and the
  held-out root seed;
* :class:`GoalTableConfig` -- the imitator's mental simulations behind the likelihood table
  of :func:`goalbayes.models.goal.build_likelihood_table` (:meth:`GoalTableConfig
  .likelihood_table` builds it);
* :class:`GoalEngineConfig` -- the tempering exponent of that table and the sample count of
  the sampling engines of :func:`goalbayes.models.goal.infer_goal`.

Each declares its fields' constraints and each experiment its seconds-long smoke variant as
class attributes (``_parameter_constraints``, ``SMOKE``) of
:class:`~goalbayes.workflow.ExperimentConfig`.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from numbers import Integral, Real
from typing import TYPE_CHECKING, Any, ClassVar

import numpy as np

from goalbayes._validation import interval
from goalbayes.symbols.method import DEFAULT, MethodConfig
from goalbayes.workflow import ConfigError, DemonstrationConfig, regular_grid

if TYPE_CHECKING:
    from goalbayes.models.goal_table import LikelihoodTable
    from goalbayes.sim import Trajectory

__all__ = ["GoalEngineConfig", "GoalGridConfig", "GoalTableConfig"]


@dataclasses.dataclass(frozen=True)
class GoalGridConfig(DemonstrationConfig):
    """The goal grid of an experiment that infers the goal G of a demonstration.

    Class attributes (not config fields):
        NEEDS_BOUND: Whether the experiment compares goal-failed (G = 0) with goal-achieved
            (G = theta_min) demonstrations, so that theta_min must be > 0.

    Attributes:
        goal_step: Spacing of the goal grid (rad, > 0).
        goal_max: Largest goal of the grid (rad, in (0, pi)).
        seed: Root seed of every random draw (held out: docs/seeds.md).
    """

    NEEDS_BOUND: ClassVar[bool] = True
    _parameter_constraints: ClassVar[Mapping[str, Any]] = {
        "goal_step": interval(Real, 0, None, closed="neither"),
        "goal_max": interval(Real, 0, math.pi, closed="neither"),
    }

    goal_step: float = 0.05
    goal_max: float = 0.9
    seed: int = 10000

    def validate(self) -> None:
        super().validate()
        if self.NEEDS_BOUND and self.theta_min <= 0:
            raise ConfigError(
                f"theta_min must be in (0, pi) for goal-failed vs goal-achieved, "
                f"got {self.theta_min}"
            )

    @property
    def goals(self) -> np.ndarray:
        """The ``(n,)`` goal grid ``0, goal_step, ..., goal_max``."""
        return regular_grid(self.goal_step, self.goal_max)

    @property
    def demonstrated_goals(self) -> dict[str, float]:
        """``{"goal_failed": 0, "goal_achieved": theta_min}``: the two demonstrators' goals."""
        return {"goal_failed": self.goal_failed, "goal_achieved": self.goal_achieved}


@dataclasses.dataclass(frozen=True)
class GoalTableConfig(GoalGridConfig):
    """The imitator's mental simulations behind the goal model's likelihood table.

    The method settings default to the shared configuration
    :data:`goalbayes.symbols.DEFAULT` (docs/science.md §4.1-4.3): a config changes them only
    with its reason in a comment; :meth:`method` returns them as one
    :class:`~goalbayes.symbols.MethodConfig`, which the run's manifest records.

    Attributes:
        num_trials: Simulated candidate actions per goal of the grid (>= 2); the shared
            ``DEFAULT.num_actions``.
        candidate_duration: Seconds of each candidate action (> transient; the same
            transient is dropped as from the demonstration).
        embedding_lags: Delay-embedding lags of the symbolisation (>= 1).
        n_neighbors: K of the K-NN distances of the Weibull-gamma mixture (>= 1).
        max_components: Largest number of mixture components of the symbolisation (>= 1).
    """

    # 20 candidates per goal (the shared DEFAULT.num_actions), not the former 8: the
    # evidence showed no measurable difference, so no exception (tuning seeds 1000-1009,
    # K 20, both barriers and demonstrators; notes/inference_report.md). Total variation
    # between two candidate seeds over 20 paired demonstrations (1000-1004): median 0.032
    # at 8 and 0.051 at 20, mean 0.071 / 0.058, max 0.366 / 0.171 (20 lower in 8 of 20
    # pairs, Wilcoxon p = 0.84); the P(G < theta_min) targets failed on the same two of 40
    # demonstrations at both (1006 pi/6 achieved, 1009 pi/8 failed); time 3.8-4.0 s at 8
    # and 7.1-8.1 s at 20 (seed 1000, idle machine), within the 15-s target.
    num_trials: int = DEFAULT.num_actions
    candidate_duration: float = 60.0
    embedding_lags: int = DEFAULT.embedding_lags
    n_neighbors: int = DEFAULT.n_neighbors
    max_components: int = DEFAULT.max_components

    _parameter_constraints: ClassVar[Mapping[str, Any]] = {
        # >= 2: the dispersion across mental simulations needs two (issue 26)
        "num_trials": interval(Integral, 2, None, closed="left"),
        "embedding_lags": interval(Integral, 1, None, closed="left"),
        "n_neighbors": interval(Integral, 1, None, closed="left"),
        "max_components": interval(Integral, 1, None, closed="left"),
    }

    def validate(self) -> None:
        super().validate()
        if self.candidate_duration <= self.transient:
            raise ConfigError(
                f"candidate_duration must exceed transient ({self.transient} s), "
                f"got {self.candidate_duration}"
            )

    def method(self) -> MethodConfig:
        """The method settings of the likelihood table: :data:`DEFAULT` with this config's
        ``embedding_lags``, ``n_neighbors``, ``max_components`` and ``num_trials`` (as
        ``num_actions``)."""
        return DEFAULT.replace(
            embedding_lags=self.embedding_lags,
            n_neighbors=self.n_neighbors,
            max_components=self.max_components,
            num_actions=self.num_trials,
        )

    def likelihood_table(
        self, demonstration: Trajectory, seed: int, **options: Any
    ) -> LikelihoodTable:
        """The likelihood table of ``demonstration`` over :attr:`goals`.

        Args:
            demonstration: One observed movement (a one-trial Trajectory, transient dropped).
            seed: Seed of the candidate actions.
            **options: Further keywords of :func:`goalbayes.models.goal.build_likelihood_table`
                (``body``, ``axes`` to replace ``{"G": goals}``, ...).

        Returns:
            A :class:`~goalbayes.models.goal_table.LikelihoodTable` over ``G`` (or ``axes``).
        """
        from goalbayes.models.goal import build_likelihood_table

        options.setdefault("axes", {"G": self.goals})
        return build_likelihood_table(
            demonstration,
            method=self.method(),
            duration=self.candidate_duration,
            transient=self.transient,
            seed=seed,
            **options,
        )


@dataclasses.dataclass(frozen=True)
class GoalEngineConfig(GoalTableConfig):
    """The tempering of the likelihood table and the size of the sampling engines' output.

    Attributes:
        tempering: Exponent of the likelihood in (0, 1]; 1 is the stated model, < 1 only for
            a sensitivity analysis.
        num_samples: Posterior samples of the svi and importance engines (>= 1).
    """

    _parameter_constraints: ClassVar[Mapping[str, Any]] = {
        "tempering": interval(Real, 0, 1, closed="right"),
        "num_samples": interval(Integral, 1, None, closed="left"),
    }

    tempering: float = 1.0
    num_samples: int = 2000

    def likelihood_table(
        self, demonstration: Trajectory, seed: int, **options: Any
    ) -> LikelihoodTable:
        """:meth:`GoalTableConfig.likelihood_table` tempered by :attr:`tempering`."""
        return super().likelihood_table(demonstration, seed, tempering=self.tempering, **options)
