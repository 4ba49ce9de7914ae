"""The arm experiments' smoke runs (arm_recognition, arm_completion): summary properties.

Each smoke run is the default config's ``smoke()`` (demonstration seed 10000), computed once
per session by the ``smoke_run`` fixture of tests/conftest.py.
"""

from __future__ import annotations

import math

import pytest

from goalbayes.experiments import arm_completion, arm_recognition


def test_recognition_smoke_summary(smoke_run):
    run, summary = smoke_run("arm_recognition")
    acc = summary["accuracy"]
    assert set(acc) == set(arm_recognition.FEATURES)
    for f, a in acc.items():
        assert 0.0 <= a["mean"] <= 1.0, f
    # Smoke (one replicate of 10 s, seed 10000): the goal-failed hand touches the wall in
    # every reach, the goal-achieved one in none (measured 1.0 and 0.0).
    assert summary["contact_reach_fraction"]["goal_failed"] >= 0.9
    assert summary["contact_reach_fraction"]["goal_achieved"] <= 0.1
    assert summary["best_apparent"] in arm_recognition.APPARENT
    assert (run.path / "accuracy.csv").is_file()
    assert any(run.path.glob("arm_recognition.*"))


def test_completion_smoke_summary(smoke_run):
    run, summary = smoke_run("arm_completion")
    demos = summary["demonstrations"]
    assert set(demos) == set(arm_completion.DEMONSTRATORS)
    grid = summary["goals"]
    for who in arm_completion.DEMONSTRATORS:
        (d,) = demos[who]  # one demonstration seed in the smoke run
        assert d["seed"] == 10000
        assert len(d["posterior"]) == len(grid) == len(d["mimic_mean"])
        assert math.isclose(sum(d["posterior"]), 1.0, rel_tol=1e-9)
        assert -1e-12 <= d["prob_infeasible"] <= 1.0 + 1e-12  # a sum of probabilities
    # The sign the smoke run shows (4 goals, 2 actions each, 10-s actions; measured
    # t = +5.1 and -2.4): goals beyond the wall score higher for the goal-failed
    # demonstration and lower for the goal-achieved one.
    assert demos["goal_failed"][0]["mimic_sign"] == 1.0
    assert demos["goal_achieved"][0]["mimic_sign"] == -1.0
    assert demos["goal_failed"][0]["prob_infeasible"] >= 0.95
    # the pass counts and their 90 % Wilson intervals (one seed: 1/1 is [1 / (1 + z^2), 1],
    # z = 1.6449, by hand 0.2699)
    rec = summary["targets"]["goal_failed"]
    assert (rec["passed"], rec["n"]) == (1, 1) and rec["ci"][0] == pytest.approx(0.2699, abs=1e-4)
    assert summary["method"]["embedding_lags"] == arm_completion.Config().lags
    # MaxEnt IRL on the reach coordinate's tiles (the model ends at the wall's column):
    # it converges and its reward maximum is a tile of the model, never past the wall.
    for who in arm_completion.DEMONSTRATORS:
        irl = demos[who][0]["irl"]
        assert irl["converged"] and irl["model"] == "reach_x"
        assert irl["argmax"][0] <= summary["wall_x"] + 1e-9
        assert irl["max_reward"] >= max(irl["max_reward_wall"], irl["max_reward_home_side"])
    # the goal-failed hand spends a quarter of its time or more against the wall
    assert demos["goal_failed"][0]["irl"]["visits_wall"] >= 0.25
    assert (run.path / "completion.csv").is_file()
    assert any(run.path.glob("arm_completion.*"))


def test_configs_reject_bad_values():
    from goalbayes.workflow import ConfigError

    with pytest.raises(ConfigError, match="goal_failed"):
        arm_recognition.Config(goal_failed=0.3)
    with pytest.raises(ConfigError, match="goals"):
        arm_completion.Config(goals=(0.42, 0.5, 5))
    with pytest.raises(ConfigError, match="observe"):
        arm_completion.Config(observe="elbow")
    with pytest.raises(ConfigError, match="irl_model"):
        arm_completion.Config(irl_model="joint_space")


def test_configs_declare_their_method():
    from goalbayes.symbols.method import MethodConfig

    for module in (arm_completion, arm_recognition):
        method = module.Config().method()
        assert isinstance(method, MethodConfig)
        assert method.embedding_lags == module.Config().lags


def test_arm_sections_of_the_report(smoke_run, smoke_root):
    """report.md shows the issue's prediction beside the arm's numbers (smoke runs)."""
    from goalbayes.workflow.report import build_report

    for name in ("arm_recognition", "arm_completion"):
        smoke_run(name)
    text = build_report(smoke_root, [arm_recognition, arm_completion], smoke=True)
    assert "issue 17 predicts" in text and "No results" not in text
    # one smoke seed: the goal-failed pass count with its 90 % Wilson interval (SciPy's)
    from goalbayes.workflow.report import pass_rate_interval

    lo, hi = pass_rate_interval(1, 1, confidence=0.90)
    ci = f"90 % CI {100 * lo:.0f}-{100 * hi:.0f} %"
    assert f"| arm: goal-failed P(beyond wall) >= 0.95 | >= 90 % | 1/1 ({ci}) |" in text
    assert "arm: goal-failed IRL reward argmax" in text
    assert "arm: pointwise_dimension balanced accuracy" in text
