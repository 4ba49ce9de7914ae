"""Hostile inputs to run directories (issue 15, "Data loss"): nothing outside a run's own
files is deleted, the lock cannot be held twice, bad cells are recomputed."""

from __future__ import annotations

import dataclasses
import fcntl
import json
import subprocess
import sys

import pytest

from goalbayes.workflow import ConfigError, ExperimentConfig, RunDir, execute
from goalbayes.workflow.files import TEMP_SUFFIX as TEMP
from goalbayes.workflow.files import npz_bytes
from goalbayes.workflow.rundir import RunLock, is_run_directory, remove_stale_temporaries


@dataclasses.dataclass(frozen=True)
class Cfg(ExperimentConfig):
    n: int = 2


def _cell(shared, args):
    return {"x": [args]}


def _main(cfg, run: RunDir):
    res = run.grid(_cell, None, [(f"c{i}", i) for i in range(cfg.n)], name="g")
    return {"total": int(sum(r["x"][0] for r in res.values()))}


def test_out_onto_a_users_folder_deletes_none_of_its_hidden_tmp_files(tmp_path):
    """`--out` onto an existing folder deleted every hidden *.tmp below it (rglob)."""
    home = tmp_path / "home"
    (home / "project" / "deep").mkdir(parents=True)
    mine = [
        home / ".notes.tmp",
        home / ".draft.abcd1234.tmp",  # even one named like a temporary of ours
        home / "project" / ".x.tmp",
        home / "project" / "deep" / ".y.abcdefgh.tmp",
    ]
    for p in mine:
        p.write_text("precious")
    with pytest.raises(ConfigError, match="not a run directory"):  # issue 26: refused
        execute("toy", _main, Cfg(), home)
    execute("toy", _main, Cfg(), home, force=True)  # the user insists
    assert all(p.read_text() == "precious" for p in mine)
    # inside the run directory, later runs still leave the user's files alone
    execute("toy", _main, Cfg(), home)
    assert all(p.exists() for p in mine)


def test_stale_temporaries_only_the_runs_own(tmp_path):
    run = tmp_path / "run"
    execute("toy", _main, Cfg(), run)
    assert is_run_directory(run)
    nested = run / "nested"  # another run started inside this one
    execute("toy", _main, Cfg(), nested)
    ours = [
        run / f".summary.json.k3j4h5g6{TEMP}",
        run / "cells" / "g" / f".c0.npz.abcdefgh{TEMP}",
        run / "rows" / "k=5" / "cells" / "g" / f".c0.npz.abcdefgh{TEMP}",  # a sub-run's
    ]
    theirs = [
        run / ".notes.tmp",
        run / ".y.abcdefgh.tmp",
        run / "cells" / f".short{TEMP}",  # not our name pattern
        nested / f".summary.json.abcdefgh{TEMP}",  # the nested run's own
    ]
    for p in ours + theirs:
        p.parent.mkdir(parents=True, exist_ok=True)
        p.write_text("x")
    assert remove_stale_temporaries(run) == 3
    assert not any(p.exists() for p in ours) and all(p.exists() for p in theirs)
    plain = tmp_path / "plain"
    plain.mkdir()
    (plain / f".a.abcdefgh{TEMP}").write_text("x")
    assert remove_stale_temporaries(plain) == 0 and (plain / f".a.abcdefgh{TEMP}").exists()


def test_fresh_keeps_a_cells_folder_that_is_not_a_runs(tmp_path):
    """`--fresh` deleted a cells/ directory that was not a run's."""
    folder = tmp_path / "data"
    (folder / "cells").mkdir(parents=True)
    (folder / "cells" / "microscopy.tif").write_text("years of work")
    execute("toy", _main, Cfg(), folder, fresh=True, force=True)
    assert (folder / "cells" / "microscopy.tif").read_text() == "years of work"
    # of a real run, --fresh does discard the stored cells
    run = tmp_path / "run"
    execute("toy", _main, Cfg(), run)
    _, _ = execute("toy", _main, Cfg(n=3), run, fresh=True)
    assert json.loads((run / "manifest.json").read_text())["cells"]["resumed"] == 0


@pytest.mark.parametrize("out", ["", " "])
def test_empty_out_is_refused(tmp_path, monkeypatch, out):
    """`--out ""` made the current directory the run directory."""
    monkeypatch.chdir(tmp_path)
    with pytest.raises(ConfigError, match="must not be empty"):
        execute("toy", _main, Cfg(), out)
    assert list(tmp_path.iterdir()) == []


