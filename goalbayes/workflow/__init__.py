"""The workflow layer: configs, seeds, run directories, the cache, executors and the report
(docs/design.md §2).

Modules: :mod:`~goalbayes.workflow.config` (experiment configs, TOML, the goal grid),
:mod:`~goalbayes.workflow.seeds`, :mod:`~goalbayes.workflow.files` (atomic files, JSON,
tables, figures), :mod:`~goalbayes.workflow.rundir` (run directories, manifests, the run
lock), :mod:`~goalbayes.workflow.runner` (:func:`execute`, :func:`script_main`),
:mod:`~goalbayes.workflow.budget` (the work and memory of a config, checked before a run),
:mod:`~goalbayes.workflow.cache` and :mod:`~goalbayes.workflow.codec` (the pickle-free
cache), :mod:`~goalbayes.workflow.executors`, :mod:`~goalbayes.workflow.timing` and
:mod:`~goalbayes.workflow.report`. Everything here is light to import (NumPy only); the
cache and executors load on first use.
"""

from __future__ import annotations

from goalbayes.workflow.config import (
    ArmDemonstrationConfig,
    ConfigError,
    DemonstrationConfig,
    ExperimentConfig,
    config_from_mapping,
    config_hash,
    field_docs,
    load_config,
    regular_grid,
    toml_from_config,
)
from goalbayes.workflow.files import (
    atomic_write_bytes,
    atomic_write_json,
    atomic_write_text,
    save_figure,
    table_csv,
    table_markdown,
    to_jsonable,
    write_table,
)
from goalbayes.workflow.rundir import RunDir, manifest
from goalbayes.workflow.runner import default_run_path, execute, script_main
from goalbayes.workflow.seeds import child_seed, numpy_rng
from goalbayes.workflow.timing import Timer

_LAZY = {
    "Cache": "goalbayes.workflow.cache",
    "cached": "goalbayes.workflow.cache",
    "source_digest": "goalbayes.workflow.cache",
    "EXECUTORS": "goalbayes.workflow.executors",
    "Executor": "goalbayes.workflow.executors",
    "make_executor": "goalbayes.workflow.executors",
    "progress_bar": "goalbayes.workflow.executors",
}


def __getattr__(name: str):
    # The cache and the executors load on first use, so that `goalbayes --help` stays fast.
    if name in _LAZY:
        import importlib

        return getattr(importlib.import_module(_LAZY[name]), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


__all__ = [
    "EXECUTORS",
    "ArmDemonstrationConfig",
    "Cache",
    "ConfigError",
    "DemonstrationConfig",
    "Executor",
    "ExperimentConfig",
    "RunDir",
    "Timer",
    "atomic_write_bytes",
    "atomic_write_json",
    "atomic_write_text",
    "cached",
    "child_seed",
    "config_from_mapping",
    "config_hash",
    "default_run_path",
    "execute",
    "field_docs",
    "load_config",
    "make_executor",
    "manifest",
    "numpy_rng",
    "progress_bar",
    "regular_grid",
    "save_figure",
    "script_main",
    "source_digest",
    "table_csv",
    "table_markdown",
    "to_jsonable",
    "toml_from_config",
    "write_table",
]
