"""The goal_other_body experiment's smoke run (issue 29): summary keys and records.

The smoke run is the default config's ``smoke()`` (demonstration seed 15000: a mass-4
imitator at pi/8 and an arm of links 0.35 / 0.35 m, both demonstrators), computed once per
session by the ``other_body_smoke`` fixture of tests/conftest.py. It checks the pipeline,
not the science (2 candidates per goal, 3 goals).
"""

from __future__ import annotations

import math

import pytest

from goalbayes.experiments import goal_other_body as exp
from goalbayes.workflow import ConfigError


def test_smoke_summary(other_body_smoke):
    run, summary = other_body_smoke
    labels = [label for label, _, _ in exp.conditions(exp.Config().smoke())]
    assert list(summary["targets"]) == labels == ["mass4@0.3927", "arm_0.35_0.35"]
    for label in labels:
        for demo in exp.DEMONSTRATORS:
            (row,) = summary["conditions"][label][demo]
            assert row["seed"] == 15000
            assert 0.0 <= row["p_infeasible"] <= 1.0
            assert row["side"] in exp.DEMONSTRATORS
            rec = summary["targets"][label][demo]
            assert rec["n"] == 1 and 0.0 <= rec["wilson_95"][0] <= rec["wilson_95"][1] <= 1.0
    mass4 = summary["conditions"]["mass4@0.3927"]["goal_failed"][0]
    assert mass4["measures"] == ["alphabet", "noise", "time"] and mass4["alphabet"] == "pooled"
    assert math.isfinite(mass4["noise_factor"]) and mass4["noise_factor"] > 1.0
    arm = summary["conditions"]["arm_0.35_0.35"]["goal_failed"][0]
    assert arm["measures"] == ["alphabet"] and arm["noise_factor"] is None
    assert summary["body_invariance"]["body_invariance"] == "different"
    assert summary["method"]["embedding_lags"] == exp.Config().embedding_lags
    assert (run.path / "posteriors.csv").is_file() and (run.path / summary["figure"]).is_file()
    rows = exp.report_rows(summary)
    assert len(rows) == 2 * len(labels) and all(len(r) == 3 for r in rows)


def test_config_rejects_bad_values():
    with pytest.raises(ConfigError, match="bodies"):
        exp.Config(bodies=("mass8",))
    with pytest.raises(ConfigError, match="body_invariance"):
        exp.Config(body_invariance="some")
    with pytest.raises(ConfigError, match="arm_bodies"):
        exp.Config(arm_bodies=((0.45, 0.3),))


@pytest.mark.slow
def test_full_config_is_the_issues_ask():
    """configs/goal_other_body.toml: 20 held-out seeds per condition from 15000, both
    barriers, the three imitator pendulums and an arm of other link lengths."""
    from importlib import resources

    from goalbayes.workflow import load_config

    path = resources.files("goalbayes.experiments") / "configs" / "goal_other_body.toml"
    config = load_config(exp.Config, path)
    assert config.num_seeds == 20 and config.seed >= 15000
    assert config.thetas == pytest.approx((math.pi / 8, math.pi / 6))
    assert set(config.bodies) == {"same", "mass4", "length2"}
    assert config.arm_bodies and config.body_invariance == "different"
