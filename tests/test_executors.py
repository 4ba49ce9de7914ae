"""Executors: the same seed gives the same numbers serially, on processes and on Dask."""

from __future__ import annotations

import io
import json

import numpy as np
import pytest

from goalbayes.experiments import fig10_completion
from goalbayes.workflow.executors import (
    DaskExecutor,
    ProcessExecutor,
    Progress,
    SerialExecutor,
    make_executor,
)
from goalbayes.workflow.runs import RunDir, execute, numpy_rng


def _toy_cell(shared, args):
    """A cell with its own seed: a draw scaled by the shared factor."""
    seed, n = args
    return {"x": shared["scale"] * numpy_rng(seed, "toy").normal(size=n)}


CELLS = [(f"c{i:02d}", (i, 3)) for i in range(7)]


def _fig10(tmp_path, executor, tag):
    cfg = fig10_completion.Config().smoke().replace(conditions=("same", "length2"))
    run, summary = execute(
        fig10_completion.NAME, fig10_completion.main, cfg, tmp_path / tag, executor=executor
    )
    summary.pop("timing_s")
    curves = dict(np.load(run / "fig10_loglik.npz"))
    return json.loads(json.dumps(summary)), curves


def _same(a, b):
    assert a[0] == b[0]
    assert a[1].keys() == b[1].keys()
    for k in a[1]:
        np.testing.assert_array_equal(a[1][k], b[1][k])


def test_toy_cells_agree_across_executors():
    ref = dict(SerialExecutor().map_cells(_toy_cell, {"scale": 2.0}, CELLS))
    with ProcessExecutor(2) as ex:
        got = dict(ex.map_cells(_toy_cell, {"scale": 2.0}, CELLS))
        again = dict(ex.map_cells(_toy_cell, {"scale": 3.0}, CELLS[:2]))  # pool reused
    assert got.keys() == ref.keys()
    for k in ref:
        np.testing.assert_array_equal(got[k]["x"], ref[k]["x"])
    np.testing.assert_array_equal(again["c00"]["x"], ref["c00"]["x"] * 1.5)


@pytest.fixture(scope="module")
def serial_fig10(tmp_path_factory):
    return _fig10(tmp_path_factory.mktemp("serial"), SerialExecutor(), "serial")


def test_fig10_same_numbers_serial_and_processes(tmp_path, serial_fig10):
    ref = serial_fig10
    with ProcessExecutor(2) as ex:
        _same(ref, _fig10(tmp_path, ex, "processes2"))
    with ProcessExecutor(1) as ex:
        _same(ref, _fig10(tmp_path, ex, "processes1"))


def test_fig10_same_numbers_on_dask(tmp_path, serial_fig10):
    pytest.importorskip("distributed")
    ref = serial_fig10
    with DaskExecutor(workers=2) as ex:
        assert ex.client.scheduler.address.startswith("tcp://127.0.0.1")
        _same(ref, _fig10(tmp_path, ex, "dask"))
        got = dict(ex.map_cells(_toy_cell, {"scale": 2.0}, CELLS))
    want = dict(SerialExecutor().map_cells(_toy_cell, {"scale": 2.0}, CELLS))
    for k in want:
        np.testing.assert_array_equal(got[k]["x"], want[k]["x"])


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
    bar = Progress(4, "grid", stream=quiet)
    for _ in range(4):
        bar.update()
    bar.close()
    assert quiet.getvalue() == ""

    tty = _Tty()
    bar = Progress(4, "grid", stream=tty, initial=1)
    assert "ETA --:--" in bar.line()
    bar.update()
    assert "2/4" in bar.line() and "ETA" in bar.line()
    bar.update(2)
    bar.close()
    text = tty.getvalue()
    assert text.startswith("\rgrid [") and "4/4" in text and text.endswith("\n")
