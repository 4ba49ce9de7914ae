"""goalbayes: infer the goal behind an observed (possibly failed) action.

Implements and extends Torii & Hidaka (2021), "Completion of the Infeasible Actions of
Others: Goal Inference by Dynamical Invariant". The engine modules live here; Pyro models
install as :mod:`goalbayes.models` and experiments as :mod:`goalbayes.experiments`.
"""

__version__ = "0.1.0"

from goalbayes.sim.pendulum import (  # noqa: E402
    EnergyController,
    Pendulum,
    Trajectory,
    ZeroController,
    simulate,
)


def __getattr__(name: str):
    # The package face re-exports the default goal model's entry point lazily, so that
    # ``import goalbayes`` stays light (no Pyro import) until inference is used.
    if name == "infer_goal":
        from goalbayes.models.goal import infer_goal

        return infer_goal
    raise AttributeError(f"module 'goalbayes' has no attribute {name!r}")


__all__ = [
    "EnergyController",
    "Pendulum",
    "Trajectory",
    "ZeroController",
    "infer_goal",
    "simulate",
    "__version__",
]
