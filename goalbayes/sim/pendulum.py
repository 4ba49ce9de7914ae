"""Former home of the pendulum simulator, kept importable for callers not yet moved.

The code now lives in :mod:`goalbayes.sim.body`, :mod:`goalbayes.sim.dynamics`,
:mod:`goalbayes.sim.simulator`, :mod:`goalbayes.sim.trajectory` and
:mod:`goalbayes.sim.rewards`; import from :mod:`goalbayes.sim` instead.
"""

from goalbayes.sim.body import (  # noqa: F401
    DTYPE,
    Controller,
    EnergyController,
    Param,
    Pendulum,
    ZeroController,
)
from goalbayes.sim.dynamics import energy, wrap_angle  # noqa: F401
from goalbayes.sim.rewards import (  # noqa: F401
    degree_of_optimality,
    reward_swing_up,
    reward_swing_up_no_hit,
)
from goalbayes.sim.simulator import BACKENDS, NOISE_BLOCK, simulate, trial_generator  # noqa: F401
from goalbayes.sim.trajectory import Trajectory  # noqa: F401
