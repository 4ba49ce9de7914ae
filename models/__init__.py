"""Pyro generative programs of goalbayes (pure: no I/O); installed as ``goalbayes.models``.

* :mod:`goalbayes.models.goal` -- the DoF-dynamics goal model (observed per-swing transition
  counts, Dirichlet-multinomial through a shared uncertain chain) and :func:`infer_goal`;
* :mod:`goalbayes.models.goal_table` -- the stated likelihood and the cache of simulator
  output (:class:`LikelihoodTable`); :mod:`goalbayes.models.transition_rows` -- the
  observation distribution ``TransitionRows``;
* :mod:`goalbayes.models.kinematic` -- the turning-point (kinematic) and composite models;
* :mod:`goalbayes.models.priors` -- priors usable with every engine (``ScaledBeta``);
* :mod:`goalbayes.models.dimension`, :mod:`goalbayes.models.irl` -- the Weibull-gamma
  mixture and the Bayesian IRL model (``infer_goal(demo, model="irl")``);
* :mod:`goalbayes.models.settings` -- the config bases of the goal experiments.

``infer_goal(demo, model=...)`` takes ``"dof"``, ``"kinematic"``, ``"composite"``,
``"irl"`` or a user's Pyro program (its convention is in :func:`~goalbayes.models.goal
.infer_goal`'s docstring); every model returns a :class:`~goalbayes.inference.GoalPosterior`.
"""
