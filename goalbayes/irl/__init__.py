"""goalbayes.irl: the MaxEnt IRL baseline on the tile-coded pendulum (paper section 4.4),
and the tile models of the reaching arm's hand (:mod:`~goalbayes.irl.arm_mdp`, issue 17).

The pipeline, one module each: :mod:`~goalbayes.irl.tiles` (state discretisation),
:mod:`~goalbayes.irl.mdp` (a tabular MDP), :mod:`~goalbayes.irl.pendulum_mdp` (the pendulum
MDP built from the simulator's step), :mod:`~goalbayes.irl.observations` (a demonstration
as tile visits), :mod:`~goalbayes.irl.policy` (Boltzmann policies, soft backups) and
:mod:`~goalbayes.irl.maxent` (the MaxEnt fit). docs/science.md §5, Fig. 13.
"""

from goalbayes.irl.arm_mdp import HAND_MODELS, HandTiles, hand_mdp, hand_states
from goalbayes.irl.maxent import START_STATES, IRLResult, MaxEntResult, fit_maxent_irl, maxent_irl
from goalbayes.irl.mdp import TabularMDP
from goalbayes.irl.observations import (
    discretise_actions,
    empirical_visitation,
    observed_state_actions,
)
from goalbayes.irl.pendulum_mdp import build_pendulum_mdp, default_actions, demonstration_mdp
from goalbayes.irl.policy import (
    BACKUPS,
    boltzmann_log_policy,
    forward_visitation,
    soft_backward_pass,
)
from goalbayes.irl.tiles import TileCoding

__all__ = [
    "BACKUPS",
    "HAND_MODELS",
    "START_STATES",
    "HandTiles",
    "IRLResult",
    "MaxEntResult",
    "TabularMDP",
    "TileCoding",
    "boltzmann_log_policy",
    "build_pendulum_mdp",
    "default_actions",
    "demonstration_mdp",
    "discretise_actions",
    "empirical_visitation",
    "fit_maxent_irl",
    "forward_visitation",
    "hand_mdp",
    "hand_states",
    "maxent_irl",
    "observed_state_actions",
    "soft_backward_pass",
]
