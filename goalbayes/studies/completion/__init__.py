"""Action completion: score candidate goals by the DoF dynamics of simulated actions.

The science shared by the completion experiments (paper 4.1-4.3; docs/science.md §3-4):

1. the demonstration is simulated and its :class:`~goalbayes.symbols.likelihood.DoFLikelihood`
   fitted once (:func:`demo_likelihood`, through the cache);
2. for every candidate goal ``G`` of the grid, the imitator simulates ``num_actions``
   actions with its own body (one :class:`CandidateCell` per ``(body, G)``);
3. each cell's actions are symbolised by the demonstration's mixture and their transitions
   counted (:func:`counts_cell`), or, for single-shot completion, each one-swing action is
   scored (:func:`single_shot_cell`);
4. the counts give both directions of the likelihood (:func:`curves_from_counts`) and the
   log-likelihoods of goals below / above the bound are compared by a t-test
   (:func:`split_test`).

:class:`CompletionConfig` extends the demonstrators' settings every experiment shares
(:class:`goalbayes.workflow.DemonstrationConfig`: the goal-failed demonstrator runs G = 0,
the goal-achieved one G = theta_min) with the imitator's grid and the method settings of
completion.

:class:`CompletionStudyConfig` adds the body-invariance option of Fig. 10's study (the
imitator's noise matched to the demonstration, its actions sampled in natural time, an
alphabet pooled over demonstration and candidates; :mod:`goalbayes.symbols.invariance`,
:mod:`~goalbayes.studies.completion.bodies`, notes/body_invariance_report.md).
"""

from goalbayes._lazy import attach

# name -> the submodule it lives in; loaded on first use (goalbayes._lazy)
__getattr__, __dir__ = attach(
    __name__,
    {
        "bodies": (
            "imitator_plan",
            "observed_length",
            "pooled_demo_likelihood",
        ),
        "cells": (
            "CandidateCell",
            "ImitatorPlan",
            "add_cell_times",
            "candidate_cells",
            "candidate_seed",
            "cell_candidates",
            "completion_cells",
            "counts_cell",
            "shared_counts_cell",
            "single_shot_cell",
            "stack_counts",
        ),
        "config": (
            "BODY_INVARIANCE",
            "CONDITIONS",
            "INVARIANCE_MEASURES",
            "CompletionConfig",
            "CompletionStudyConfig",
        ),
        "study": (
            "completion_study",
            "curves_from_counts",
            "demo_likelihood",
            "demo_likelihood_fields",
            "mixture_summary",
            "model_direction",
            "plot_curves",
            "split_test",
        ),
    },
)

__all__ = [
    "BODY_INVARIANCE",
    "CONDITIONS",
    "INVARIANCE_MEASURES",
    "CandidateCell",
    "CompletionConfig",
    "CompletionStudyConfig",
    "ImitatorPlan",
    "add_cell_times",
    "candidate_cells",
    "candidate_seed",
    "cell_candidates",
    "completion_cells",
    "completion_study",
    "counts_cell",
    "curves_from_counts",
    "demo_likelihood",
    "demo_likelihood_fields",
    "imitator_plan",
    "mixture_summary",
    "model_direction",
    "observed_length",
    "plot_curves",
    "pooled_demo_likelihood",
    "shared_counts_cell",
    "single_shot_cell",
    "split_test",
    "stack_counts",
]
