"""Resume and atomic writes: a run SIGKILLed mid-grid and started again finishes without
recomputing its finished cells, with results equal to an uninterrupted run."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from goalbayes.experiments import fig10_completion
from goalbayes.workflow.runs import ConfigError, execute, toml_from_config

#: 2 conditions x 19 goals = 38 cells of a few tenths of a second each.
CONFIG = fig10_completion.Config().smoke().replace(goal_step=0.05, conditions=("same", "mass4"))
N_CELLS = len(CONFIG.goals) * len(CONFIG.conditions)


def _command(cfg_path: Path, out: Path) -> list[str]:
    return [
        sys.executable,
        "-m",
        "goalbayes.cli",
        "run",
        "fig10_completion",
        "--config",
        str(cfg_path),
        "--out",
        str(out),
        "--no-cache",
    ]


def _cells(out: Path) -> list[Path]:
    return sorted((out / "cells" / "fig10").glob("*.npz"))


def _results(out: Path) -> tuple[dict, dict]:
    summary = json.loads((out / "summary.json").read_text())
    summary.pop("timing_s")
    return summary, dict(np.load(out / "fig10_loglik.npz"))


def test_sigkill_then_resume_equals_uninterrupted_run(tmp_path):
    cfg_path = tmp_path / "tiny.toml"
    cfg_path.write_text(toml_from_config(CONFIG))
    out = tmp_path / "killed"
    env = {**os.environ, "PYTHONUNBUFFERED": "1"}
    proc = subprocess.Popen(
        _command(cfg_path, out), env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE
    )
    deadline = time.monotonic() + 90
    while len(_cells(out)) < 4 and proc.poll() is None and time.monotonic() < deadline:
        time.sleep(0.05)
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    done_at_kill = len(_cells(out))
    assert 4 <= done_at_kill < N_CELLS, "the run was not killed mid-grid"
    assert not (out / "summary.json").exists()
    # every file that survived under its final name is complete
    for p in out.rglob("*"):
        if p.is_file() and not p.name.startswith("."):
            if p.suffix == ".npz":
                assert np.load(p)["counts"].ndim == 3
            elif p.suffix == ".json":
                json.loads(p.read_text())

    rerun = subprocess.run(_command(cfg_path, out), env=env, capture_output=True, text=True)
    assert rerun.returncode == 0, rerun.stderr
    manifest = json.loads((out / "manifest.json").read_text())
    assert manifest["cells"]["resumed"] >= done_at_kill
    assert manifest["cells"]["resumed"] + manifest["cells"]["computed"] == N_CELLS
    assert manifest["cells"]["computed"] < N_CELLS
    assert not list(out.rglob(".*.tmp")), "a temporary file survived the restart"

    fresh = tmp_path / "uninterrupted"
    execute(fig10_completion.NAME, fig10_completion.main, CONFIG, fresh)
    a, b = _results(out), _results(fresh)
    assert a[0] == json.loads(json.dumps(b[0]))
    for k in b[1]:
        np.testing.assert_array_equal(a[1][k], b[1][k])

    # running it once more recomputes nothing
    execute(fig10_completion.NAME, fig10_completion.main, CONFIG, out)
    assert json.loads((out / "manifest.json").read_text())["cells"]["computed"] == 0


def test_resume_refuses_a_different_config_unless_fresh(tmp_path):
    cfg = fig10_completion.Config().smoke().replace(conditions=("same",))
    execute(fig10_completion.NAME, fig10_completion.main, cfg, tmp_path / "r")
    other = cfg.replace(n_neighbors=5)
    with pytest.raises(ConfigError, match="different config.*n_neighbors"):
        execute(fig10_completion.NAME, fig10_completion.main, other, tmp_path / "r")
    name, main = fig10_completion.NAME, fig10_completion.main
    run, _ = execute(name, main, other, tmp_path / "r", fresh=True)
    manifest = json.loads((run / "manifest.json").read_text())
    assert manifest["cells"] == {"computed": len(cfg.goals), "resumed": 0}
    assert json.loads((run / "config.json").read_text())["n_neighbors"] == 5


def test_stale_temporaries_are_removed_and_corrupt_cells_recomputed(tmp_path):
    cfg = fig10_completion.Config().smoke().replace(conditions=("same",))
    run, first = execute(fig10_completion.NAME, fig10_completion.main, cfg, tmp_path / "r")
    cells = _cells(run.path)
    (cells[0].parent / ".same-b000.npz.abc.tmp").write_bytes(b"half")
    cells[1].write_bytes(b"not an npz")  # e.g. a disk error, never a kill
    run, second = execute(fig10_completion.NAME, fig10_completion.main, cfg, run.path)
    assert not list(run.path.rglob(".*.tmp"))
    manifest = json.loads((run / "manifest.json").read_text())
    assert manifest["cells"] == {"computed": 1, "resumed": len(cells) - 1}
    first.pop("timing_s"), second.pop("timing_s")
    assert first == second
