"""Hostile and awkward command lines (issues 15 and 16): every failure is one
``error: ...`` line with exit code 2; output is readable."""

from __future__ import annotations

import json

import pytest

import goalbayes.cli as cli
from goalbayes.cli import main


def _one_line_error(capsys, *needles) -> str:
    err = capsys.readouterr().err
    assert err.startswith("error: ") and err.count("\n") == 1, err
    assert "Traceback" not in err and "Errno" not in err, err
    for n in needles:
        assert n in err, err
    return err


def _exit_code(argv) -> int:
    try:
        return main(argv)
    except SystemExit as exc:  # argparse exits
        return exc.code


@pytest.mark.parametrize(
    "argv, needle",
    [
        ([], "required: COMMAND"),
        (["bogus"], "invalid choice: 'bogus'"),
        (["run"], "required: EXPERIMENT"),
        (["run", "fig04_demonstrations", "--workers", "0"], "--workers"),
        (["run", "fig04_demonstrations", "--seed", "-1"], "--seed"),
        (["run", "fig04_demonstrations", "--seed", "x"], "--seed"),
        (["run", "fig04_demonstrations", "--format", "gif"], "--format"),
        (["run", "fig04_demonstrations", "--dpi", "0"], "--dpi"),
        (["run", "fig04_demonstrations", "--nope"], "unrecognized arguments: --nope"),
        (["infer"], "required: PATH"),
        (["infer", "x.csv", "--mass", "-2"], "--mass"),
        (["compare"], "required: RUN_DIR"),
    ],
)
def test_argparse_errors_are_one_line(capsys, argv, needle):
    """argparse printed a usage block and the error: six lines, not one."""
    assert _exit_code(argv) == 2
    _one_line_error(capsys, needle)


def test_directories_given_as_files_are_named(tmp_path, capsys):
    """`[Errno 21] Is a directory` and "does not exist" for a directory."""
    argv = ["run", "fig04_demonstrations", "--config", str(tmp_path), "--out", str(tmp_path / "r")]
    assert main(argv) == 2
    _one_line_error(capsys, str(tmp_path), "is a directory")
    assert main(["infer", str(tmp_path), "--out", str(tmp_path / "r")]) == 2
    _one_line_error(capsys, "is a directory")


def test_toml_with_bom_or_binary_content(tmp_path, capsys):
    bom = tmp_path / "bom.toml"
    bom.write_bytes(b"\xef\xbb\xbfseed = 3\n")
    assert main(["config", "fig04_demonstrations", "--config", str(bom), "--bare"]) == 0
    assert "seed = 3" in capsys.readouterr().out
    binary = tmp_path / "binary.toml"
    binary.write_bytes(bytes(range(256)))
    assert main(["run", "fig04_demonstrations", "--config", str(binary)]) == 2
    _one_line_error(capsys, "binary.toml", "not UTF-8")


@pytest.mark.parametrize("out", ["", "  "])
def test_empty_out_is_refused(tmp_path, capsys, monkeypatch, out):
    monkeypatch.chdir(tmp_path)
    assert main(["run", "fig04_demonstrations", "--smoke", "--out", out]) == 2
    _one_line_error(capsys, "--out")
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize(
    "text, needles",
    [
        ("goal_step = 1e-10\n", ["goal_step", "points", "use goal_step >="]),  # 224 GiB before
        ("goal_step = 1e-5\n", ["goal_step", "use goal_step >="]),  # 270k cells
        ("max_components = 1000\n", ["max_components", "use max_components <="]),
        ("dt = 1e-8\n", ["GiB", "use dt >="]),  # the candidates ask for 48 GB
        ("goal_max = 0.2\n", ["goal_max", "below theta_min"]),  # wrote "nan" to summary.json
    ],
)
def test_configs_that_cannot_fit_are_refused_before_starting(tmp_path, capsys, text, needles):
    cfg = tmp_path / "big.toml"
    cfg.write_text(text)
    out = tmp_path / "r"
    assert main(["run", "fig10_completion", "--config", str(cfg), "--out", str(out)]) == 2
    _one_line_error(capsys, *needles)
    assert not (out / "summary.json").exists() and not (out / "cells").exists()


