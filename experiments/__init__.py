"""Experiments: one module per paper figure or table.

Each module defines ``NAME``, ``DESCRIPTION``, a frozen ``Config`` (a
:class:`goalbayes.runs.ExperimentConfig` with a ``smoke()`` variant) and
``main(config, run) -> dict``; run one with ``goalbayes run NAME`` or
``python -m goalbayes.experiments.NAME``. Every module must be listed here: a test runs
each listed experiment in smoke mode and fails on a module that is not listed.
"""

from __future__ import annotations

import importlib
from types import ModuleType

#: name -> one-line description; the module is ``goalbayes.experiments.<name>``.
EXPERIMENTS: dict[str, str] = {
    "fig04_demonstrations": (
        "Fig. 4: angle and energy of goal-failed vs goal-achieved demonstrations"
    ),
    "fig13_irl": "Fig. 13: MaxEnt IRL reward map of the goal-failed demonstration (64 x 64)",
}


def load(name: str) -> ModuleType:
    """Import the experiment module ``name``; ValueError for an unknown name."""
    if name not in EXPERIMENTS:
        known = ", ".join(sorted(EXPERIMENTS))
        raise ValueError(f"unknown experiment {name!r}; known experiments: {known}")
    return importlib.import_module(f"goalbayes.experiments.{name}")
