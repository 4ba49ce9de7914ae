"""Fig. 10 gives the same numbers on every executor as in the session's serial smoke run.

The default suite checks the processes executor through the command line
(tests/integration/test_cli.py::test_run_with_processes_matches_serial_and_writes_manifest);
the single-worker pool and the Dask cluster (about 10 s of cluster start-up) are ``slow``.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from goalbayes.experiments import fig10_completion
from goalbayes.workflow import execute, numpy_rng
from goalbayes.workflow.executors import DaskExecutor, ProcessExecutor, SerialExecutor


def _fig10(out, executor):
    cfg = fig10_completion.Config().smoke()
    run, summary = execute(
        fig10_completion.NAME, fig10_completion.main, cfg, out, executor=executor
    )
    return _numbers(run.path, summary)


def _numbers(path, summary):
    summary = dict(summary)
    summary.pop("timing_s", None)
    return json.loads(json.dumps(summary)), dict(np.load(path / "fig10_loglik.npz"))


def _same(a, b):
    assert a[0] == b[0]
    assert a[1].keys() == b[1].keys()
    for k in a[1]:
        np.testing.assert_array_equal(a[1][k], b[1][k])


def _toy_cell(shared, args):
    seed, n = args
    return {"x": shared["scale"] * numpy_rng(seed, "toy").normal(size=n)}


CELLS = [(f"c{i:02d}", (i, 3)) for i in range(7)]


@pytest.mark.slow
def test_fig10_same_numbers_on_one_process(tmp_path, fig10_smoke):
    run, summary = fig10_smoke
    with ProcessExecutor(1) as ex:
        _same(_numbers(run.path, summary), _fig10(tmp_path / "processes1", ex))


@pytest.mark.slow
def test_fig10_same_numbers_on_dask(tmp_path, fig10_smoke):
    pytest.importorskip("distributed")
    run, summary = fig10_smoke
    with DaskExecutor(workers=2) as ex:
        assert ex.client.scheduler.address.startswith("tcp://127.0.0.1")
        _same(_numbers(run.path, summary), _fig10(tmp_path / "dask", ex))
        got = dict(ex.map_cells(_toy_cell, {"scale": 2.0}, CELLS))
    want = dict(SerialExecutor().map_cells(_toy_cell, {"scale": 2.0}, CELLS))
    for k in want:
        np.testing.assert_array_equal(got[k]["x"], want[k]["x"])
