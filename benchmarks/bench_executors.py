"""Executors on the Fig. 10 grid: serial vs a local process pool vs a Dask LocalCluster.

The demonstration's likelihood is fitted once (outside the timings); then the full
default Fig. 10 grid (3 conditions x 19 goals = 57 cells of 20 simulated and symbolised
actions) runs with each executor, candidates not cached, and the wall time of the grid
(pool/cluster start-up included) is reported as a ratio to serial. The cells' results
are checked to be identical across executors.

``python -m benchmarks executors`` (options: ``--workers N``, ``--smoke``).
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time

import numpy as np

from goalbayes.experiments import fig10_completion
from goalbayes.studies.completion import completion_cells, counts_cell, demo_likelihood
from goalbayes.workflow import RunDir, Timer
from goalbayes.workflow.executors import DaskExecutor, ProcessExecutor, SerialExecutor


def _time_grid(executor, likelihood, config) -> tuple[float, dict]:
    with tempfile.TemporaryDirectory() as tmp:
        run = RunDir(tmp, executor=executor, progress=False)
        cells = completion_cells(config, run.cache)
        t = time.perf_counter()
        results = run.grid(counts_cell, likelihood, cells, name="bench")
        return time.perf_counter() - t, {k: v["counts"] for k, v in results.items()}


def main(argv: list[str] | None = None) -> dict:
    parser = argparse.ArgumentParser(prog="python -m benchmarks executors")
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--smoke", action="store_true", help="the smoke grid (seconds)")
    parser.add_argument("--no-dask", action="store_true")
    args = parser.parse_args(argv or [])
    config = fig10_completion.Config()
    if args.smoke:
        config = config.smoke()
    likelihood = demo_likelihood(config, Timer(), None)["likelihood"]
    result: dict = {
        "grid_cells": len(config.goals) * len(config.conditions),
        "actions_per_cell": config.num_actions,
        "workers": args.workers,
        "cores": len(os.sched_getaffinity(0)),
        "load_average_before": list(os.getloadavg()),
    }
    serial_s, ref = _time_grid(SerialExecutor(), likelihood, config)
    result["serial_s"] = serial_s
    executors = [("processes", lambda: ProcessExecutor(args.workers))]
    if not args.no_dask:
        try:
            import distributed  # noqa: F401

            executors.append(("dask", lambda: DaskExecutor(workers=args.workers)))
        except ImportError:
            result["dask"] = "distributed not installed"
    for name, make in executors:
        t = time.perf_counter()
        with make() as ex:
            startup = time.perf_counter() - t
            wall, got = _time_grid(ex, likelihood, config)
            # a second grid on the warm pool/cluster (what a multi-grid run sees)
            warm, _ = _time_grid(ex, likelihood, config)
        assert got.keys() == ref.keys()
        assert all(np.array_equal(got[k], ref[k]) for k in ref), f"{name} differs from serial"
        result[f"{name}_startup_s"] = startup
        result[f"{name}_s"] = wall
        result[f"{name}_warm_s"] = warm
        result[f"{name}_over_serial_speedup"] = serial_s / (startup + wall)
        result[f"{name}_warm_speedup"] = serial_s / warm
    result["target_processes_speedup"] = 1.7
    result["load_average_after"] = list(os.getloadavg())
    for k, v in result.items():
        print(f"{k:>32}: {v:.4g}" if isinstance(v, float) else f"{k:>32}: {v}")
    return result


if __name__ == "__main__":
    main()
