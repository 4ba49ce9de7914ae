"""`goalbayes infer` says the answer (issue 27): one sentence with its probability, the
figure and the line that loads the posterior; a user's file records no built-in goal;
--model and --prior reach the config. The printing is checked on the session's shared
goal_posterior smoke run (no new inference in the default suite); the two-barrier compare
of one recording runs the command line end to end and is slow."""

from __future__ import annotations

import shutil

import numpy as np
import pytest

import goalbayes.cli as cli
from goalbayes.cli import _answer, main


def _series(path, seed=5):
    from goalbayes.sim import EnergyController, Pendulum, simulate

    d = simulate(Pendulum(theta_min=np.pi / 8), EnergyController(0.0), duration=40, seed=seed)
    d = d.drop(5)
    rows = np.c_[d.time.numpy(), d.theta[0].numpy()]
    np.savetxt(path, rows, delimiter=",", header="time,theta", comments="")
    return path


def test_the_answer_sentence():
    base = {"theta_min": 0.3927, "posterior_mean": 0.1, "hdi_94": [0.0, 0.3]}
    text = _answer(base | {"p_goal_below_theta_min": 1.0})
    assert text.startswith("The goal was most likely infeasible (beyond the barrier")
    assert "P(G < theta_min) = 1.000" in text and text.endswith(".") and "\n" not in text
    text = _answer(base | {"p_goal_below_theta_min": 0.2})
    assert "most likely feasible" in text and "P(G >= theta_min) = 0.800" in text
    assert "no barrier" in _answer(base | {"theta_min": 0.0, "p_goal_below_theta_min": 0.0})


def test_infer_ends_with_answer_figure_and_load_line(smoke_run, tmp_path, capsys, monkeypatch):
    run, summary = smoke_run("goal_posterior")
    seen = {}

    def fake_run(module, cfg, args, out, executor=None):
        seen["cfg"], seen["progress"] = cfg, cli._progress(args)
        return run, summary

    monkeypatch.setattr(cli, "_run_module", fake_run)
    path = _series(tmp_path / "a.csv")
    argv = ["infer", str(path), "--smoke", "--model", "composite", "--prior", "beta:1,3"]
    assert main([*argv, "--quiet"]) == 0
    lines = capsys.readouterr().out.strip().splitlines()
    assert len(lines) == 3, lines  # --quiet: only the answer
    assert lines[0].startswith("The goal was most likely") and "P(G " in lines[0]
    assert lines[1] == f"figure: {run.path / 'goal_posterior.png'}"
    assert lines[2] == f'posterior: az.from_netcdf("{run.path / "posterior.nc"}")'
    cfg = seen["cfg"]
    assert (cfg.model, cfg.prior, cfg.observed_path) == ("composite", "beta:1,3", str(path))
    assert cfg.demo_goal is None  # config.json records no built-in goal for a user's file
    assert seen["progress"] is False
    assert main(argv) == 0  # without --quiet the tables come first, the answer last
    out = capsys.readouterr().out.strip().splitlines()
    assert out[-3:] == lines and "stacking weight" in "\n".join(out)
    assert "sensor: 100 Hz, no noise, no quantisation (estimated)" in out  # what it assumed


def test_bad_model_or_prior_is_one_line(tmp_path, capsys):
    path = _series(tmp_path / "a.csv")
    for flag, value, needle in (("--model", "nope", "dof"), ("--prior", "beta:0", "beta:A,B")):
        out = tmp_path / f"r{flag}"
        assert main(["infer", str(path), "--smoke", flag, value, "--out", str(out)]) == 2
        err = capsys.readouterr().err
        assert err.startswith("error: ") and err.count("\n") == 1 and needle in err, err


@pytest.mark.slow
def test_compare_two_barriers_on_one_recording(tmp_path, capsys):
    a, b = _series(tmp_path / "a.csv"), _series(tmp_path / "b.csv", seed=6)
    common = ["--smoke", "--no-cache", "--quiet"]
    r1, r2, r3 = (tmp_path / n for n in ("r1", "r2", "r3"))
    assert main(["infer", str(a), *common, "--out", str(r1)]) == 0
    assert main(["infer", str(a), *common, "--theta-min", "0.3", "--out", str(r2)]) == 0
    assert main(["infer", str(b), *common, "--out", str(r3)]) == 0
    capsys.readouterr()
    assert main(["compare", str(r1), str(r2)]) == 0
    out = capsys.readouterr().out
    assert "nan" not in out.lower() and "posterior odds" in out and "p_model" in out, out
    assert main(["compare", str(r1), str(r3)]) == 2
    assert "different recordings" in capsys.readouterr().err
    shutil.rmtree(r3)
