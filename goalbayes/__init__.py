"""goalbayes: infer the goal behind an observed (possibly failed) action.

Implements and extends Torii & Hidaka (2021), "Completion of the Infeasible Actions of
Others: Goal Inference by Dynamical Invariant". The engine lives in stage subpackages
(:mod:`goalbayes.sim`, :mod:`goalbayes.dimension`, :mod:`goalbayes.symbols`,
:mod:`goalbayes.inference`, :mod:`goalbayes.irl`) and the workflow layer in
:mod:`goalbayes.workflow`; Pyro models install as :mod:`goalbayes.models` and experiments
as :mod:`goalbayes.experiments` (docs/design.md §1).

The names below load on first use, so that ``import goalbayes`` (and the command line's
``--help``) does not import torch or Pyro.
"""

__version__ = "0.1.0"

#: Public name -> module it lives in.
_LAZY = {
    "EnergyController": "goalbayes.sim",
    "Pendulum": "goalbayes.sim",
    "Trajectory": "goalbayes.sim",
    "ZeroController": "goalbayes.sim",
    "simulate": "goalbayes.sim",
    "Body": "goalbayes.sim",
    "ReachController": "goalbayes.sim",
    "TwoLinkArm": "goalbayes.sim",
    "infer_goal": "goalbayes.models.goal",
    "infer_goal_online": "goalbayes.models.online",
    "OnlineGoalPosterior": "goalbayes.models.online",
    "GoalPosterior": "goalbayes.inference",
    "load_series": "goalbayes.sim.io",
}


def __getattr__(name: str):
    if name in _LAZY:
        import importlib

        value = getattr(importlib.import_module(_LAZY[name]), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module 'goalbayes' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_LAZY))


__all__ = [
    "Body",
    "EnergyController",
    "GoalPosterior",
    "OnlineGoalPosterior",
    "Pendulum",
    "ReachController",
    "Trajectory",
    "TwoLinkArm",
    "ZeroController",
    "infer_goal",
    "infer_goal_online",
    "load_series",
    "simulate",
    "__version__",
]
