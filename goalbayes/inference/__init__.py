"""Posterior object and inference engines over any Pyro model (docs/design.md §1-2).

:class:`GoalPosterior` (one class for every model and engine) lives in
:mod:`goalbayes.inference.posterior`; the engines (exact grid enumeration, SVI, importance
sampling, and :func:`run_engine`, the one dispatch by name) in
:mod:`goalbayes.inference.engines`.
"""

import warnings as _warnings

from goalbayes.inference.engines import (
    OBS_PLATE,
    enumerate_posterior,
    enumeration_marginals,
    importance_posterior,
    run_engine,
    svi_posterior,
)
from goalbayes.inference.posterior import (
    EngineResult,
    GoalPosterior,
    InfeasibleGoals,
    weighted_hdi,
)
from goalbayes.names import ENGINES

__all__ = [
    "ENGINES",
    "OBS_PLATE",
    "EngineResult",
    "GoalPosterior",
    "InfeasibleGoals",
    "enumerate_posterior",
    "enumeration_marginals",
    "importance_posterior",
    "run_engine",
    "svi_posterior",
    "weighted_hdi",
]


def __getattr__(name: str):
    if name == "Posterior":  # the old name, kept one release with a warning
        _warnings.warn(
            "goalbayes.inference.Posterior is deprecated; use goalbayes.GoalPosterior",
            FutureWarning,
            stacklevel=2,
        )
        return GoalPosterior
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
