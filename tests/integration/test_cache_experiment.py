"""The cache on a real experiment: Fig. 10's fitted mixture and simulated candidates are
stored (without pickle) and read back to the same numbers; a changed parameter misses."""

from __future__ import annotations

import numpy as np

from goalbayes.experiments import fig10_completion
from goalbayes.workflow import execute
from goalbayes.workflow.cache import Cache


def _run(tmp_path, tag, cache, **changes):
    cfg = fig10_completion.Config().smoke().replace(conditions=("same",), **changes)
    run, summary = execute(
        fig10_completion.NAME, fig10_completion.main, cfg, tmp_path / tag, cache=cache
    )
    return summary, dict(np.load(run / "fig10_loglik.npz"))


def test_fig10_mixture_and_candidates_are_cached(tmp_path, fig10_smoke):
    ref_run, ref_summary = fig10_smoke  # all conditions; "same" is computed the same way
    ref_same = dict(np.load(ref_run / "fig10_loglik.npz"))["same"]
    cache = Cache(tmp_path / "cache")
    first = _run(tmp_path, "first", cache)
    assert cache.misses == {"demo_likelihood": 1, "candidates": 7} and not cache.hits
    assert not list((tmp_path / "cache").rglob("*.pkl"))
    second = _run(tmp_path, "second", cache)
    assert cache.hits == {"demo_likelihood": 1, "candidates": 7}
    for summary, curves in (first, second):
        assert summary["conditions"]["same"] == ref_summary["conditions"]["same"]
        np.testing.assert_array_equal(curves["same"], ref_same)

    # a mixture parameter misses the fitted mixture but reuses the candidates
    _run(tmp_path, "k5", cache, n_neighbors=5)
    assert cache.misses["demo_likelihood"] == 2 and cache.hits["candidates"] == 14
    # a body parameter misses both
    _run(tmp_path, "noise", cache, noise_std=0.7)
    assert cache.misses == {"demo_likelihood": 3, "candidates": 14}
