"""The content-addressed cache: hits, misses on a changed parameter, safe corruption."""

from __future__ import annotations

import json

import numpy as np

from goalbayes.experiments import fig10_completion
from goalbayes.workflow.cache import Cache, cached, config_hash
from goalbayes.workflow.runs import execute


def test_config_hash_is_stable_and_sensitive():
    a = {"x": 1.0, "y": [1, 2], "z": "s"}
    assert config_hash(a) == config_hash(dict(reversed(list(a.items()))))
    assert config_hash(a) != config_hash({**a, "x": 1.0000001})
    assert config_hash({"x": 1}) != config_hash({"x": 1.0})
    assert config_hash({"v": np.float64(0.5)}) == config_hash({"v": 0.5})


def test_get_or_compute_hits_and_misses(tmp_path):
    cache = Cache(tmp_path / "c")
    calls = []

    def compute(v):
        calls.append(v)
        return {"value": v}

    assert cache.get_or_compute("ns", {"k": 1}, lambda: compute(1)) == {"value": 1}
    assert cache.get_or_compute("ns", {"k": 1}, lambda: compute(9)) == {"value": 1}
    assert cache.get_or_compute("ns", {"k": 2}, lambda: compute(2)) == {"value": 2}
    assert calls == [1, 2] and cache.hits == {"ns": 1} and cache.misses == {"ns": 2}
    # a corrupt entry is a miss, then repaired
    cache.path("ns", {"k": 1}).write_bytes(b"garbage")
    assert cache.get_or_compute("ns", {"k": 1}, lambda: compute(3)) == {"value": 3}
    assert Cache(tmp_path / "c").get("ns", {"k": 1}) == (True, {"value": 3})
    assert cached(None, "ns", {"k": 1}, lambda: 7) == 7
    assert json.loads(cache.path("ns", {"k": 2}).with_suffix(".json").read_text()) == {"k": 2}


def _run(tmp_path, tag, cache, **changes):
    cfg = fig10_completion.Config().smoke().replace(conditions=("same",), **changes)
    run, summary = execute(
        fig10_completion.NAME, fig10_completion.main, cfg, tmp_path / tag, cache=cache
    )
    summary.pop("timing_s")
    return summary, dict(np.load(run / "fig10_loglik.npz"))


def test_fig10_mixture_and_candidates_are_cached(tmp_path):
    ref = _run(tmp_path, "nocache", None)
    cache = Cache(tmp_path / "cache")
    first = _run(tmp_path, "first", cache)
    assert cache.misses == {"demo_likelihood": 1, "candidates": 7} and not cache.hits
    second = _run(tmp_path, "second", cache)
    assert cache.hits == {"demo_likelihood": 1, "candidates": 7}
    for got in (first, second):
        assert got[0] == ref[0]
        np.testing.assert_array_equal(got[1]["same"], ref[1]["same"])

    # a mixture parameter misses the fitted mixture but reuses the candidates
    _run(tmp_path, "k5", cache, n_neighbors=5)
    assert cache.misses["demo_likelihood"] == 2 and cache.hits["candidates"] == 14
    # a body parameter misses both
    _run(tmp_path, "noise", cache, noise_std=0.7)
    assert cache.misses == {"demo_likelihood": 3, "candidates": 14}
