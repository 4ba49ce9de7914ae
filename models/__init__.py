"""Pyro generative programs of goalbayes (pure: no I/O); installed as ``goalbayes.models``.

* :mod:`goalbayes.models.goal` -- :func:`infer_goal`, the one path through every model;
* :mod:`goalbayes.models.registry` -- one declaration per goal model (:data:`GOAL_MODELS`,
  :data:`MODELS`): its programs, observed sites and supported bodies;
* :mod:`goalbayes.models.programs` -- the Pyro programs of the DoF-dynamics goal model
  (observed per-swing transition counts, Dirichlet-multinomial through a shared uncertain
  chain), the kinematic (turning-point) model and the composite of both;
* :mod:`goalbayes.models.inputs` -- what a model hands the engines and the posterior (the
  builders of each body's inputs, the one infeasible-region predicate, the observables);
* :mod:`goalbayes.models.goal_table` -- the stated likelihood and the cache of simulator
  output (:class:`LikelihoodTable`); :mod:`goalbayes.models.body_table` -- any body's;
  :mod:`goalbayes.models.transition_rows` -- the observation distribution ``TransitionRows``;
  :mod:`goalbayes.models.kinematic` -- the turning-point table;
* :mod:`goalbayes.models.priors` -- priors usable with every engine (``ScaledBeta``);
* :mod:`goalbayes.models.dimension`, :mod:`goalbayes.models.irl` -- the Weibull-gamma
  mixture and the Bayesian IRL model (``infer_goal(demo, model="irl")``);
* :mod:`goalbayes.models.online` -- goal inference as the action unfolds: the causal mode
  (alphabet and chains from the body alone, cached), :class:`OnlineGoalPosterior` (a
  posterior after every swing) and :func:`infer_goal_online`;
* :mod:`goalbayes.models.settings` -- the config bases of the goal experiments.

``infer_goal(demo, model=...)`` takes a name of :data:`~goalbayes.models.registry.MODELS`
(``"dof"``, ``"kinematic"``, ``"composite"``, ``"irl"``) or a user's Pyro program (its
convention is in :func:`~goalbayes.models.goal.infer_goal`'s docstring); every model returns
a :class:`~goalbayes.inference.GoalPosterior`.
"""
