"""Run directories own only what they wrote (issue 26, "Data loss"): a user's folder is
refused unless --force, the root and the home folder always; a run overwrites and
removes only the files its ledger lists; altered cells are recomputed; a full disk or a
refused write is one line and leaves no partial file."""

from __future__ import annotations

import dataclasses
import errno
import json
import os
import subprocess
import sys
import textwrap

import numpy as np
import pytest

from goalbayes.cli import main
from goalbayes.workflow import ConfigError, ExperimentConfig, RunDir, execute
from goalbayes.workflow.files import TEMP_SUFFIX, npz_bytes
from goalbayes.workflow.rundir import LEDGER, is_run_directory


@dataclasses.dataclass(frozen=True)
class Cfg(ExperimentConfig):
    n: int = 2


def _cell(shared, args):
    return {"x": [args]}


def _main(cfg, run: RunDir):
    res = run.grid(_cell, None, [(f"c{i}", i) for i in range(cfg.n)], name="g")
    run.write_text("summary_table.txt", "table\n")
    return {"total": int(sum(r["x"][0] for r in res.values()))}


def _one_line_error(capsys, *needles):
    err = capsys.readouterr().err
    assert err.startswith("error: ") and err.count("\n") == 1, err
    assert "Traceback" not in err, err
    for n in needles:
        assert n in err, err
    return err


@pytest.fixture
def series(tmp_path):
    """A radian series (0 = top) swinging about the bottom, 8 s at 100 Hz."""
    t = np.arange(800) * 0.01
    path = tmp_path / "demo.csv"
    rows = np.c_[t, np.pi + 1.5 * np.sin(2 * np.pi * t / 1.8)]
    np.savetxt(path, rows, delimiter=",", header="time,theta", comments="")
    return path


# ----------------------------------------------------------------------------- --out
def test_infer_into_a_users_folder_is_refused_and_touches_nothing(tmp_path, series, capsys):
    """`infer FILE --out DIR` replaced the user's summary.json, table, posterior.nc, figure."""
    folder = tmp_path / "analysis"
    folder.mkdir()
    mine = {n: f"mine {n}" for n in ("summary.json", "summary_table.csv", "posterior.nc")}
    for n, text in mine.items():
        (folder / n).write_text(text)
    assert main(["infer", str(series), "--smoke", "--no-cache", "--out", str(folder)]) == 2
    _one_line_error(capsys, "not a run directory", "--force")
    assert {p.name: p.read_text() for p in folder.iterdir()} == mine


@pytest.mark.parametrize("where", ["/", "HOME"])
def test_root_and_home_are_refused(tmp_path, monkeypatch, series, capsys, where):
    """`--out /` and `--out ~` were accepted and wrote nine files there."""
    monkeypatch.setenv("HOME", str(tmp_path))
    out = str(tmp_path) if where == "HOME" else "/"
    before = sorted(os.listdir(out))
    argv = ["infer", str(series), "--smoke", "--no-cache", "--out", out, "--force"]
    assert main(argv) == 2
    _one_line_error(capsys, "home folder" if where == "HOME" else "file-system root")
    assert sorted(os.listdir(out)) == before


def test_run_into_a_users_folder_needs_force_and_keeps_its_files(tmp_path):
    """`run --out DIR` made a user's folder a run directory; `--fresh` then removed every
    file in its cells/, the user's own included."""
    folder = tmp_path / "data"
    (folder / "cells" / "g").mkdir(parents=True)
    (folder / "cells" / "scan.tif").write_text("years of work")
    (folder / "cells" / "g" / "c7.npz").write_bytes(npz_bytes({"x": [7]}))  # theirs
    with pytest.raises(ConfigError, match="not a run directory"):
        execute("toy", _main, Cfg(), folder)
    execute("toy", _main, Cfg(), folder, force=True)
    with pytest.warns(UserWarning, match="kept 2 file"):
        execute("toy", _main, Cfg(n=3), folder, fresh=True)
    assert (folder / "cells" / "scan.tif").read_text() == "years of work"
    assert (folder / "cells" / "g" / "c7.npz").exists()
    manifest = json.loads((folder / "manifest.json").read_text())
    assert manifest["cells"] == {"computed": 3, "resumed": 0}


def test_a_users_file_of_the_same_name_is_never_overwritten_even_with_force(tmp_path):
    folder = tmp_path / "data"
    folder.mkdir()
    (folder / "summary_table.txt").write_text("my table")
    with pytest.raises(ConfigError, match="not written by this run"):
        execute("toy", _main, Cfg(), folder, force=True)
    assert (folder / "summary_table.txt").read_text() == "my table"


def test_a_fake_manifest_is_not_a_run_directory(tmp_path):
    """A folder whose manifest.json merely held {"experiment": "x"} was taken for a run."""
    folder = tmp_path / "fake"
    folder.mkdir()
    (folder / "manifest.json").write_text('{"experiment": "x"}')
    (folder / "config.json").write_text('{"experiment": "toy", "seed": 0, "n": 2}')
    assert not is_run_directory(folder)
    with pytest.raises(ConfigError, match="not a run directory"):
        execute("toy", _main, Cfg(), folder, fresh=True)
    assert (folder / "manifest.json").read_text() == '{"experiment": "x"}'


def test_the_ledger_records_every_file_with_its_hash(tmp_path):
    import hashlib

    run, _ = execute("toy", _main, Cfg(), tmp_path / "run")
    files = json.loads((run / "manifest.json").read_text())["files"]
    assert set(files) == {"config.json", "summary.json", "summary_table.txt"} | {
        "cells/g/c0.npz",
        "cells/g/c1.npz",
    }
    for rel, digest in files.items():
        assert hashlib.sha256((run.path / rel).read_bytes()).hexdigest() == digest
    assert is_run_directory(run.path) and (run.path / LEDGER).exists()


