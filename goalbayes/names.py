"""The names a user chooses among, one tuple each (docs/design.md §2).

Every check of an engine or simulator-backend name imports its tuple from here, so the
choices are written once; this module imports nothing, so the command line's ``--help``
and a config's validation stay cheap (no torch). The goal models' names are the keys of the
model registry (:data:`goalbayes.models.registry.MODELS`), a fact of the models layer.
"""

__all__ = ["BACKENDS", "DEFAULT_BACKEND", "ENGINES", "REFERENCE_BACKEND"]

#: Inference engines of :func:`goalbayes.inference.run_engine` (and ``infer_goal``).
ENGINES: tuple[str, ...] = ("grid", "svi", "importance")

#: The simulator's fast default: the whole time loop in one numba kernel.
DEFAULT_BACKEND = "numba"
#: The simulator's tested reference: plain torch, one step at a time.
REFERENCE_BACKEND = "eager"
#: Every backend of :func:`goalbayes.sim.simulate` (``"compiled"``: chunks of steps fused by
#: ``torch.compile``); re-exported as :data:`goalbayes.sim.BACKENDS`.
BACKENDS: tuple[str, ...] = (REFERENCE_BACKEND, "compiled", DEFAULT_BACKEND)
