"""Completion by a different body: the imitator's plan and its pooled alphabet.

The body-invariance measures of :mod:`goalbayes.symbols.invariance` as Fig. 10's study uses
them (:class:`~goalbayes.studies.completion.config.CompletionStudyConfig`;
notes/body_invariance_report.md):

* :func:`imitator_plan`: from the demonstration it observes, the imitator of one condition
  estimates the torque noise that matches the demonstrator's angular noise (``"noise"``)
  and the natural-time sampling step of its body (``"time"``);
* :func:`pooled_demo_likelihood`: the demonstration's likelihood in the alphabet fitted on
  the demonstration's K-NN distance rows plus as many rows drawn from that body's candidate
  cells (``"alphabet"``), through the cache.

Every random draw has its own child seed of the config's seed: the calibration actions
(``"noise-calibration", condition``) and the pooled rows (``"pooled-rows", condition``).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from typing import Any

import numpy as np

from goalbayes.features import delay_embed
from goalbayes.sim import Trajectory
from goalbayes.studies.completion.cells import (
    CandidateCell,
    ImitatorPlan,
    _scoring_code,
    cell_candidates,
)
from goalbayes.studies.completion.config import CompletionStudyConfig
from goalbayes.symbols.invariance import (
    angles_from_positions,
    calibration_trajectory,
    draw_rows,
    natural_step,
    noise_factor,
    pooled_likelihood,
    row_distances,
)
from goalbayes.symbols.likelihood import DoFLikelihood
from goalbayes.workflow.cache import Cache, cached, source_digest
from goalbayes.workflow.seeds import child_seed, numpy_rng

__all__ = ["imitator_plan", "observed_length", "pooled_demo_likelihood"]


def observed_length(demonstration: Trajectory) -> float:
    """The demonstrator's length as the observer sees it: the mean radius of its positions."""
    pos = demonstration.positions().numpy()
    return float(np.linalg.norm(pos, axis=-1).mean())


def imitator_plan(
    config: CompletionStudyConfig, condition: str, demonstration: Trajectory
) -> ImitatorPlan | None:
    """How the imitator of ``condition`` simulates its candidates, or None (today's way).

    Args:
        config: The study settings (:meth:`CompletionStudyConfig.invariance_measures_of`
            says which measures apply to ``condition``).
        condition: The imitator body, a key of ``CONDITIONS``.
        demonstration: The demonstration the imitator observes (one trial, transient
            dropped); only its positions are used.

    Returns:
        An :class:`ImitatorPlan`: with ``"time"``, candidates sampled every
        ``dt sqrt(l / l_demo)`` (``l_demo`` from the positions) with the demonstration's
        number of samples; with ``"noise"``, ``noise_std`` set to
        :func:`~goalbayes.symbols.invariance.noise_factor` of the demonstration's angles
        and of one calibration action per candidate goal at noise 1, sampled the same way.
    """
    measures = config.invariance_measures_of(condition)
    if not measures:
        return None
    body = config.imitator_body(condition)
    num_samples = int(demonstration.num_steps)
    duration, transient, step = config.duration, config.transient, None
    if "time" in measures:
        h = natural_step(config.dt, float(body.length), observed_length(demonstration))
        if not math.isclose(h, config.dt, rel_tol=1e-9):
            step, ratio = h, h / config.dt
            transient = config.transient * ratio
            # (num_samples - 1) h after the first kept sample, plus two steps of margin.
            duration = transient + num_samples * h + 2 * config.dt
    factor = None
    if "noise" in measures:
        calibration = calibration_trajectory(
            body,
            config.goals,
            seed=child_seed(config.seed, "noise-calibration", condition),
            duration=duration,
            transient=transient,
            dt=config.dt,
            sample_step=step,
            num_samples=num_samples if step is not None else None,
            backend=config.backend,
        )
        factor = noise_factor(
            angles_from_positions(demonstration.positions()),
            angles_from_positions(calibration.positions()),
        )
        body = dataclasses.replace(body, noise_std=factor)
    return ImitatorPlan(
        body=body,
        duration=float(duration),
        transient=float(transient),
        sample_step=step,
        num_samples=num_samples if step is not None else None,
        noise_factor=factor,
        measures=tuple(sorted(measures)),
    )


def pooled_demo_likelihood(
    config: CompletionStudyConfig,
    likelihood: DoFLikelihood,
    likelihood_fields: dict[str, Any],
    demonstration: Trajectory,
    condition: str,
    cells: Sequence[CandidateCell],
    cache: Cache | None,
) -> DoFLikelihood:
    """The demonstration's likelihood in the alphabet pooled with one body's candidates.

    The demonstration's ``R`` embedded rows are pooled with ``R`` rows drawn uniformly,
    without replacement, from every action of ``cells`` (generator ``numpy_rng(seed,
    "pooled-rows", condition)``), each row's neighbours searched within its own action
    (:func:`~goalbayes.symbols.invariance.pooled_likelihood`). Cached under the
    demonstration's likelihood fields plus every cell's simulation fields.

    Args:
        config: The study settings.
        likelihood: The demonstration's own likelihood.
        likelihood_fields: Its cache fields (what determines it).
        demonstration: The demonstration it was fitted on.
        condition: The imitator body.
        cells: The body's candidate cells, in goal order.
        cache: The run's cache, or None.

    Returns:
        The pooled :class:`DoFLikelihood`.
    """
    fields = {
        **likelihood_fields,
        "kind": "pooled_likelihood",
        "code": source_digest(*_scoring_code()),
        "condition": condition,
        "rows_seed": child_seed(config.seed, "pooled-rows", condition),
        "candidates": [
            {**c.simulation_fields(), "sample_step": c.sample_step, "num_samples": c.num_samples}
            for c in cells
        ],
    }
    lags = likelihood.embedding_lags

    def compute() -> DoFLikelihood:
        demo_pos = demonstration.positions().numpy()
        demo_rows = demo_pos.shape[-2] - lags + 1
        first = cell_candidates(cells[0]).positions().numpy()
        per_action = first.shape[-2] - lags + 1
        n_actions = [int(np.prod(first.shape[:-2]))] + [c.num_actions for c in cells[1:]]
        rng = numpy_rng(config.seed, "pooled-rows", condition)
        picks = draw_rows(rng, [per_action] * int(sum(n_actions)), demo_rows)
        offsets = np.cumsum([0, *n_actions])
        rows, n_ref = [], None
        for c, cell in enumerate(cells):
            mine = picks[(picks[:, 0] >= offsets[c]) & (picks[:, 0] < offsets[c + 1])]
            if not len(mine):
                continue
            pos = first if c == 0 else cell_candidates(cell).positions().numpy()
            pos = pos.reshape(-1, *pos.shape[-2:])
            for action in np.unique(mine[:, 0]):
                embedded = delay_embed(pos[action - offsets[c]], lags)
                which = mine[mine[:, 0] == action, 1]
                dist, n_ref = row_distances(likelihood.mixture, embedded, which)
                rows.append(dist)
        return pooled_likelihood(likelihood, demo_pos, np.concatenate(rows), int(n_ref))

    return cached(cache, "pooled_likelihood", fields, compute)
