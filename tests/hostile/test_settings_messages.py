"""Settings silently ignored and messages that mislead (issue 26): each is said, in one
line that names the real cause."""

from __future__ import annotations

import pytest

from goalbayes.cli import main


def _err(capsys):
    err = capsys.readouterr().err
    assert "Traceback" not in err
    return err


def test_smoke_says_which_config_values_it_replaced(tmp_path, capsys, monkeypatch):
    """`--smoke` overrode values from `--config` without saying so."""
    cfg = tmp_path / "c.toml"
    cfg.write_text("duration = 45.0\nnum_trials = 7\n")
    assert main(["config", "goal_posterior", "--config", str(cfg), "--smoke", "--bare"]) == 0
    err = _err(capsys)
    assert err.count("\n") == 1 and err.startswith("note: --smoke replaced values set in")
    assert "duration 45.0 -> 25.0" in err and "num_trials 7 -> 3" in err


def test_num_trials_one_is_refused_in_a_config(tmp_path, capsys):
    """`num_trials = 1` was accepted where >= 2 is needed."""
    cfg = tmp_path / "c.toml"
    cfg.write_text("num_trials = 1\n")
    assert main(["config", "goal_posterior", "--config", str(cfg)]) == 2
    assert "num_trials must be an int in the range [2, inf)" in _err(capsys)


def test_a_coarse_dt_names_dt_not_max_components(tmp_path, capsys):
    """`dt = 0.3` blamed max_components."""
    cfg = tmp_path / "c.toml"
    cfg.write_text("dt = 0.3\n")
    argv = ["run", "goal_posterior", "--config", str(cfg), "--smoke", "--out", str(tmp_path / "r")]
    assert main(argv) == 2
    err = _err(capsys)
    assert "only 198 samples" in err and "/ 0.3 x 3 trials" in err and "finer dt" in err, err


def test_memory_hints_never_suggest_an_impossible_dt():
    """Budget hints suggested "dt >= 133"."""
    from goalbayes.workflow.budget import check_budget
    from goalbayes.workflow.config import ConfigError, DemonstrationConfig

    cfg = DemonstrationConfig(duration=10.0**9, dt=0.01)
    with pytest.raises(ConfigError) as info:
        check_budget(cfg, memory=2**30)
    msg = str(info.value)
    assert "dt >=" not in msg and "durations of at most" in msg, msg


@pytest.mark.parametrize("seed", ["99999999999999999999", "-1"])
def test_seed_out_of_range_is_one_line(seed, capsys):
    """seed 99999999999999999999 gave "Overflow when unpacking long long"."""
    with pytest.raises(SystemExit) as info:
        main(["config", "goal_posterior", "--seed", seed])
    assert info.value.code == 2
    err = _err(capsys)
    assert err.startswith("error: ") and "--seed" in err and "Overflow" not in err


def test_seed_out_of_range_in_a_config_file(tmp_path, capsys):
    cfg = tmp_path / "c.toml"
    cfg.write_text("seed = 99999999999999999999\n")
    assert main(["config", "goal_posterior", "--config", str(cfg)]) == 2
    assert "seed must be an int in the range [0, 9223372036854775807]" in _err(capsys)


def test_a_huge_string_value_is_not_echoed(tmp_path, capsys):
    """A 1-MB engine string was echoed in a 1-MB line."""
    cfg = tmp_path / "c.toml"
    cfg.write_text('engine = "' + "x" * 2**20 + '"\n')
    assert main(["config", "goal_posterior", "--config", str(cfg)]) == 2
    err = _err(capsys)
    assert err.count("\n") == 1 and len(err) < 400 and "engine" in err, err[:300]
