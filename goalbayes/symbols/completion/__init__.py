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
"""

from goalbayes.symbols.completion.cells import (
    CandidateCell,
    add_cell_times,
    candidate_cells,
    candidate_seed,
    completion_cells,
    counts_cell,
    shared_counts_cell,
    single_shot_cell,
    stack_counts,
)
from goalbayes.symbols.completion.config import CONDITIONS, CompletionConfig
from goalbayes.symbols.completion.study import (
    completion_study,
    curves_from_counts,
    demo_likelihood,
    mixture_summary,
    model_direction,
    plot_curves,
    split_test,
)
from goalbayes.workflow.timing import Timer

__all__ = [
    "CONDITIONS",
    "CandidateCell",
    "CompletionConfig",
    "Timer",
    "add_cell_times",
    "candidate_cells",
    "candidate_seed",
    "completion_cells",
    "completion_study",
    "counts_cell",
    "curves_from_counts",
    "demo_likelihood",
    "mixture_summary",
    "model_direction",
    "plot_curves",
    "shared_counts_cell",
    "single_shot_cell",
    "split_test",
    "stack_counts",
]
