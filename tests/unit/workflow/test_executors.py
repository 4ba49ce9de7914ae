"""Executors: the same seed gives the same numbers serially and on processes (toy cells;
Fig. 10 on processes: tests/integration/test_cli.py, on Dask: test_executors_experiment.py)."""

from __future__ import annotations

import io
import os

import numpy as np
import pytest

from goalbayes.workflow import RunDir, numpy_rng
from goalbayes.workflow.executors import (
    ProcessExecutor,
    SerialExecutor,
    limit_threads,
    make_executor,
    progress_bar,
)


def _toy_cell(shared, args):
    """A cell with its own seed: a draw scaled by the shared factor."""
    seed, n = args
    return {"x": shared["scale"] * numpy_rng(seed, "toy").normal(size=n)}


CELLS = [(f"c{i:02d}", (i, 3)) for i in range(7)]


def test_toy_cells_agree_across_executors():
    ref = dict(SerialExecutor().map_cells(_toy_cell, {"scale": 2.0}, CELLS))
    with ProcessExecutor(2) as ex:
        got = dict(ex.map_cells(_toy_cell, {"scale": 2.0}, CELLS))
        again = dict(ex.map_cells(_toy_cell, {"scale": 3.0}, CELLS[:2]))  # pool reused
    assert got.keys() == ref.keys()
    for k in ref:
        np.testing.assert_array_equal(got[k]["x"], ref[k]["x"])
    np.testing.assert_array_equal(again["c00"]["x"], ref["c00"]["x"] * 1.5)


def test_grid_results_keyed_not_ordered(tmp_path):
    class Reversed(SerialExecutor):
        def map_cells(self, fn, shared, cells):
            yield from reversed(list(super().map_cells(fn, shared, cells)))

    run = RunDir(tmp_path / "r", executor=Reversed())
    got = run.grid(_toy_cell, {"scale": 1.0}, CELLS, name="toy")
    assert list(got) == [k for k, _ in CELLS]
    assert sorted(p.name for p in (tmp_path / "r" / "cells" / "toy").iterdir()) == [
        f"{k}.npz" for k, _ in CELLS
    ]
    with pytest.raises(ValueError, match="duplicate"):
        run.grid(_toy_cell, {"scale": 1.0}, CELLS + CELLS[:1], name="dup")
    with pytest.raises(ValueError, match="file-name-safe"):
        run.grid(_toy_cell, {"scale": 1.0}, [("a/b", (0, 1))], name="bad")


def test_make_executor_rejects_bad_input():
    with pytest.raises(ValueError, match="unknown executor"):
        make_executor("threads")
    with pytest.raises(ValueError, match="workers"):
        make_executor("processes", workers=-1)
    assert make_executor("serial").describe() == {"executor": "serial", "workers": 1}


class _Tty(io.StringIO):
    def isatty(self):
        return True


def test_progress_bar_on_a_terminal_quiet_otherwise():
    quiet = io.StringIO()
    with progress_bar(4, "grid", stream=quiet) as bar:
        for _ in range(4):
            bar.update()
    assert quiet.getvalue() == ""

    tty = _Tty()
    with progress_bar(4, "grid", stream=tty, initial=1) as bar:
        bar.update()
        bar.update(2)
    text = tty.getvalue()
    assert "grid" in text and "4/4" in text and "1/4" in text
    forced = io.StringIO()
    with progress_bar(2, "x", stream=forced, enabled=True) as bar:
        bar.update(2)
    assert "2/2" in forced.getvalue()


def test_limit_threads_sets_the_environment(monkeypatch):
    for var in ("OMP_NUM_THREADS", "MKL_NUM_THREADS", "OPENBLAS_NUM_THREADS"):
        monkeypatch.delenv(var, raising=False)
    limit_threads(1)
    assert os.environ["OMP_NUM_THREADS"] == "1" and os.environ["MKL_NUM_THREADS"] == "1"


def _busy_cell(shared, args):
    """A cell that works for ``args`` seconds (a workload, not a synchronisation)."""
    import threading

    threading.Event().wait(args)
    return {"x": np.array([args])}


def test_terminate_stops_busy_workers_at_once():
    ex = ProcessExecutor(2)
    cells = iter(ex.map_cells(_busy_cell, None, [("a", 0.0), ("b", 600.0), ("c", 600.0)]))
    assert next(cells)[0] == "a"
    workers = list(ex._pool._processes.values())
    ex.terminate()
    # the busy cells would run for 10 minutes: terminate() killed every worker (joining a
    # killed process returns as soon as it is reaped, however loaded the machine)
    for p in workers:
        p.join(timeout=120)
    assert all(not p.is_alive() for p in workers)
    ex.terminate()  # idempotent
    ex.close()


# --------------------------------------------------------------------------- many runs
class _ToyExperiment:
    """A stand-in experiment module: NAME, Config, main (a grid of two toy cells)."""

    def __init__(self, name):
        import dataclasses

        from goalbayes.workflow import ExperimentConfig

        @dataclasses.dataclass(frozen=True)
        class Config(ExperimentConfig):
            scale: float = 1.0

        self.NAME, self.Config, self.__name__ = name, Config, __name__

    def main(self, config, run):
        got = run.grid(_toy_cell, {"scale": config.scale}, CELLS[:2], name="toy")
        return {"x0": float(got["c00"]["x"][0]), "pid": os.getpid()}


_TOYS = {n: _ToyExperiment(n) for n in ("big", "small", "third")}


class _InProcessPool(ProcessExecutor):
    """A two-worker pool whose cells run here, in order (what is sent where, no spawn)."""

    def map_cells(self, fn, shared, cells):
        self.sent = [*getattr(self, "sent", []), (fn.__name__, [k for k, _ in cells])]
        return SerialExecutor().map_cells(fn, shared, cells)


def test_execute_many_puts_cells_and_whole_experiments_on_the_pool(tmp_path, monkeypatch):
    import json

    from goalbayes.workflow import runner
    from goalbayes.workflow.runner import RunOptions, execute_many

    monkeypatch.setattr(runner, "_import_experiment", lambda n: _TOYS[n.split(":")[1]])
    for name, toy in _TOYS.items():
        toy.__name__ = f"toy:{name}"
    jobs = [(t, t.Config(scale=2.0), tmp_path / n) for n, t in _TOYS.items()]
    options = RunOptions(record={"executor": "processes", "workers": 2})
    pool = _InProcessPool(2)
    walls = execute_many(jobs, options, pool, in_cells={"big"}, announce=lambda s: None)
    assert set(walls) == set(_TOYS)
    # "big" here with its cells on the pool, then "small" and "third" each one cell
    assert pool.sent == [("_toy_cell", ["c00", "c01"]), ("_experiment_cell", ["small", "third"])]
    ref = dict(SerialExecutor().map_cells(_toy_cell, {"scale": 2.0}, CELLS[:1]))["c00"]["x"][0]
    for name in _TOYS:
        man = json.loads((tmp_path / name / "manifest.json").read_text())
        summ = json.loads((tmp_path / name / "summary.json").read_text())
        assert man["executor"] == "processes" and summ["x0"] == ref  # same numbers anywhere
        assert ("whole experiment" in man["placement"]) == (name != "big")
    # serially (or a single whole experiment): the plain loop, nothing sent as a whole
    serial = _InProcessPool(1)
    execute_many(jobs[:2], RunOptions(fresh=True), serial, in_cells={"big"}, announce=print)
    assert all(fn == "_toy_cell" for fn, _ in serial.sent)