# ----------------------------------------------------------------------------- cells
@pytest.mark.parametrize("damage", ["numbers", "shape", "dtype"])
def test_a_cell_that_parses_but_changed_is_recomputed(tmp_path, damage):
    """Altered numbers were used silently; a wrong-shaped cell failed every resume."""
    run = tmp_path / "run"
    execute("toy", _main, Cfg(n=3), run)
    cell = run / "cells" / "g" / "c1.npz"
    replacement = {
        "numbers": {"x": [1000]},
        "shape": {"x": np.zeros((4, 4))},
        "dtype": {"x": np.array(["a"])},
    }[damage]
    cell.write_bytes(npz_bytes(replacement))
    with pytest.warns(UserWarning, match="not what this run wrote"):
        _, summary = execute("toy", _main, Cfg(n=3), run)
    assert summary == {"total": 3}
    assert json.loads((run / "manifest.json").read_text())["cells"] == {
        "computed": 1,
        "resumed": 2,
    }


def test_a_fifo_as_a_cell_is_recomputed_not_opened(tmp_path):
    run = tmp_path / "run"
    execute("toy", _main, Cfg(n=2), run)
    cell = run / "cells" / "g" / "c0.npz"
    cell.unlink()
    os.mkfifo(cell)
    _, summary = execute("toy", _main, Cfg(n=2), run)
    assert summary == {"total": 1} and cell.is_file()


# ----------------------------------------------------------------------------- full disk
def _no_partials(folder):
    left = [p.name for p in folder.rglob("*") if TEMP_SUFFIX in p.name or "partial" in p.name]
    assert left == [], left


@pytest.mark.parametrize(
    "code, needle", [(errno.ENOSPC, "no space left"), (errno.EACCES, "permission denied")]
)
def test_full_disk_or_refused_write_is_one_line_and_leaves_nothing(
    tmp_path, monkeypatch, code, needle
):
    run = RunDir(tmp_path / "run")

    def fail(fd):
        raise OSError(code, os.strerror(code))

    monkeypatch.setattr(os, "fsync", fail)
    with pytest.raises(OSError) as info:
        run.write_text("summary.json", "{}")
    msg = str(info.value)
    assert needle in msg and "summary.json" in msg and "\n" not in msg
    assert not (tmp_path / "run" / "summary.json").exists()
    _no_partials(tmp_path / "run")


def test_posterior_nc_past_the_file_size_limit_is_an_error_not_a_crash(tmp_path):
    """`ulimit -f 50` while writing posterior.nc: an h5py traceback, then SIGSEGV (139),
    and .posterior.nc.partial left behind. (In this process: Python ignores SIGXFSZ, so
    the write fails with EFBIG; the limit is lifted again at once.)"""
    import resource

    import arviz as az

    run = RunDir(tmp_path / "run")
    idata = az.from_dict(posterior={"G": np.random.default_rng(0).normal(size=(1, 40000))})
    soft, hard = resource.getrlimit(resource.RLIMIT_FSIZE)
    resource.setrlimit(resource.RLIMIT_FSIZE, (50 * 1024, hard))
    try:
        with pytest.raises(OSError, match="file size limit") as info:
            run.write_netcdf("posterior.nc", idata)
    finally:
        resource.setrlimit(resource.RLIMIT_FSIZE, (soft, hard))
    assert "posterior.nc" in str(info.value) and "\n" not in str(info.value)
    assert not (tmp_path / "run" / "posterior.nc").exists()
    _no_partials(tmp_path / "run")


@pytest.mark.slow
def test_posterior_nc_past_the_file_size_limit_in_a_subprocess(tmp_path):
    """`ulimit -f 50` while writing posterior.nc: an h5py traceback, then SIGSEGV (139),
    and .posterior.nc.partial left behind."""
    code = textwrap.dedent(
        f"""
        import resource, sys
        import numpy as np, arviz as az
        from goalbayes.workflow import RunDir
        run = RunDir({str(tmp_path / "run")!r})
        idata = az.from_dict(posterior={{"G": np.random.default_rng(0).normal(size=(1, 40000))}})
        resource.setrlimit(resource.RLIMIT_FSIZE, (50 * 1024, resource.RLIM_INFINITY))
        try:
            run.write_netcdf("posterior.nc", idata)
        except OSError as exc:
            print("OSError:", exc)
            sys.exit(2)
        """
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert out.returncode == 2, (out.returncode, out.stderr[-500:])
    assert "file size limit" in out.stdout and "posterior.nc" in out.stdout
    assert not (tmp_path / "run" / "posterior.nc").exists()
    _no_partials(tmp_path / "run")


@pytest.mark.slow
def test_infer_under_ulimit_f_ends_with_one_line(tmp_path, series):
    """The whole command under `ulimit -f 50`: exit 2, one line, no partial file."""
    out = tmp_path / "r"
    cmd = (
        f"ulimit -f 50; {sys.executable} -m goalbayes.cli infer {series} --smoke --no-cache "
        f"--no-progress --out {out}"
    )
    res = subprocess.run(["bash", "-c", cmd], capture_output=True, text=True, timeout=600)
    assert res.returncode == 2, (res.returncode, res.stderr[-800:])
    err = res.stderr.strip().splitlines()
    assert err[-1].startswith("error: ") and "posterior.nc" in err[-1], err[-3:]
    assert "Traceback" not in res.stderr
    _no_partials(out)
