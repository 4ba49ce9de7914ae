"""The names a user chooses among, one tuple each (docs/design.md §2).

Every check of an engine or simulator-backend name imports its tuple from here, so the
choices are written once; this module imports nothing, so the command line's ``--help``
and a config's validation stay cheap. The goal models' names are the keys of the model
registry (:data:`goalbayes.models.registry.MODELS`), a fact of the models layer.
"""

__all__ = ["BACKENDS", "ENGINES"]

#: Inference engines of :func:`goalbayes.inference.run_engine` (and ``infer_goal``).
ENGINES: tuple[str, ...] = ("grid", "svi", "importance")
#: Simulator backends of :func:`goalbayes.sim.simulate`.
BACKENDS: tuple[str, ...] = ("eager", "compiled", "numba")
