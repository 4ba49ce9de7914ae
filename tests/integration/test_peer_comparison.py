"""The peer_comparison experiment's smoke run (shared session fixture ``smoke_run``)."""

from __future__ import annotations

import json

import pytest

pytest.importorskip("sbi")


def test_peer_comparison_smoke(smoke_run):
    run, s = smoke_run("peer_comparison")
    from goalbayes.experiments.peer_comparison import METHODS, Config, summary_table

    config = Config().smoke()
    assert [r["method"] for r in s["table"]] == list(METHODS)
    assert s["num_demonstrations"] == 2 and len(s["rows"]) == 2 * len(METHODS)
    for r in s["table"]:
        assert 0 <= r["pass_rate"] <= 1 and r["pass_ci"][0] <= r["pass_rate"] <= r["pass_ci"][1]
        assert 0 <= r["brier"] <= 1 and r["log_score"] <= 0 and r["cpu_per_demo"] > 0
        assert (r["w1_seeds"] is None) == (r["method"] not in config.w1_methods)
    for row in s["rows"]:  # every method's posterior on the one grid, truth on it
        assert row["log_score"] > -700
    # the table is a function of the rows alone (the rows of several runs can be merged)
    assert json.dumps(summary_table(s["rows"], config)) == json.dumps(s["table"])  # NaN-safe
    for name in ("peer_comparison.png", "peer_comparison.md", "peer_comparison.csv"):
        assert (run / name).exists()
