"""The command line: commands, exit codes, one-line errors."""

from __future__ import annotations

import json
import os
import shutil
from pathlib import Path

import numpy as np
import pytest

import goalbayes.cli as cli
import goalbayes.experiments as experiments
from goalbayes.cli import build_parser, main
from goalbayes.workflow import load_config


def test_list(capsys):
    assert main(["list"]) == 0
    assert "fig04_demonstrations" in capsys.readouterr().out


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


CONFIG_DIR = Path(experiments.__file__).parent / "configs"
#: configs/*.toml written by `goalbayes config NAME` and kept equal to the defaults.
GENERATED_CONFIGS = (
    "fig04_demonstrations",
    "fig10_completion",
    "fig11_hypothetical_bounds",
    "fig12_single_shot",
    "completion_ablations",
)


def _one_line_error(capsys, *needles):
    err = capsys.readouterr().err
    assert err.startswith("error: ") and err.count("\n") == 1, err
    assert "Traceback" not in err
    for n in needles:
        assert n in err, err
    return err


def test_every_command_has_help(capsys):
    parser = build_parser()
    for cmd in ("demo", "infer", "list", "run", "config", "reproduce", "compare"):
        with pytest.raises(SystemExit) as exc:
            parser.parse_args([cmd, "--help"])
        assert exc.value.code == 0
        assert "usage: goalbayes " + cmd in capsys.readouterr().out


