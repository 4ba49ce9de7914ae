"""A tiny experiment for the mechanics of runs (resume, kill, executors): a grid of cells
that each draw from their own seed and take a moment.

Run it as ``python toy_experiment.py OUT [--executor processes] [--cells N] [--delay S]
[--hold-from I]`` (the command line of a real run, without the numerical stack). For the
tests that stop a run mid-grid, it announces every stored cell on standard output
(``written <key>``, printed after the cell's file is in place), and ``--hold-from I`` makes
the cells from index ``I`` on wait until the run is interrupted, so a run can be stopped
mid-grid on an event rather than by timing. Holding is not part of the config: a held run
resumes without it.
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import signal
import sys
import threading

import numpy as np

from goalbayes.workflow import ConfigError, ExperimentConfig, RunDir, execute, numpy_rng

NAME = "toy"
#: The longest a held cell waits for the interruption (then it finishes normally).
HOLD_S = 600.0
#: Cells from this index on hold (set by ``--hold-from``; negative: none).
HOLD_FROM = -1


@dataclasses.dataclass(frozen=True)
class Config(ExperimentConfig):
    """A grid of ``cells`` cells of ``size`` normal draws, each taking ``delay`` seconds.

    Attributes:
        cells: Number of grid cells.
        size: Draws per cell.
        delay: Seconds each cell sleeps (so that a run can be killed mid-grid).
    """

    cells: int = 40
    size: int = 3
    delay: float = 0.0

    def validate(self) -> None:
        super().validate()
        if self.cells < 1:
            raise ConfigError(f"cells must be >= 1, got {self.cells}")


def cell(shared: dict, args: tuple[int, int, int, float]) -> dict[str, np.ndarray]:
    """One cell: ``size`` draws of its own seed, scaled by the shared factor.

    The cell works for ``delay`` seconds; a held cell (index >= ``shared["hold_from"] >= 0``)
    waits until its process receives SIGINT (at most :data:`HOLD_S`), then finishes.
    """
    index, seed, size, delay = args
    if 0 <= shared["hold_from"] <= index:
        _hold(f"c{index:03d}")
    elif delay:
        threading.Event().wait(delay)  # a workload
    return {"x": shared["scale"] * numpy_rng(seed, "toy").normal(size=size)}


def _announce(line: str) -> None:
    """One line on standard output in a single write: the run and its workers share the
    pipe, so a line must not be split (``print`` writes the text and its newline apart)."""
    os.write(sys.stdout.fileno(), f"{line}\n".encode())


#: Set once this process has received SIGINT while holding: later cells no longer hold (a
#: worker may already have the next cells of its queue).
_INTERRUPTED = threading.Event()


def _hold(key: str) -> None:
    """Wait in the cell until this process receives SIGINT (a terminal's Ctrl-C reaches the
    whole process group), then let the cell finish; announce ``holding <key>`` first."""
    if _INTERRUPTED.is_set():
        return
    previous = signal.signal(signal.SIGINT, lambda *_: _INTERRUPTED.set())
    try:
        _announce(f"holding {key}")
        _INTERRUPTED.wait(HOLD_S)
    finally:
        signal.signal(signal.SIGINT, previous)


class Announcing:
    """An executor that prints ``written <key>`` once the run has stored each cell.

    :meth:`RunDir.grid` writes a cell's file before it asks for the next result, so the line
    printed when the generator resumes follows the write.
    """

    def __init__(self, executor) -> None:
        self._executor = executor

    def map_cells(self, fn, shared, cells):
        for key, result in self._executor.map_cells(fn, shared, cells):
            yield key, result
            _announce(f"written {key}")

    def __getattr__(self, name: str):
        return getattr(self._executor, name)


def main(config: Config, run: RunDir) -> dict:
    cells = [
        (f"c{i:03d}", (i, config.seed * 1000 + i, config.size, config.delay))
        for i in range(config.cells)
    ]
    results = run.grid(cell, {"scale": 2.0, "hold_from": HOLD_FROM}, cells, name="toy")
    total = np.stack([r["x"] for r in results.values()])
    run.write_npz("toy.npz", x=total)
    return {"mean": float(total.mean()), "cells": len(results)}


def cli(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser()
    parser.add_argument("out")
    parser.add_argument("--executor", default="serial")
    parser.add_argument("--cells", type=int, default=40)
    parser.add_argument("--delay", type=float, default=0.0)
    parser.add_argument("--hold-from", type=int, default=-1)
    args = parser.parse_args(argv)
    from goalbayes.workflow.executors import make_executor

    global HOLD_FROM
    HOLD_FROM = args.hold_from
    config = Config(cells=args.cells, delay=args.delay)
    try:
        with make_executor(args.executor, 2) as executor:
            execute(NAME, main, config, args.out, executor=Announcing(executor))
    except KeyboardInterrupt:
        return 130
    return 0


if __name__ == "__main__":
    sys.exit(cli())
