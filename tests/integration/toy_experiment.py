"""A tiny experiment for the mechanics of runs (resume, kill, executors): a grid of cells
that each draw from their own seed and take a moment.

Run it as ``python toy_experiment.py OUT [--executor processes] [--cells N] [--delay S]``
(the command line of a real run, without the numerical stack).
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
import time

import numpy as np

from goalbayes.workflow import ConfigError, ExperimentConfig, RunDir, execute, numpy_rng

NAME = "toy"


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


def cell(shared: dict, args: tuple[int, int, float]) -> dict[str, np.ndarray]:
    """One cell: ``size`` draws of its own seed, scaled by the shared factor."""
    seed, size, delay = args
    if delay:
        time.sleep(delay)
    return {"x": shared["scale"] * numpy_rng(seed, "toy").normal(size=size)}


def main(config: Config, run: RunDir) -> dict:
    cells = [
        (f"c{i:03d}", (config.seed * 1000 + i, config.size, config.delay))
        for i in range(config.cells)
    ]
    results = run.grid(cell, {"scale": 2.0}, cells, name="toy")
    total = np.stack([r["x"] for r in results.values()])
    run.write_npz("toy.npz", x=total)
    return {"mean": float(total.mean()), "cells": len(results)}


def cli(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser()
    parser.add_argument("out")
    parser.add_argument("--executor", default="serial")
    parser.add_argument("--cells", type=int, default=40)
    parser.add_argument("--delay", type=float, default=0.05)
    args = parser.parse_args(argv)
    from goalbayes.workflow.executors import make_executor

    config = Config(cells=args.cells, delay=args.delay)
    try:
        with make_executor(args.executor, 2) as executor:
            execute(NAME, main, config, args.out, executor=executor)
    except KeyboardInterrupt:
        return 130
    return 0


if __name__ == "__main__":
    sys.exit(cli())