def test_the_lock_file_is_kept_so_two_holders_are_impossible(tmp_path):
    """The lock's file was unlinked before unlocking: a second process could then lock a
    new file of the same name while a third still held the old one."""
    run = tmp_path / "run"
    run.mkdir()
    with RunLock(run):
        with pytest.raises(ConfigError, match="in use by another process"):
            with RunLock(run):
                pass
    assert (run / ".lock").exists()  # kept after release
    inode = (run / ".lock").stat().st_ino
    with RunLock(run) as lock:
        assert (run / ".lock").stat().st_ino == inode  # the same file every time
        code = (
            "import fcntl, sys; fh = open(sys.argv[1], 'a');"
            "fcntl.flock(fh.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)"
        )
        other = subprocess.run([sys.executable, "-c", code, str(lock.path)], capture_output=True)
        assert other.returncode != 0 and b"BlockingIOError" in other.stderr
    fh = open(run / ".lock", "a")  # noqa: SIM115
    try:
        fcntl.flock(fh.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)  # free again
    finally:
        fh.close()


@pytest.mark.parametrize("damage", ["truncate", "garbage", "empty", "npy", "pickle"])
def test_a_damaged_cell_is_recomputed(tmp_path, damage):
    """A truncated cell .npz on resume raised BadZipFile."""
    import numpy as np

    run = tmp_path / "run"
    execute("toy", _main, Cfg(n=3), run)
    cell = run / "cells" / "g" / "c1.npz"
    data = cell.read_bytes()
    if damage == "truncate":
        cell.write_bytes(data[: len(data) // 2])
    elif damage == "garbage":
        cell.write_bytes(b"\x00" * 100)
    elif damage == "empty":
        cell.write_bytes(b"")
    elif damage == "npy":
        with open(cell, "wb") as fh:
            np.save(fh, np.arange(3))
    else:
        np.savez(open(cell, "wb"), x=np.array([object()], dtype=object))  # noqa: SIM115
    _, summary = execute("toy", _main, Cfg(n=3), run)
    assert summary == {"total": 3}
    assert json.loads((run / "manifest.json").read_text())["cells"] == {
        "computed": 1,
        "resumed": 2,
    }


def test_planted_symlinks_are_never_followed_to_delete_or_overwrite(tmp_path):
    outside = tmp_path / "outside"
    outside.mkdir()
    (outside / "keep.npz").write_bytes(b"not ours")
    (outside / f".keep.abcdefgh{TEMP}").write_bytes(b"not ours either")
    run = tmp_path / "run"
    execute("toy", _main, Cfg(n=2), run)
    cell = run / "cells" / "g" / "c0.npz"
    cell.unlink()
    cell.symlink_to(outside / "keep.npz")  # a cell pointing outside the run
    (run / "cells" / "g" / f".c9.npz.abcdefgh{TEMP}").symlink_to(outside / f".keep.abcdefgh{TEMP}")
    _, summary = execute("toy", _main, Cfg(n=2), run)
    assert summary == {"total": 1}
    assert not cell.is_symlink()  # replaced by the recomputed cell, the target untouched
    assert (outside / "keep.npz").read_bytes() == b"not ours"
    assert (outside / f".keep.abcdefgh{TEMP}").read_bytes() == b"not ours either"
    shutil_cells = run / "cells"
    for p in sorted(shutil_cells.rglob("*"), reverse=True):
        p.unlink() if not p.is_dir() or p.is_symlink() else p.rmdir()
    shutil_cells.rmdir()
    shutil_cells.symlink_to(outside)  # cells/ itself pointing outside
    (outside / "g").mkdir()
    (outside / "g" / "c0.npz").write_bytes(npz_bytes({"x": [99]}))  # a stale cell
    _, summary = execute("toy", _main, Cfg(n=3), run, fresh=True)
    assert (outside / "keep.npz").read_bytes() == b"not ours"
    assert (outside / "g" / "c0.npz").exists()  # the link is dropped, not its target
    assert not shutil_cells.is_symlink() and summary == {"total": 3}  # nothing stale resumed


@pytest.mark.slow
def test_process_workers_ignore_a_goalbayes_folder_in_the_working_directory(tmp_path):
    """A `goalbayes` folder in the working directory (another checkout) shadowed the
    installed package in every process-pool worker (Python 3.11's fork server imports with
    the working directory first): BrokenProcessPool. A fresh process (its own fork server),
    a decoy package that has no executors, two toy cells."""
    import subprocess
    import sys
    import textwrap

    decoy = tmp_path / "goalbayes" / "workflow"
    decoy.mkdir(parents=True)
    (tmp_path / "goalbayes" / "__init__.py").write_text("DECOY = True\n")
    (decoy / "__init__.py").write_text("")
    code = textwrap.dedent(
        """
        import sys
        sys.path = [p for p in sys.path if p not in ("", ".")]
        from goalbayes.workflow.executors import ProcessExecutor
        from goalbayes.workflow.seeds import child_seed
        with ProcessExecutor(2) as ex:
            got = dict(ex.map_cells(child_seed, 7, [("a", "x"), ("b", "y")]))
        assert got == {"a": child_seed(7, "x"), "b": child_seed(7, "y")}, got
        print("ok")
        """
    )
    out = subprocess.run(
        [sys.executable, "-c", code], cwd=tmp_path, capture_output=True, text=True, timeout=120
    )
    assert out.returncode == 0 and out.stdout.strip() == "ok", out.stderr[-2000:]
