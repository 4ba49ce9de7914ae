"""goalbayes: infer the goal behind an observed (possibly failed) action.

Implements and extends Torii & Hidaka (2021), "Completion of the Infeasible Actions of
Others: Goal Inference by Dynamical Invariant". The engine modules live here; Pyro models
install as :mod:`goalbayes.models` and experiments as :mod:`goalbayes.experiments`.
"""

__version__ = "0.1.0"

from goalbayes.pendulum import (  # noqa: E402
    EnergyController,
    Pendulum,
    Trajectory,
    ZeroController,
    simulate,
)

__all__ = [
    "EnergyController",
    "Pendulum",
    "Trajectory",
    "ZeroController",
    "simulate",
    "__version__",
]
