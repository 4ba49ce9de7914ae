"""Every experiment is listed, runs in smoke mode, and its summary has the right shape.

Each experiment runs once per session (``smoke_run`` in tests/conftest.py). The checks are
the properties a smoke run can show: the keys of experiments/README.md, finite numbers in
their ranges, and the signs that hold even on tiny grids (e.g. the goal-failed
demonstrator hits the bound more often than the goal-achieved one; the same-pendulum
imitator prefers goals below the bound).
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

import goalbayes.experiments as experiments
from goalbayes.recognition import FEATURES
from goalbayes.workflow.report import build_report, paper_experiments

EXPERIMENT_DIR = Path(experiments.__file__).parent
T_RECORD = {"t", "df", "p", "mean_below", "mean_above", "n_below", "n_above", "best_goal"}


#: Tolerance for orderings of statistics computed by different code paths (a mean against
#: a min, an expectation against a grid point, a sum of probabilities against 1): they
#: differ in the last bits between CPUs, far below any change these tests look for.
ORDER_TOL = 1e-12


def ordered(*values: float, tol: float = ORDER_TOL) -> bool:
    """Whether ``values`` are non-decreasing up to ``tol``."""
    return all(a <= b + tol for a, b in zip(values, values[1:], strict=False))


def finite(*values) -> bool:
    return all(isinstance(v, (int, float)) and math.isfinite(v) for v in values)


def check_t_record(rec: dict, goals: list[float]) -> None:
    assert T_RECORD | {"correct_sign"} <= set(rec)
    assert finite(rec["t"], rec["p"], rec["mean_below"], rec["mean_above"])
    assert 0.0 <= rec["p"] <= 1.0 and rec["df"] == rec["n_below"] + rec["n_above"] - 2
    assert rec["correct_sign"] == (rec["t"] > 0) and rec["best_goal"] in goals


# --------------------------------------------------------------------------- registry
def test_every_experiment_module_is_listed():
    modules = {p.stem for p in EXPERIMENT_DIR.glob("*.py") if not p.stem.startswith("_")}
    assert modules == set(experiments.EXPERIMENTS), (
        "experiments/*.py and goalbayes.experiments.EXPERIMENTS disagree"
    )


def test_unknown_experiment():
    with pytest.raises(ValueError, match="unknown experiment"):
        experiments.load("fig99")


def test_reproduced_experiments_declare_their_report():
    assert set(paper_experiments(experiments.EXPERIMENTS)) < set(experiments.REPRODUCE)
    for name in experiments.REPRODUCE:
        module = experiments.load(name)
        assert isinstance(module.PAPER, str) and module.PAPER
        assert callable(module.report_rows)


# --------------------------------------------------------------------------- smoke runs
@pytest.mark.parametrize("name", sorted(experiments.EXPERIMENTS))
def test_smoke_run_writes_its_files(name, smoke_run):
    module = experiments.load(name)
    assert module.NAME == name and module.DESCRIPTION
    run, summary = smoke_run(name)
    stored = json.loads((run / "summary.json").read_text())
    assert stored == json.loads(json.dumps(summary, default=float, allow_nan=True))
    config = json.loads((run / "config.json").read_text())
    assert config["experiment"] == name and config["seed"] == module.Config().smoke().seed
    manifest = json.loads((run / "manifest.json").read_text())
    assert manifest["experiment"] == name and manifest["wall_time_s"] > 0
    assert list(run.path.glob("*.png")), f"{name} wrote no figure"


def test_fig04_demonstrators(smoke_run):
    _, s = smoke_run("fig04_demonstrations")
    tm = s["theta_min"]
    d = s["demonstrators"]
    for who in ("goal_failed", "goal_achieved"):
        x = d[who]
        assert 0.0 <= x["clamped_fraction"] <= 1.0 and 0.0 <= x["degree_of_optimality"] <= 1.0
        assert x["min_abs_wrapped_angle"] >= tm - 1e-9  # never inside the barrier
        assert finite(x["mean_energy"], x["sd_energy"], x["target_energy"])
    assert d["goal_failed"]["goal"] == 0.0 and d["goal_achieved"]["goal"] == pytest.approx(tm)
    assert d["goal_failed"]["hits_per_minute"] > d["goal_achieved"]["hits_per_minute"]
    assert d["goal_failed"]["mean_energy"] > d["goal_achieved"]["mean_energy"]
    assert s["samples_per_trial"] == 1000 and s["num_trials"] == 2


def test_fig06_recognition(smoke_run):
    run, s = smoke_run("fig06_recognition")
    for f in FEATURES:
        acc = s["accuracy"][f]
        assert 0.0 <= acc["mean"] <= 1.0 and acc["sd"] >= 0.0
        assert set(s["per_class_accuracy"][f]) == {"goal_failed", "goal_achieved"}
        curve = s["window_accuracy"]["by_feature"][f]["mean"]
        assert len(curve) == len(s["window_accuracy"]["seconds"])
        assert all(0.0 <= v <= 1.0 for v in curve)
    # energy separates the demonstrators even on 10-s actions; the angle does not
    assert s["accuracy"]["energy"]["mean"] > 0.8 > s["accuracy"]["angle"]["mean"]
    assert s["accuracy"]["pointwise_dimension"]["mean"] > 0.6
    assert set(s["targets"]) >= {"pointwise_dimension_ge_90", "energy_ge_90", "all"}
    for c in ("goal_failed", "goal_achieved"):
        prof = s["dimension_profile"][c]
        # a mean against the min and max of the same values (ORDER_TOL)
        assert ordered(prof["min"], prof["below_horizontal"], prof["max"])
        assert s["dimension_models"][c]["n_components_mean"] >= 1
    assert s["samples_per_action"] == 1000 and "sensitivity" not in s
    for name in s["figures"] + s["tables"]:
        assert (run / name).exists(), name


def test_recognition_sensitivity(smoke_run):
    run, s = smoke_run("recognition_sensitivity")
    (cell,) = s["grid"]
    assert (cell["noise_std"], cell["n_neighbors"]) == (1.0, 3)
    assert 0.0 <= cell["mean"] <= 1.0 and 0.0 <= cell["energy_mean"] <= 1.0
    assert set(s["by_noise"]["1"]) == set(FEATURES) - {"pointwise_dimension"}
    labels = [r["variant"] for r in s["variants"]]
    assert labels == ["default", "n_neighbors=2,lags=5"]
    assert s["variants"][1]["lags"] == 5 and s["variants"][1]["n_neighbors"] == 2
    # CSV cells holding commas are quoted, so the table reads back
    import csv

    rows = list(csv.DictReader((run / "variants.csv").read_text().splitlines()))
    assert [r["variant"] for r in rows] == labels


def test_fig10_completion(fig10_smoke):
    run, s = fig10_smoke
    goals = s["goals"]
    assert goals == pytest.approx([0.0, 0.15, 0.3, 0.45, 0.6, 0.75, 0.9])
    assert set(s["conditions"]) == {"same", "mass4", "length2"}
    for cond, rec in s["conditions"].items():
        check_t_record(rec, goals)
        md = s["model_direction"][cond]
        assert finite(md["mean_below"], md["mean_above"]) and md["best_goal"] in goals
    # even 2 actions per goal show the sign for the same pendulum
    assert s["conditions"]["same"]["t"] > 0
    mix = s["mixture"]
    assert mix["n_components"] == len(mix["dimensions"]) == len(mix["weights"])
    assert sum(mix["weights"]) == pytest.approx(1.0) and min(mix["dimensions"]) > 0
    assert s["num_candidates"] == len(goals) * 2 * 3
    curves = np.load(run / "fig10_loglik.npz")
    assert curves["same"].shape == (len(goals), 2) and np.isfinite(curves["same"]).all()
    assert (run / "fig10_loglik.csv").exists() and (run / "fig10_loglik.md").exists()


def test_fig11_hypothetical_bounds(smoke_run):
    _, s = smoke_run("fig11_hypothetical_bounds")
    assert set(s["demonstrations"]) == {"G=0", "G=0.2"}
    for per_bound in s["demonstrations"].values():
        assert set(per_bound) == {"0.1900", "0.3927"}
        for rec in per_bound.values():
            for split in ("split_at_hypothetical_bound", "split_at_true_bound"):
                check_t_record(rec[split], s["goals"])
        # at the true bound the two splits coincide
        at_true = per_bound["0.3927"]
        assert at_true["split_at_hypothetical_bound"] == at_true["split_at_true_bound"]
    assert s["demonstrations"]["G=0"]["0.3927"]["split_at_true_bound"]["t"] > 0


def test_fig12_single_shot(smoke_run):
    _, s = smoke_run("fig12_single_shot")
    for rec in s["conditions"].values():
        check_t_record(rec, s["goals"])
        assert rec["mean_swing_samples"] > 10
    assert len(s["demo_swing_samples"]) == 6 and min(s["demo_swing_samples"]) > 10
    assert all(d > 0 for d in s["mixture_dimensions"])


def test_completion_ablations(smoke_run):
    run, s = smoke_run("completion_ablations")
    rows = s["rows"]
    assert [(r["setting"], r["value"]) for r in rows] == [
        ("base", None),
        ("n_neighbors", 5),
        ("embedding_lags", 5),
        ("pseudocount", 2.0),
    ]
    for r in rows:
        assert finite(r["t_same"], r["model_gap_same"]) and r["n_components"] >= 1
    # the base row is Fig. 10's computation at the same settings
    assert rows[0]["t_same"] > 0 and s["num_actions"] == 2
    assert (run / "ablations.csv").exists() and (run / "ablations.md").exists()


def test_completion_seeds(smoke_run):
    run, s = smoke_run("completion_seeds")
    assert s["seeds"] == [10000, 10001] and len(s["per_seed"]) == 2
    for cond, rec in s["conditions"].items():
        assert rec["num_seeds"] == 2 and 0 <= rec["correct_sign"] <= 2
        lo, hi = rec["correct_sign_ci95"]
        assert 0.0 <= lo <= rec["correct_sign_rate"] <= hi <= 1.0
        t = rec["t"]
        assert ordered(t["min"], t["q25"], t["median"], t["q75"], t["max"])
        assert ordered(t["min"], t["median_ci95"][0], t["median_ci95"][1], t["max"])
        assert sorted(rec["t_values"]) == sorted(r[f"t_{cond}"] for r in s["per_seed"])
    # the same pendulum prefers goals beyond the bound on these held-out seeds too
    assert s["conditions"]["same"]["correct_sign"] == 2
    assert s["n_components"]["median"] >= 1
    assert (run / "completion_seeds.csv").exists()


def test_wilson_interval_by_hand():
    from goalbayes.workflow.report import pass_rate_interval

    lo, hi = pass_rate_interval(19, 20)  # the Wilson formula by hand: 0.7639, 0.9911
    assert lo == pytest.approx(0.7639, abs=1e-3) and hi == pytest.approx(0.9911, abs=1e-3)
    assert pass_rate_interval(0, 5)[0] == 0.0 and pass_rate_interval(5, 5)[1] == 1.0
    assert pass_rate_interval(0, 0) == (0.0, 1.0)


def test_fig13_irl(smoke_run):
    _, s = smoke_run("fig13_irl")
    top = s["argmax"]
    assert abs(top["angle"]) <= math.pi and top["reward"] == pytest.approx(s["reward_max"])
    assert ordered(s["reward_min"], s["reward_at_origin"], s["reward_max"])
    goal = s["true_goal_tile"]
    assert goal["num_tiles"] == 64 * 64 and 1 <= goal["rank"] <= goal["num_tiles"]
    assert -1.0 <= s["frequency_reward_spearman"] <= 1.0
    assert s["converged"] and s["residual"] <= s["tol"]
    # the frequency-matching reward peaks by the bound, not at the true goal (paper Fig. 13)
    assert s["argmax_near_bound"] and goal["rank"] > 100


GOAL_EXPERIMENTS = ("goal_posterior", "goal_targets", "sbc_goal", "irl_vs_dof")


@pytest.mark.parametrize("name", GOAL_EXPERIMENTS)
def test_goal_experiments_share_the_goal_settings(name):
    from goalbayes.models.settings import GoalGridConfig
    from goalbayes.workflow import ConfigError

    config = experiments.load(name).Config()
    assert isinstance(config, GoalGridConfig) and config.seed == 10000
    smoke = config.smoke()
    assert {k: getattr(smoke, k) for k in config.SMOKE} == dict(config.SMOKE)
    assert smoke.goals[0] == 0.0 and smoke.goals[-1] <= smoke.goal_max + 1e-9
    with pytest.raises(ConfigError, match="goal_step"):
        config.replace(goal_step=0.0)
    if config.NEEDS_BOUND:  # goal-failed (G = 0) vs goal-achieved (G = theta_min)
        assert config.demonstrated_goals == {"goal_failed": 0.0, "goal_achieved": config.theta_min}
        with pytest.raises(ConfigError, match="theta_min"):
            config.replace(theta_min=0.0)
    else:  # a user's series may come from a body without a bound
        assert config.replace(theta_min=0.0).theta_min == 0.0


#: Experiments that run a task listed in EXCEPTIONS under the task's name.
TASK_OF = {"fig06_recognition": "recognition", "recognition_sensitivity": "recognition"}


@pytest.mark.parametrize("name", sorted(experiments.EXPERIMENTS))
def test_every_experiment_runs_the_shared_method_or_a_recorded_exception(name):
    from goalbayes.symbols import DEFAULT, MethodConfig
    from goalbayes.symbols.method import EXCEPTIONS

    config = experiments.load(name).Config()
    method = config.method() if hasattr(config, "method") else None
    if not isinstance(method, MethodConfig):  # runs no DoF method (fig04, fig13)
        assert name in {"fig04_demonstrations", "fig13_irl"}
        return
    task = TASK_OF.get(name, name)
    want = EXCEPTIONS[task].method if task in EXCEPTIONS else DEFAULT
    assert method == want


def test_goal_table_settings_reach_the_table():
    config = experiments.load("goal_targets").Config().smoke().replace(tempering=0.5)
    demo = config.demonstration(config.goal_failed, seed=3)
    table = config.likelihood_table(demo, seed=4)
    assert np.array_equal(table.axes["G"], config.goals) and table.tempering == 0.5
    want = {
        "num_trials": config.num_trials,
        "duration": config.candidate_duration,
        "transient": config.transient,
        "embedding_lags": config.embedding_lags,
        "candidate_seed": 4,
        "method": config.method().to_dict(),
    }
    assert {k: table.info[k] for k in want} == want
    assert table.info["method"]["n_neighbors"] == config.n_neighbors


def test_goal_posterior_reads_the_observed_body(tmp_path):
    module = experiments.load("goal_posterior")
    base = module.Config().smoke()
    body = base.demo_body().replace(mass=2.0, length=0.5)
    traj = base.demonstration(0.0, seed=5, num_trials=2, body=body)
    path = tmp_path / "two_trials.npz"
    np.savez(path, time=traj.time.numpy(), theta=traj.theta.numpy())
    with pytest.raises(ValueError, match="trial"):  # two series: which one is ambiguous
        base.replace(observed_path=str(path), observed_mass=2.0, observed_length=0.5)
    config = base.replace(
        observed_path=str(path), observed_mass=2.0, observed_length=0.5, observed_trial=1
    )
    demo = module.load_demonstration(config)
    assert (demo.body.mass, demo.body.length, demo.body.theta_min) == (2.0, 0.5, base.theta_min)
    assert np.allclose(demo.theta[0].numpy(), np.unwrap(traj.theta[1].numpy()))
    with pytest.raises(ValueError, match="observed_mass"):
        base.replace(observed_mass=0.0)


def test_goal_posterior(smoke_run):
    run, s = smoke_run("goal_posterior")
    # the manifest records the method configuration of the run (here the smoke config's)
    manifest = json.loads((run / "manifest.json").read_text())
    method = experiments.load("goal_posterior").Config().smoke().method()
    assert manifest["method"] == method.to_dict() and method.num_actions == 3
    assert ordered(0.0, s["p_goal_below_theta_min"], 1.0)
    assert sum(s["grid_posterior"]) == pytest.approx(1.0)
    assert len(s["grid_posterior"]) == len(s["grid"])
    lo, hi = s["hdi_94"]
    assert ordered(s["grid"][0], lo, s["posterior_mean"], hi, s["grid"][-1])
    assert s["posterior_sd"] > 0 and finite(s["log_evidence"])
    assert s["n_observations"] >= 2 and s["n_symbols"] >= 1
    # the sensor it assumed, estimated from the (clean, simulated) demonstration: identity
    assert s["sensor"]["estimated"] == ["noise_sd", "quantisation"]
    assert s["sensor"]["noise_sd"] == 0.0 and s["sensor"]["quantisation"] == 0.0
    assert manifest["sensor"] == s["sensor"]  # and the manifest carries it too
    assert json.loads((run / "config.json").read_text())["sensor_noise"] is None
    table = (run / "summary_table.txt").read_text()
    assert "sensor: 100 Hz, no noise, no quantisation (estimated)" in table
    # the grid engine: P(G < theta_min) is the posterior mass on the goals below the bound
    below = [p for g, p in zip(s["grid"], s["grid_posterior"], strict=True) if g < s["theta_min"]]
    assert s["p_goal_below_theta_min"] == pytest.approx(sum(below))
    assert 1.0 <= s["effective_grid_points"] <= len(s["grid"])
    # the stated model (no tempering); tau = 1 of the sensitivity analysis reproduces it
    assert s["tempering"] == 1.0 and 0.0 < s["implied_tempering"] <= 1.0
    sens = s["tempering_sensitivity"]
    assert set(sens) == {"0.05", "0.1", "0.2", "0.5", "1"}
    assert all(0.0 <= p <= 1.0 for p in sens.values())
    assert sens["1"] == pytest.approx(s["p_goal_below_theta_min"])
    # the two hypotheses on the same observations, ranked by exact grid LOO
    cmp = s["comparison"]
    assert set(cmp) == {"goal_in_infeasible_region", "goal_feasible"}
    assert sorted(c["rank"] for c in cmp.values()) == [0, 1]
    assert sum(c["weight"] for c in cmp.values()) == pytest.approx(1.0)
    best = min(cmp, key=lambda name: cmp[name]["rank"])
    other = next(name for name in cmp if name != best)
    # the two priors put mass on disjoint halves of the grid, so the two posteriors (and
    # their elpd) differ; a zero prior mass must stay zero however strong the likelihood
    assert cmp[best]["elpd_diff"] == 0.0 and cmp[other]["elpd_diff"] > 1.0
    assert cmp[best]["elpd_loo"] > cmp[other]["elpd_loo"]
    assert cmp[best]["weight"] > 0.9
    # the goal-failed demonstration: the infeasible-region hypothesis explains it better
    assert s["p_goal_below_theta_min"] > 0.5 and best == "goal_in_infeasible_region"
    for name in s["files"]:
        assert (run / name).exists(), name


def test_goal_targets(smoke_run):
    _, s = smoke_run("goal_targets")
    for kind in ("goal_failed", "goal_achieved"):
        rec = s[kind]
        assert all(ordered(0.0, p, 1.0) for p in rec["p_below_grid"] + rec["p_below_grid_fine"])
        assert 0.0 <= rec["fraction_met"] <= 1.0 and ordered(rec["min"], rec["mean"], rec["max"])
    # the goal-failed demonstration puts more mass below the bound than the goal-achieved
    assert s["goal_failed"]["mean"] > s["goal_achieved"]["mean"]
    assert all(r["tempering"] == 1.0 for r in s["rows"])  # the stated model
    agree = s["agreement_importance_vs_grid_fine"]
    assert 0.0 <= agree["max_abs_dp"] <= 1.0


def test_sbc_goal(smoke_run):
    run, s = smoke_run("sbc_goal")
    assert s["num_replicates"] + s["num_skipped"] == 2
    assert set(s["results"]) == {"estimated", "inflation"}  # the former model, same candidates
    for res in s["results"].values():
        test = res["uniformity"]
        assert sum(test["counts"]) == res["num_replicates"] == s["num_replicates"]
        assert 0.0 <= test["p_value"] <= 1.0
        assert 0.0 <= res["coverage_50"] <= res["coverage_90"] <= 1.0
        assert 0 <= res["wrong_side_confident"]["k"] <= res["wrong_side_confident"]["n"]
    # every replicate is a resumable cell named by its seed
    cells = sorted(p.stem for p in (run.path / "cells" / "sbc").glob("*.npz"))
    assert cells == [str(s["seeds"][0]), str(s["seeds"][1])]


def test_irl_vs_dof(smoke_run):
    _, s = smoke_run("irl_vs_dof")
    for kind in ("goal_failed", "goal_achieved"):
        m = s["mean"][kind]
        for key in ("dof_p_below", "irl_p_below"):
            assert 0.0 <= m[key] <= 1.0
        for key in ("dof_mean", "irl_mean"):
            assert s["grid"][0] <= m[key] <= s["grid"][-1]
    # the DoF model sees the failed goal below the bound; IRL does not single it out
    assert s["mean"]["goal_failed"]["dof_p_below"] > s["mean"]["goal_failed"]["irl_p_below"]


# --------------------------------------------------------------------------- report
def test_report_of_the_paper_figures(paper_smoke):
    names = list(experiments.REPRODUCE)
    text = build_report(paper_smoke, [experiments.load(n) for n in names], smoke=True)
    for name in names:
        assert f"## {name}" in text and f"![{name}:" in text
    assert "t(376) = 39.76" in text and "~92%" in text and "(±pi/8, 0)" in text
    assert "No results" not in text
    # bare names (no declarations) still give a table of numbers
    generic = build_report(paper_smoke, ["fig10_completion"])
    assert "| conditions." in generic


def test_model_comparison(smoke_run):
    run, s = smoke_run("model_comparison")
    assert s["models"] == ["dof", "kinematic", "composite", "irl"]
    assert {c["demonstration"] for c in s["cases"]} == {"goal_failed", "goal_achieved"}
    for case in s["cases"]:
        for name, rec in case["models"].items():
            assert ordered(0.0, rec["p_infeasible"], 1.0), name
            lo, hi = rec["hdi_90"]  # grid atoms: the mean may fall between them
            assert ordered(0.0, lo, hi, 0.9) and ordered(0.0, rec["mean"], 0.9), name
            assert rec["sd"] >= 0.0, name
        # exact LOO on the sites two models share: the winner has elpd_diff 0
        for site, table in case["elpd"].items():
            assert min(r["elpd_diff"] for r in table.values()) == 0.0, site
            assert all(r["elpd_diff"] >= 0.0 and r["dse"] >= 0.0 for r in table.values())
        # the composite model answers "which side of the barrier" like the DoF model
        p = case["models"]["composite"]["p_infeasible"]
        assert p > 0.9 if case["demonstration"] == "goal_failed" else p < 0.1
    for name in s["files"]:
        assert (run / name).exists(), name
