"""The goal models, one declaration each (docs/design.md §1, "Adding a goal model").

A :class:`GoalModel` says everything :func:`~goalbayes.models.goal.infer_goal` needs to
know of a model: its grid program (for exact enumeration), its continuous program (for
SVI and importance sampling; ``None``: grid engine only), the observed sites of its
observation plate, and the bodies it supports, each with the builder of its inputs
(:mod:`goalbayes.models.inputs`). :data:`GOAL_MODELS` holds the declarations by name and
:data:`MODELS` their names; ``infer_goal``, and anything that lists or checks model names,
reads them from here. A user's Pyro program becomes a declaration too
(:func:`user_model`), so every model takes the same path.

Pure: no I/O; imports only the engine.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

from goalbayes.models.inputs import (
    ModelInputs,
    Request,
    body_table_inputs,
    pendulum_table_inputs,
    user_program_inputs,
)
from goalbayes.models.irl import irl_inputs, irl_model_grid
from goalbayes.models.programs import (
    composite_model,
    composite_model_grid,
    goal_model,
    goal_model_grid,
    kinematic_model,
    kinematic_model_grid,
)
from goalbayes.names import ENGINES

__all__ = ["BODY_KINDS", "GOAL_MODELS", "MODELS", "GoalModel", "user_model"]

#: The kinds of body a model may support: ``"pendulum"`` (a
#: :class:`~goalbayes.sim.Pendulum`, or the demonstration's own) and ``"body"`` (any other
#: :class:`~goalbayes.sim.Body` of the protocol, e.g. the two-link arm).
BODY_KINDS = ("pendulum", "body")
#: The default refinement along G of the turning-point models' grid (see ``infer_goal``).
KINEMATIC_REFINE = 10

Builder = Callable[["GoalModel", Request], ModelInputs]


@dataclass(frozen=True)
class GoalModel:
    """The declaration of one goal model.

    Attributes:
        name: The model's name (``infer_goal(model=name)``).
        grid_program: The enumerable program ``(*args) -> None``, every latent discrete.
        continuous_program: The same sites with continuous latents; ``None``: the model
            has only the grid engine.
        observation_sites: The observed sites of its observation plate, in program order
            (the keys of the posterior's ``site_log_lik``; empty: not declared, a user's
            program).
        observation: What one observation is (the posterior's
            ``settings["observation_site"]``); ``None``: not declared.
        bodies: ``body kind -> builder`` of the model's inputs, one per supported kind of
            :data:`BODY_KINDS`.
        refine: The grid engine's default refinement along G (1: none).
        barrier_on_grid: Whether the default goal grid gets the barrier ``theta_min`` as a
            grid point (the turning point changes qualitatively there).
    """

    name: str
    grid_program: Callable[..., Any]
    continuous_program: Callable[..., Any] | None
    observation_sites: tuple[str, ...]
    observation: str | None
    bodies: Mapping[str, Builder]
    refine: int = 1
    barrier_on_grid: bool = False

    def __post_init__(self) -> None:
        unknown = sorted(set(self.bodies) - set(BODY_KINDS))
        if unknown or not self.bodies:
            raise ValueError(f"{self.name}: bodies must be some of {BODY_KINDS}, got {unknown}")

    @property
    def engines(self) -> tuple[str, ...]:
        """The engines this model runs with (of :data:`goalbayes.names.ENGINES`)."""
        return ENGINES if self.continuous_program is not None else ("grid",)

    def program(self, engine: str) -> Callable[..., Any]:
        """The program the engine runs: the grid program for ``"grid"``, else the
        continuous one."""
        if engine not in self.engines:
            raise ValueError(
                f"model {self.name!r} needs engine={self.engines[0]!r} (it has no continuous "
                f"program), got {engine!r}"
            )
        return self.grid_program if engine == "grid" else self.continuous_program

    def inputs(self, kind: str, request: Request) -> ModelInputs:
        """The inputs of this model for a body of kind ``kind``.

        Raises:
            ValueError: if the model does not support that kind of body.
        """
        if kind not in self.bodies:
            others = [m.name for m in GOAL_MODELS.values() if kind in m.bodies]
            raise ValueError(
                f"model {self.name!r} is written for the pendulum; a "
                f"{type(request.body).__name__} takes model={' or '.join(map(repr, others))}"
            )
        return self.bodies[kind](self, request)


def user_model(program: Callable[..., Any]) -> GoalModel:
    """The declaration of a user's Pyro program (the convention of ``infer_goal``): the
    same program for every engine, on the pendulum."""
    return GoalModel(
        name=getattr(program, "__name__", "user model"),
        grid_program=program,
        continuous_program=program,
        observation_sites=(),
        observation=None,
        bodies={"pendulum": user_program_inputs},
    )


_TABLE_BODIES = {"pendulum": pendulum_table_inputs}

#: The goal models by name.
GOAL_MODELS: dict[str, GoalModel] = {
    m.name: m
    for m in (
        GoalModel(
            "dof",
            goal_model_grid,
            goal_model,
            observation_sites=("transitions",),
            observation="transitions",
            bodies={"pendulum": pendulum_table_inputs, "body": body_table_inputs},
        ),
        GoalModel(
            "kinematic",
            kinematic_model_grid,
            kinematic_model,
            observation_sites=("hit", "apex"),
            observation="turning_points",
            bodies=_TABLE_BODIES,
            refine=KINEMATIC_REFINE,
            barrier_on_grid=True,
        ),
        GoalModel(
            "composite",
            composite_model_grid,
            composite_model,
            observation_sites=("transitions", "hit", "apex"),
            observation="swings",
            bodies=_TABLE_BODIES,
            refine=KINEMATIC_REFINE,
            barrier_on_grid=True,
        ),
        GoalModel(
            "irl",
            irl_model_grid,
            None,
            observation_sites=("policy_likelihood",),
            observation="policy_likelihood",
            bodies={"pendulum": irl_inputs},
        ),
    )
}
#: The goal models' names, ``infer_goal(model=...)``'s choices.
MODELS: tuple[str, ...] = tuple(GOAL_MODELS)
