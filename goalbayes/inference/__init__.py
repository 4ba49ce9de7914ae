"""Posterior object and inference engines over any Pyro model (docs/design.md §1-2).

:class:`GoalPosterior` (one class for every model and engine) lives in
:mod:`goalbayes.inference.posterior`; the engines (exact grid enumeration, SVI, importance
sampling) in :mod:`goalbayes.inference.engines`.
"""

from goalbayes.inference.engines import (
    OBS_PLATE,
    enumerate_posterior,
    enumeration_marginals,
    importance_posterior,
    svi_posterior,
)
from goalbayes.inference.posterior import GoalPosterior, Posterior, weighted_hdi

__all__ = [
    "OBS_PLATE",
    "GoalPosterior",
    "Posterior",
    "enumerate_posterior",
    "enumeration_marginals",
    "importance_posterior",
    "svi_posterior",
    "weighted_hdi",
]
