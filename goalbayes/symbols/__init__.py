"""Symbols: the DoF dynamics of a movement as a Markov chain over mixture components.

docs/science.md §4.2-4.3. Layout:

* :mod:`~goalbayes.symbols.transitions`: transition counts ``H``, smoothed joint ``Q`` and
  conditional ``P`` probabilities, the multinomial (mimic) and Markov (model) likelihoods;
* :mod:`~goalbayes.symbols.method`: :class:`MethodConfig`, the one frozen configuration
  of the method (embedding, mixture, selection, smoothing, candidates) and its
  :data:`DEFAULT`;
* :mod:`~goalbayes.symbols.likelihood`: :class:`DoFLikelihood`, fitted once on the
  demonstration (delay embedding -> Weibull-gamma mixture -> symbols -> ``Q``), and the
  imitator's candidate movements (:func:`simulate_candidates`, :func:`single_swings`);
* :mod:`~goalbayes.symbols.invariance`: completion by a different body (the observed
  angular noise, natural time, an alphabet pooled over demonstration and candidates).
"""

from goalbayes._lazy import attach

# name -> the submodule it lives in; loaded on first use (goalbayes._lazy)
__getattr__, __dir__ = attach(
    __name__,
    {
        "invariance": (
            "angular_noise",
            "natural_step",
            "natural_time",
            "noise_factor",
            "pooled_likelihood",
        ),
        "likelihood": (
            "DoFLikelihood",
            "Movements",
            "as_movements",
            "simulate_candidates",
            "single_swings",
        ),
        "method": ("DEFAULT", "EXCEPTIONS", "TASK_SETTINGS", "MethodConfig", "MethodException"),
        "transitions": (
            "DEFAULT_PSEUDOCOUNT",
            "conditional_probabilities",
            "joint_probabilities",
            "markov_log_likelihood",
            "multinomial_log_likelihood",
            "transition_counts",
        ),
    },
)

__all__ = [
    "DEFAULT",
    "DEFAULT_PSEUDOCOUNT",
    "DoFLikelihood",
    "EXCEPTIONS",
    "MethodConfig",
    "MethodException",
    "Movements",
    "TASK_SETTINGS",
    "angular_noise",
    "as_movements",
    "conditional_probabilities",
    "joint_probabilities",
    "markov_log_likelihood",
    "multinomial_log_likelihood",
    "natural_step",
    "natural_time",
    "noise_factor",
    "pooled_likelihood",
    "simulate_candidates",
    "single_swings",
    "transition_counts",
]
