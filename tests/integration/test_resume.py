"""Resume and atomic writes: a run SIGKILLed (or interrupted) mid-grid and started again
finishes without recomputing its finished cells, with results equal to an uninterrupted
run; the workers of a killed run do not outlive it.

The kill mechanics run on a tiny experiment (``toy_experiment.py``: numpy only, cells that
take a moment); the equality of a resumed real experiment is checked on a copy of the
session's Fig. 10 smoke run.
"""

from __future__ import annotations

import json
import os
import selectors
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import toy_experiment as toy  # beside this file (pytest puts its folder on sys.path)

from goalbayes.experiments import fig10_completion
from goalbayes.workflow import ConfigError, execute
from goalbayes.workflow.files import TEMP_SUFFIX

TOY = Path(toy.__file__)
N_CELLS = 24
#: The run is stopped once this many cells are stored; the cells after them hold.
HOLD_FROM = 6
#: The longest a test waits for an event of the run (a bound, never a synchronisation).
PATIENCE_S = 300.0


def _start(out: Path, *extra: str) -> subprocess.Popen:
    """The toy run in its own process group, its later cells held until it is stopped."""
    env = {**os.environ, "PYTHONUNBUFFERED": "1"}
    cmd = [sys.executable, str(TOY), str(out), "--cells", str(N_CELLS)]
    return subprocess.Popen(
        [*cmd, "--hold-from", str(HOLD_FROM), *extra],
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        start_new_session=True,  # its own process group, as a shell gives a command
    )


def _cells(out: Path) -> list[Path]:
    return sorted((out / "cells" / "toy").glob("*.npz"))


def _wait_for_stored_cells(proc: subprocess.Popen, workers: int = 1) -> None:
    """Block until the run has announced :data:`HOLD_FROM` stored cells (its ``written``
    lines) and ``workers`` cells holding (``holding`` lines: the workers wait inside them)."""
    seen = {b"written": 0, b"holding": 0}
    want = {b"written": HOLD_FROM, b"holding": workers}
    fd, pending = proc.stdout.fileno(), b""  # raw reads: a buffered reader hides lines
    with selectors.DefaultSelector() as sel:
        sel.register(fd, selectors.EVENT_READ)
        deadline = time.monotonic() + PATIENCE_S
        while any(seen[k] < want[k] for k in want):
            if not sel.select(max(deadline - time.monotonic(), 0.0)):
                raise AssertionError(f"the run announced {seen} (waited for {want})")
            chunk = os.read(fd, 65536)
            if not chunk:
                raise AssertionError(f"the run ended early: {proc.stderr.read().decode()}")
            *lines, pending = (pending + chunk).split(b"\n")
            for line in lines:
                word = line.split(b" ", 1)[0]
                if word in seen:
                    seen[word] += 1


def _session_processes(sid: int) -> list[int]:
    """Live (not zombie) processes of the session ``sid``."""
    ps = subprocess.run(["ps", "-o", "pid=,stat=", "-s", str(sid)], capture_output=True, text=True)
    rows = [line.split() for line in ps.stdout.splitlines()]
    return [int(pid) for pid, stat in rows if stat[0] not in "ZX"]


def _wait_for_exit(pids: list[int]) -> list[int]:
    """Block until every process in ``pids`` has exited (pidfd events); the ones still alive
    after :data:`PATIENCE_S`."""
    fds = {}
    for pid in pids:
        try:
            fds[os.pidfd_open(pid)] = pid
        except ProcessLookupError:  # already gone
            pass
    try:
        with selectors.DefaultSelector() as sel:
            for fd in fds:
                sel.register(fd, selectors.EVENT_READ)
            deadline = time.monotonic() + PATIENCE_S
            while sel.get_map():
                ready = sel.select(max(deadline - time.monotonic(), 0.0))
                if not ready:
                    break
                for key, _ in ready:
                    sel.unregister(key.fd)
            return sorted(fds[fd] for fd in sel.get_map())
    finally:
        for fd in fds:
            os.close(fd)


def _results(out: Path) -> tuple[dict, np.ndarray]:
    return json.loads((out / "summary.json").read_text()), np.load(out / "toy.npz")["x"]


@pytest.fixture(scope="module")
def uninterrupted(tmp_path_factory) -> tuple[dict, np.ndarray]:
    out = tmp_path_factory.mktemp("toy") / "uninterrupted"
    execute(toy.NAME, toy.main, toy.Config(cells=N_CELLS), out)
    return _results(out)


