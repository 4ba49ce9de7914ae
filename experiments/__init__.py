"""Experiments: one module per paper figure or table.

Each module defines ``NAME``, ``DESCRIPTION``, a frozen ``Config`` (a
:class:`goalbayes.workflow.ExperimentConfig` with a ``smoke()`` variant) and
``main(config, run) -> dict``; an experiment of :data:`REPRODUCE` (every paper figure, a
name starting with ``fig``, and the others listed there) also declares ``PAPER`` (what the
paper, or the issue that asked for it, reports) and ``report_rows(summary)`` (its rows of
``report.md``, see :mod:`goalbayes.workflow.report`). Run one with ``goalbayes run NAME`` or
``python -m goalbayes.experiments.NAME``. Every module must be listed here: a test runs
each listed experiment in smoke mode and fails on a module that is not listed.
"""

from __future__ import annotations

import importlib
from types import ModuleType

#: name -> one-line description; the module is ``goalbayes.experiments.<name>``.
EXPERIMENTS: dict[str, str] = {
    "fig04_demonstrations": (
        "Fig. 4: angle and energy of goal-failed vs goal-achieved demonstrations"
    ),
    "fig06_recognition": "Figs. 6-8: recognising goal-failed vs goal-achieved actions by feature",
    "recognition_sensitivity": (
        "Figs. 6-8 sensitivity: recognition accuracy over sigma, K and method variants"
    ),
    "fig10_completion": (
        "Fig. 10: DoF-dynamics log-likelihood over the goal G, three imitator bodies"
    ),
    "fig11_hypothetical_bounds": "Fig. 11: log-likelihood over G under hypothetical bounds",
    "fig12_single_shot": "Fig. 12: single-shot completion from 30 one-swing demonstrations",
    "completion_ablations": "Ablation table of Fig. 10: K, noise, lags, pseudocount, direction",
    "completion_seeds": "Fig. 10 over held-out demonstration seeds: correct-sign rate and median t",
    "fig13_irl": "Fig. 13: MaxEnt IRL reward map of the goal-failed demonstration (64 x 64)",
    "irl_vs_dof": "Bayesian IRL vs the DoF goal model: P(G < theta_min) and posterior means",
    "goal_posterior": "Main job: posterior over the goal G of a demonstration (grid/SVI/IS)",
    "goal_targets": "P(G < theta_min) over demonstration seeds, goal-failed vs goal-achieved",
    "sbc_goal": "Simulation-based calibration of the goal posterior (rank histograms)",
    "model_comparison": "DoF, kinematic, composite and IRL goal models: P(infeasible), mean, elpd",
    "arm_recognition": (
        "Arm Simulation I: recognising goal-failed vs goal-achieved reaches by feature"
    ),
    "arm_completion": "Arm Simulation II: DoF-dynamics likelihood and P(goal beyond the wall)",
    "goal_other_body": (
        "Goal posterior of an imitator with another body: mass 4, length 2, another arm"
    ),
    "peer_comparison": (
        "goalbayes vs sbi's NPE, NLE and rejection ABC: calibration, side answer, cost"
    ),
    "online_posterior": "Goal posterior after every swing of an angle series, as it arrives",
    "online_decision": (
        "Online goal posterior: time to decision after every swing, beside kinematic"
    ),
}


#: What ``goalbayes reproduce`` runs and report.md shows: every paper figure, the
#: comparison of the goal models, then the second body (issue 17: the two-link arm's
#: Simulations I and II, reproduce-sized by default), then the imitators with another body
#: (issue 29), then goalbayes beside simulation-based inference (issue 24), then the online
#: posterior's time to decision (issue 25). Each declares
#: ``PAPER`` and ``report_rows``.
REPRODUCE: tuple[str, ...] = (
    *sorted(name for name in EXPERIMENTS if name.startswith("fig")),
    "model_comparison",
    "arm_recognition",
    "arm_completion",
    "goal_other_body",
    "peer_comparison",
    "online_decision",
)


def load(name: str) -> ModuleType:
    """Import the experiment module ``name``; ValueError for an unknown name."""
    if name not in EXPERIMENTS:
        known = ", ".join(sorted(EXPERIMENTS))
        raise ValueError(f"unknown experiment {name!r}; known experiments: {known}")
    return importlib.import_module(f"goalbayes.experiments.{name}")


#: The experiments of :data:`REPRODUCE` whose time is in one large grid of independent
#: cells (Fig. 6's replicates, Fig. 10's and Fig. 11's candidate cells): on a process pool
#: they run first, in this process, their cells spread over the workers; every other
#: experiment then runs whole, one per worker (:func:`goalbayes.workflow.execute_many`).
REPRODUCE_IN_CELLS: frozenset[str] = frozenset(
    {"fig06_recognition", "fig10_completion", "fig11_hypothetical_bounds"}
)

#: Rough seconds of each experiment of :data:`REPRODUCE` at its default config on one
#: single-threaded worker (a cold `goalbayes reproduce` on this 2-core machine, relative
#: to each other: the load was high), so that the longest whole experiments go to the
#: workers first and the two finish close together.
REPRODUCE_SECONDS: dict[str, float] = {
    "fig04_demonstrations": 3,
    "fig06_recognition": 130,
    "fig10_completion": 40,
    "fig11_hypothetical_bounds": 32,
    "fig12_single_shot": 6,
    "fig13_irl": 3,
    "model_comparison": 55,
    "arm_recognition": 95,
    "arm_completion": 57,
    "goal_other_body": 66,
    "peer_comparison": 30,
    "online_decision": 50,
}


def reproduce_order(jobs: list) -> list:
    """``(module, config, out)`` jobs: those of :data:`REPRODUCE_IN_CELLS` in their order,
    then the others by :data:`REPRODUCE_SECONDS`, longest first (unknown ones last)."""
    cells = [j for j in jobs if j[0].NAME in REPRODUCE_IN_CELLS]
    rest = [j for j in jobs if j[0].NAME not in REPRODUCE_IN_CELLS]
    rest.sort(key=lambda j: -REPRODUCE_SECONDS.get(j[0].NAME, 0.0))
    return cells + rest
