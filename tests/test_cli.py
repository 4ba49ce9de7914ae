"""The command line: commands, exit codes, one-line errors."""

from __future__ import annotations

import json

from goalbayes.cli import main


def test_list(capsys):
    assert main(["list"]) == 0
    assert "fig04_demonstrations" in capsys.readouterr().out


def test_run_smoke(tmp_path, capsys):
    out = tmp_path / "run"
    assert main(["run", "fig04_demonstrations", "--smoke", "--seed", "3", "--out", str(out)]) == 0
    assert json.loads((out / "config.json").read_text())["seed"] == 3


def test_bad_input_is_one_line_exit_2(tmp_path, capsys):
    assert main(["run", "nope"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: unknown experiment") and err.count("\n") == 1
    bad = tmp_path / "bad.toml"
    bad.write_text("nonsense_key = 1\n")
    assert (
        main(["run", "fig04_demonstrations", "--config", str(bad), "--out", str(tmp_path / "r")])
        == 2
    )
    err = capsys.readouterr().err
    assert "nonsense_key" in err and err.count("\n") == 1
    assert main(["run", "fig04_demonstrations", "--config", str(tmp_path / "no.toml")]) == 2
    assert "does not exist" in capsys.readouterr().err