def _check_resume(out: Path, uninterrupted, at_least: int = 0) -> None:
    """A stopped run: complete files only, no summary; started again (without holding) it
    resumes its stored cells, computes the rest and equals the uninterrupted run."""
    done_at_stop = len(_cells(out))
    assert at_least <= done_at_stop < N_CELLS, "the run was not stopped mid-grid"
    assert not (out / "summary.json").exists()
    for p in out.rglob("*"):  # every file that survived under its final name is complete
        if p.is_file() and not p.name.startswith("."):
            if p.suffix == ".npz":
                assert np.load(p)["x"].shape == (3,)
            elif p.suffix == ".json":
                json.loads(p.read_text())
    rerun = subprocess.run([sys.executable, str(TOY), str(out), "--cells", str(N_CELLS)],
                           capture_output=True, text=True)  # fmt: skip
    assert rerun.returncode == 0, rerun.stderr
    manifest = json.loads((out / "manifest.json").read_text())
    assert manifest["cells"] == {"computed": N_CELLS - done_at_stop, "resumed": done_at_stop}
    assert not list(out.rglob(f".*{TEMP_SUFFIX}")), "a temporary file survived the restart"
    summary, x = _results(out)
    assert summary == uninterrupted[0]
    np.testing.assert_array_equal(x, uninterrupted[1])


def test_sigkill_then_resume_equals_uninterrupted_run(tmp_path, uninterrupted):
    out = tmp_path / "killed"
    proc = _start(out)
    _wait_for_stored_cells(proc)
    os.kill(proc.pid, signal.SIGKILL)
    proc.communicate()
    _check_resume(out, uninterrupted, at_least=HOLD_FROM)
    # running it once more recomputes nothing
    execute(toy.NAME, toy.main, toy.Config(cells=N_CELLS), out)
    assert json.loads((out / "manifest.json").read_text())["cells"]["computed"] == 0


def test_workers_exit_when_a_processes_run_is_sigkilled(tmp_path, uninterrupted):
    """Issue 15: the forkserver and workers of a SIGKILLed run never exited."""
    out = tmp_path / "killed"
    proc = _start(out, "--executor", "processes")
    _wait_for_stored_cells(proc, workers=2)
    others = [pid for pid in _session_processes(proc.pid) if pid != proc.pid]
    assert len(others) >= 2  # the forkserver and the workers, held in their cells
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    assert _wait_for_exit(others) == [], "processes of the killed run survived"
    proc.communicate()
    _check_resume(out, uninterrupted, at_least=HOLD_FROM)


def test_ctrl_c_of_a_processes_run_exits_130_and_resumes(tmp_path, uninterrupted):
    """Issue 15: Ctrl-C ended 3 of 8 runs with a segmentation fault (exit 139)."""
    out = tmp_path / "interrupted"
    proc = _start(out, "--executor", "processes")
    _wait_for_stored_cells(proc, workers=2)  # both workers are held inside their cells
    os.killpg(proc.pid, signal.SIGINT)  # what a terminal's Ctrl-C does
    _, err = proc.communicate(timeout=PATIENCE_S)
    assert proc.returncode == 130, err.decode()
    assert b"Fatal Python error" not in err and b"Traceback" not in err
    _check_resume(out, uninterrupted, at_least=HOLD_FROM)


def test_resume_refuses_a_different_config_unless_fresh(tmp_path):
    cfg = toy.Config(cells=5)
    execute(toy.NAME, toy.main, cfg, tmp_path / "r")
    other = cfg.replace(size=4)
    with pytest.raises(ConfigError, match="different config.*size"):
        execute(toy.NAME, toy.main, other, tmp_path / "r")
    run, _ = execute(toy.NAME, toy.main, other, tmp_path / "r", fresh=True)
    manifest = json.loads((run / "manifest.json").read_text())
    assert manifest["cells"] == {"computed": 5, "resumed": 0}
    assert json.loads((run / "config.json").read_text())["size"] == 4


def test_stale_temporaries_removed_and_corrupt_cells_of_fig10_recomputed(tmp_path, fig10_smoke):
    """A resumed real experiment gives the same numbers; a 0-byte, garbage or truncated
    cell is recomputed (issue 15: a truncated .npz raised BadZipFile)."""
    shared, first = fig10_smoke
    out = tmp_path / "r"
    shutil.copytree(shared.path, out)
    cells = sorted((out / "cells" / "fig10").glob("*.npz"))
    every_cell = list((out / "cells").glob("fig10*/*.npz"))  # with the -<body>-invariant grids
    (cells[0].parent / f".same-b000.npz.abcd1234{TEMP_SUFFIX}").write_bytes(b"half")
    cells[1].write_bytes(b"not an npz")  # e.g. a disk error, never a kill
    cells[2].write_bytes(cells[2].read_bytes()[:-40])  # truncated
    cells[3].write_bytes(b"")
    cfg = fig10_completion.Config().smoke()
    run, second = execute(fig10_completion.NAME, fig10_completion.main, cfg, out)
    assert not list(run.path.rglob(f".*{TEMP_SUFFIX}"))
    manifest = json.loads((run / "manifest.json").read_text())
    assert manifest["cells"] == {"computed": 3, "resumed": len(every_cell) - 3}
    first, second = dict(first), dict(second)
    first.pop("timing_s"), second.pop("timing_s")
    assert json.loads(json.dumps(first)) == json.loads(json.dumps(second))
