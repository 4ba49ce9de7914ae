"""Studies: the designs the experiments share, one layer above the stages (docs/design.md §2).

A study composes the stages (:mod:`goalbayes.sim`, :mod:`goalbayes.features`,
:mod:`goalbayes.dimension`, :mod:`goalbayes.symbols`, ...) with the workflow (configs, seeds,
the cache, timers) into the computation several experiments run:

- :mod:`goalbayes.studies.completion`: action completion (Figs. 10-12 and the ablations);
- :mod:`goalbayes.studies.recognition`: Simulation I, the recognition of Figs. 6-8 and its
  sensitivity study.

The stages never import a study or the workflow; a study never imports a goal model or an
experiment.
"""
