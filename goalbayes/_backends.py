"""The simulator's backends, named once (re-exported as :data:`goalbayes.sim.BACKENDS`).

A module of its own, importing nothing, so that the configs of
:mod:`goalbayes.workflow.config` (read by the command line) name the backends without
importing torch.
"""

__all__ = ["BACKENDS", "DEFAULT_BACKEND", "REFERENCE_BACKEND"]

#: The fast default: the whole time loop in one numba kernel.
DEFAULT_BACKEND = "numba"
#: The tested reference: plain torch, one step at a time.
REFERENCE_BACKEND = "eager"
#: Every backend of :func:`goalbayes.sim.simulate` (``"compiled"``: chunks of steps fused by
#: ``torch.compile``).
BACKENDS: tuple[str, ...] = (REFERENCE_BACKEND, "compiled", DEFAULT_BACKEND)