def test_list_shows_every_registered_experiment(capsys):
    assert main(["list"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert len(lines) == len(experiments.EXPERIMENTS)
    assert {ln.split()[0] for ln in lines} == set(experiments.EXPERIMENTS)


@pytest.mark.parametrize("name", GENERATED_CONFIGS)
def test_default_config_files_match_the_defaults(name, capsys):
    module = experiments.load(name)
    path = CONFIG_DIR / f"{name}.toml"
    assert load_config(module.Config, path) == module.Config(), (
        f"{path} is stale: regenerate it with `goalbayes config {name} > {path}`"
    )
    assert main(["config", name]) == 0
    assert capsys.readouterr().out == path.read_text()


def test_every_config_file_loads():
    for path in sorted(CONFIG_DIR.glob("*.toml")):
        if path.stem in experiments.EXPERIMENTS:
            load_config(experiments.load(path.stem).Config, path)


def test_bad_config_values_name_the_key(tmp_path, capsys):
    out = str(tmp_path / "r")
    cases = {
        'num_actions = "many"\n': "num_actions",
        "num_actions = 0\n": "num_actions",
        'conditions = ["moon"]\n': "conditions",
        "theta_min = 4.0\n": "theta_min",
        "n_neighbors = [\n": "not valid TOML",
    }
    for text, needle in cases.items():
        bad = tmp_path / "bad.toml"
        bad.write_text(text)
        assert main(["run", "fig10_completion", "--config", str(bad), "--out", out]) == 2
        _one_line_error(capsys, needle)


def test_unwritable_output_and_bad_executor(tmp_path, capsys):
    blocker = tmp_path / "file"
    blocker.write_text("")
    assert main(["run", "fig04_demonstrations", "--smoke", "--out", str(blocker / "x")]) == 2
    _one_line_error(capsys, "cannot create run directory")
    if os.geteuid() != 0:  # root may write anywhere
        ro = tmp_path / "ro"
        ro.mkdir()
        ro.chmod(0o500)
        assert main(["run", "fig04_demonstrations", "--smoke", "--out", str(ro / "x")]) == 2
        _one_line_error(capsys)
    args = ["run", "fig04_demonstrations", "--smoke", "--out", str(tmp_path / "r")]
    assert main([*args, "--executor", "serial", "--scheduler", "tcp://127.0.0.1:1"]) == 2
    _one_line_error(capsys, "--scheduler needs --executor dask")
    with pytest.raises(SystemExit) as exc:
        main([*args, "--workers", "0"])
    assert exc.value.code == 2


def test_run_with_processes_matches_serial_and_writes_manifest(tmp_path, capsys, fig10_smoke):
    """The processes executor gives the numbers of the serial session smoke run (the
    default suite's executor-determinism check; Dask and one worker are ``slow``)."""
    out = tmp_path / "run"
    argv = ["run", "fig10_completion", "--smoke", "--out", str(out)]
    assert main([*argv, "--executor", "processes", "--workers", "2", "--no-cache"]) == 0
    printed = capsys.readouterr().out
    assert f"run directory: {out}" in printed and "{" not in printed  # a table, not JSON
    assert "same: mimic t-test" in printed
    cfg = json.loads((out / "config.json").read_text())
    assert cfg["experiment"] == "fig10_completion" and cfg["num_actions"] == 2  # smoke
    man = json.loads((out / "manifest.json").read_text())
    assert man["executor"] == "processes" and man["workers"] == 2
    # one grid per imitator scored in its own alphabet (cells/fig10-<body>-invariant/)
    assert man["cells"]["computed"] == len(list((out / "cells").glob("fig10*/*.npz")))
    ref_run, ref_summary = fig10_smoke
    got = json.loads((out / "summary.json").read_text())
    want = json.loads(json.dumps(ref_summary))
    got.pop("timing_s"), want.pop("timing_s")
    assert got == want
    a, b = np.load(out / "fig10_loglik.npz"), np.load(ref_run / "fig10_loglik.npz")
    assert sorted(a.files) == sorted(b.files)
    for k in b.files:
        np.testing.assert_array_equal(a[k], b[k])


def test_infer_bad_data_files(tmp_path, capsys):
    assert main(["infer", str(tmp_path / "missing.csv"), "--out", str(tmp_path / "r")]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: ") and err.count("\n") == 1
    assert "missing.csv" in err
    try:
        import goalbayes.experiments.goal_posterior  # noqa: F401
    except ImportError:
        return
    bad = tmp_path / "bad.csv"
    bad.write_text("time,theta\n0.0,abc\n")
    assert main(["infer", str(bad), "--out", str(tmp_path / "r2")]) == 2
    _one_line_error(capsys)


def test_compare_needs_saved_inference_data(tmp_path, capsys):
    az = pytest.importorskip("arviz")
    empty = tmp_path / "empty"
    empty.mkdir()
    assert main(["compare", str(empty), str(tmp_path / "nope")]) == 2
    _one_line_error(capsys)
    rng = np.random.default_rng(0)
    dirs = []
    for i, shift in enumerate((0.0, 1.5)):
        d = tmp_path / f"run{i}_with_a_rather_long_directory_name"  # pandas must not cut
        d.mkdir()
        idata = az.from_dict(
            posterior={"G": rng.normal(size=(2, 100))},
            log_likelihood={"obs": rng.normal(-1.0 - shift, 0.1, size=(2, 100, 12))},
        )
        idata.to_netcdf(str(d / "posterior.nc"))
        dirs.append(str(d))
    assert main(["compare", dirs[0]]) == 2
    _one_line_error(capsys, "at least two")
    csv = tmp_path / "cmp.csv"
    assert main(["compare", *dirs, "--out", str(csv)]) == 0
    out = capsys.readouterr().out
    assert "run0" in out and "run1" in out and "elpd" in out
    assert csv.read_text().splitlines()[1].startswith("run0")  # the better model first
    # issue 16: the table was cut by pandas ("...", "[2 rows x 9 columns]"): print the
    # columns a user reads, whole
    assert "..." not in out and "rows x" not in out
    header = out.splitlines()[0].split()
    assert header == [c for c in cli.COMPARE_COLUMNS if c in header]
    assert {"elpd_loo", "elpd_diff", "weight"} <= set(header)
    # issue 15: `compare --out DIR` named its temporary file
    assert main(["compare", *dirs, "--out", str(tmp_path)]) == 2
    err = _one_line_error(capsys, "is a directory")
    assert ".tmp" not in err and "Errno" not in err


def test_reproduce_smoke_writes_the_report(tmp_path, capsys, fig10_smoke):
    """`goalbayes reproduce --smoke`: the figures into OUT/NAME, then report.md. Two figures
    here (Fig. 10 resumed from the session's smoke run); the report of every figure is
    tests/integration/test_experiments.py::test_report_of_the_paper_figures."""
    out = tmp_path / "rep"
    shutil.copytree(fig10_smoke[0].path, out / "fig10_completion")
    figures = ["fig04_demonstrations", "fig10_completion"]
    argv = ["reproduce", "--smoke", "--out", str(out), "--no-cache", "--only", ",".join(figures)]
    assert main(argv) == 0
    report = (out / "report.md").read_text()
    for name in figures:
        assert f"## {name}" in report
        assert (out / name / "summary.json").exists()
    assert "## fig06_recognition" not in report
    assert "t(376) = 39.76" in report and "![fig10_completion" in report
    for line in report.splitlines():
        if line.startswith("!["):
            assert (out / line.split("](")[1].rstrip(")")).exists(), line
    man = json.loads((out / "fig10_completion" / "manifest.json").read_text())
    assert man["cells"]["computed"] == 0  # resumed


def test_compare_two_real_runs_exactly_and_refuse_different_data(tmp_path, capsys, smoke_run):
    """Issue 16: `compare RUN RUN` printed NaN (PSIS-LOO on resampled grid atoms) and
    accepted runs on different data. Two copies of the session's goal_posterior smoke run
    (the same data) compare exactly; a copy whose observed data differ is refused."""
    az = pytest.importorskip("arviz")
    run, _ = smoke_run("goal_posterior")
    a, b, other = tmp_path / "a", tmp_path / "b", tmp_path / "other"
    for d in (a, b, other):
        shutil.copytree(run.path, d)
    assert main(["compare", str(a), str(b)]) == 0
    out = capsys.readouterr().out
    assert "nan" not in out.lower(), out
    table = out.split("\nweight:")[0]  # the table, then the notes on its columns
    rows = {line.split()[0]: line.split() for line in table.splitlines()[1:] if line.strip()}
    assert set(rows) == {"a", "b"}
    idata = az.from_netcdf(str(other / "posterior.nc")).copy()
    group = idata.observed_data
    name = next(iter(group.data_vars))
    idata.observed_data[name] = group[name] + 1
    (other / "posterior.nc").unlink()
    idata.to_netcdf(str(other / "posterior.nc"))
    assert main(["compare", str(a), str(other)]) == 2
    _one_line_error(capsys, "different")