def test_config_smoke_heading_and_comments(capsys):
    """`config NAME --smoke` was headed "Default config"; keys had no comments."""
    assert main(["config", "fig10_completion", "--smoke"]) == 0
    text = capsys.readouterr().out
    assert "Default config" not in text.splitlines()[1]
    assert text.splitlines()[1].startswith("# Smoke config;")
    assert "goalbayes config fig10_completion --smoke" in text
    assert "# Root seed of every random draw" in text  # each key under its description
    assert main(["config", "fig10_completion", "--bare"]) == 0
    bare = capsys.readouterr().out
    assert "# Root seed" not in bare and bare.splitlines()[1].startswith("# Default config;")


def test_run_prints_a_short_table_and_writes_figures_as_asked(tmp_path, capsys):
    """`run` dumped about 100 lines of summary.json; figures were PNG only at 120 dpi.
    (Also the default suite's `goalbayes run --smoke --seed N` check.)"""
    out = tmp_path / "run"
    argv = ["run", "fig04_demonstrations", "--smoke", "--seed", "3", "--out", str(out)]
    assert main([*argv, "--no-cache", "--format", "svg", "--dpi", "60"]) == 0
    assert json.loads((out / "config.json").read_text())["seed"] == 3
    printed = capsys.readouterr().out
    assert "{" not in printed and len(printed.splitlines()) <= cli.HEADLINE_ROWS + 4
    assert f"run directory: {out}" in printed and "summary.json" in printed
    assert list(out.glob("*.svg")) and not list(out.glob("*.png"))
    assert json.loads((out / "summary.json").read_text())  # the JSON stays in the file


def test_infer_body_flags_reach_the_config(tmp_path, capsys, monkeypatch):
    """`infer` had only --theta-min for the demonstrator's body."""
    data = tmp_path / "obs.csv"
    data.write_text("time,theta\n0,0\n")
    seen = {}

    def fake_run(module, cfg, args, out, executor=None):
        seen["cfg"] = cfg
        raise cli.CliError("stop")

    monkeypatch.setattr(cli, "_run_module", fake_run)
    monkeypatch.setattr(cli, "_config", lambda module, args, **kw: kw)
    argv = ["infer", str(data), "--noise-std", "0.3", "--dt", "0.02", "--theta-min", "0.2"]
    assert main(argv) == 2
    capsys.readouterr()
    # --dt resamples the series (issue 23); as the candidates' step it changed nothing
    assert seen["cfg"]["noise_std"] == 0.3 and seen["cfg"]["observed_dt"] == 0.02
    assert seen["cfg"]["theta_min"] == 0.2
    for flag, value in (("--mass", "2"), ("--length", "1.5"), ("--trial", "1")):
        code = main(["infer", str(data), flag, value])
        err = capsys.readouterr().err
        assert code == 2 and err.count("\n") == 1
        assert "stop" in err or "not supported" in err


def test_keyboard_interrupt_is_exit_130(capsys, monkeypatch):
    def interrupted(args):
        raise KeyboardInterrupt

    monkeypatch.setattr(cli, "_cmd_list", interrupted)
    assert main(["list"]) == 130
    _one_line_error(capsys, "interrupted")


def test_an_unexpected_error_is_one_line_exit_1(capsys, monkeypatch):
    def broken(args):
        raise RuntimeError("something\ninside broke")

    monkeypatch.setattr(cli, "_cmd_list", broken)
    assert main(["list"]) == 1
    _one_line_error(capsys, "unexpected RuntimeError: something inside broke")
    monkeypatch.setenv("GOALBAYES_TRACEBACK", "1")
    with pytest.raises(RuntimeError):
        main(["list"])


def test_help_does_not_import_the_numerical_stack():
    """`--help` took 3-4 s importing torch (the time itself: benchmarks/bench_cli.py)."""
    import subprocess
    import sys

    code = (
        "import sys; from goalbayes.cli import build_parser; build_parser();"
        "heavy = [m for m in ('torch', 'pyro', 'arviz', 'scipy', 'sklearn', 'matplotlib')"
        " if m in sys.modules]; print(heavy)"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"
