"""Running an experiment: :func:`execute` (the library entry) and :func:`script_main` (the
``python -m goalbayes.experiments.NAME`` entry); docs/design.md §2.

An experiment is a module with a frozen config dataclass (a subclass of
:class:`~goalbayes.workflow.config.ExperimentConfig`) and a function
``main(config, run: RunDir) -> dict`` that writes its figures and tables into ``run`` and
returns the headline numbers. :func:`execute` makes the run directory and writes
``config.json`` (the effective config), ``manifest.json`` (versions, git commit, seed, wall
time and, when the config declares one with ``method()``, the method configuration
:func:`~goalbayes.workflow.rundir.method_record`, and, when the summary has one, the
``sensor`` a goal run assumed) and ``summary.json`` (what ``main`` returned), each
atomically.
"""

from __future__ import annotations

import argparse
import dataclasses
import datetime as _dt
import json
import os
import sys
import time
import warnings
from collections.abc import Callable, Collection, Mapping, Sequence
from pathlib import Path
from types import ModuleType
from typing import TYPE_CHECKING, Any

from goalbayes.workflow.budget import check_budget
from goalbayes.workflow.config import ConfigError, ExperimentConfig, config_hash, load_config
from goalbayes.workflow.files import to_jsonable
from goalbayes.workflow.rundir import (
    LEDGER,
    Ledger,
    RunDir,
    RunLock,
    is_legacy_run_directory,
    is_run_directory,
    manifest,
    method_record,
    remove_own_cells,
    remove_stale_temporaries,
)

if TYPE_CHECKING:
    from goalbayes.workflow.cache import Cache
    from goalbayes.workflow.executors import Executor

__all__ = [
    "RunOptions",
    "default_run_path",
    "execute",
    "execute_many",
    "headline_rows",
    "print_result",
    "script_main",
]

#: Rows of the headline table printed after a run.
HEADLINE_ROWS = 12


def default_run_path(
    name: str, config: ExperimentConfig | None = None, root: str | os.PathLike = "runs"
) -> Path:
    """``runs/NAME-<config hash>``: the same command resumes the same directory.

    Without a config, a timestamped ``runs/NAME-YYYYmmdd-HHMMSS``.
    """
    if config is not None:
        return Path(root) / f"{name}-{config_hash(config, length=10)}"
    stamp = _dt.datetime.now().strftime("%Y%m%d-%H%M%S")
    return Path(root) / f"{name}-{stamp}"


#: Entries of a folder that do not make it "non-empty" for :func:`check_destination`.
_IGNORED_ENTRIES = (".lock", LEDGER)


def check_destination(out: str | os.PathLike, *, force: bool = False) -> Path:
    """Refuse a run directory that would put a user's files at risk.

    Refused always: the file-system root, the user's home folder, and an unexpanded
    ``~``. Refused unless ``force``: an existing folder that holds anything and is not a
    run directory (:func:`~goalbayes.workflow.rundir.is_run_directory`). Even with
    ``force`` a user's file is never overwritten: the run's writes are checked against its
    ledger (:class:`~goalbayes.workflow.rundir.RunDir`).

    Returns:
        ``out`` as a :class:`~pathlib.Path`.

    Raises:
        ConfigError: one line naming the folder and what would work.
    """
    path = Path(out)
    text = str(out)
    if text.startswith("~"):
        raise ConfigError(
            f"--out {text}: '~' was not expanded (quoted?); give the folder's full path"
        )
    try:
        resolved = path.resolve()
    except (OSError, RuntimeError) as exc:
        raise ConfigError(f"--out {path}: cannot resolve the path ({exc})") from None
    home = Path(os.path.expanduser("~")).resolve()
    if resolved == Path(resolved.anchor) or resolved == home:
        what = "the file-system root" if resolved == Path(resolved.anchor) else "your home folder"
        raise ConfigError(
            f"--out {path} is {what}; a run writes several files, so name a new folder "
            f"such as {path / 'goalbayes-run'}"
        )
    if path.is_dir() and not force and not is_run_directory(path):
        try:
            entries = [p.name for p in path.iterdir() if p.name not in _IGNORED_ENTRIES]
        except OSError as exc:
            raise ConfigError(f"--out {path} cannot be listed: {exc.strerror or exc}") from None
        if entries:
            raise ConfigError(
                f"--out {path} holds {len(entries)} file(s) and is not a run directory; "
                "use a new or empty folder, or --force to write beside them (files of yours "
                "are never overwritten)"
            )
    return path


def _config_diff(old: Mapping[str, Any], new: Mapping[str, Any]) -> list[str]:
    keys = set(old) | set(new)
    return sorted(k for k in keys if old.get(k, object()) != new.get(k, object()))


def execute(
    name: str,
    main: Callable[[Any, RunDir], Mapping[str, Any]],
    config: ExperimentConfig,
    out: str | os.PathLike | None = None,
    *,
    executor: Executor | None = None,
    cache: Cache | None = None,
    progress: bool | None = None,
    fresh: bool = False,
    figure_format: str | None = None,
    dpi: float | None = None,
    force: bool = False,
    record: Mapping[str, Any] | None = None,
) -> tuple[RunDir, dict[str, Any]]:
    """Run ``main(config, run)`` in a run directory and record config, manifest and summary.

    Re-running into a directory that holds the same config resumes it (finished grid
    cells are kept); a directory holding a different config is refused, unless
    ``fresh`` (its stored cells are then deleted first, if it is a run directory).

    Args:
        name: Experiment name.
        main: ``main(config, run) -> summary``.
        config: The effective config (saved as ``config.json``).
        out: Run directory (default :func:`default_run_path` of the config); not empty.
        executor: Executor of the run's grids (default serial).
        cache: Cache of intermediate values (default none).
        progress: Progress bars on/off (default: on a terminal only).
        fresh: Discard stored cells and any previous config in ``out``.
        figure_format: Figure format (``png``, ``pdf``, ``svg``; default png).
        dpi: Resolution of raster figures (default 120).
        force: Write into an existing non-empty folder that is not a run directory
            (:func:`check_destination`); the user's files there are still never touched.
        record: Further entries of ``manifest.json`` (where and how the run ran, e.g.
            :func:`execute_many`'s placement); they override the executor's description.

    Returns:
        The run directory and the summary dict.

    Raises:
        ConfigError: Bad run directory, a run in use, a different config in ``out``, or a
            config that cannot fit this machine (:func:`~goalbayes.workflow.budget.check_budget`,
            checked before anything is written).
    """
    if out is not None and str(out).strip() == "":
        raise ConfigError("the run directory must not be empty (use --out DIR)")
    check_budget(config)
    path = check_destination(
        out if out is not None else default_run_path(name, config), force=force
    )
    legacy = is_legacy_run_directory(path) and not (path / LEDGER).exists()
    run = RunDir(
        path,
        ledger=Ledger(path, legacy=legacy) if path.is_dir() else None,
        executor=executor,
        cache=cache,
        progress=progress,
        figure_format=figure_format,
        dpi=dpi,
    )
    effective = to_jsonable({"experiment": name, **config.to_dict()})
    with RunLock(run.path):
        remove_stale_temporaries(run.path)
        previous = run / "config.json"
        if previous.exists() and not fresh:
            try:
                old = json.loads(previous.read_text(encoding="utf-8"))
            except (OSError, ValueError):
                old = None
            if old != json.loads(json.dumps(effective)):
                diff = _config_diff(old, effective) if isinstance(old, dict) else ["config.json"]
                raise ConfigError(
                    f"run directory {run.path} holds a run with a different config "
                    f"({', '.join(diff)}); use another --out or --fresh"
                )
        if fresh and is_run_directory(run.path):
            _, kept = remove_own_cells(run.path, run.ledger)
            if kept:
                warnings.warn(
                    f"--fresh kept {kept} file(s) in {run / 'cells'} that this run did not "
                    "write (or that changed since)",
                    UserWarning,
                    stacklevel=2,
                )
        run.write_json("config.json", effective)
        method = method_record(config)  # before the run: a failing method() costs nothing
        start, cpu0 = time.perf_counter(), time.process_time()
        workers0 = getattr(executor, "cpu_s", None)
        started = _dt.datetime.now(_dt.UTC).isoformat()
        summary = dict(main(config, run))
        wall, cpu = time.perf_counter() - start, time.process_time() - cpu0
        run.write_json("summary.json", summary)
        extra: dict[str, Any] = {"cells": dict(run.cell_stats), "files": run.ledger.files()}
        # CPU seconds: this process's, and its cells' on the workers of a process pool (on
        # a shared machine the wall time depends on the load, these much less)
        extra["cpu_time_s"] = round(cpu, 3)
        if workers0 is not None:
            extra["worker_cpu_time_s"] = round(executor.cpu_s - workers0, 3)
        extra["loadavg"] = [round(x, 2) for x in os.getloadavg()]
        if method is not None:
            extra["method"] = method
        if isinstance(summary.get("sensor"), dict):  # the sensor a goal run assumed
            extra["sensor"] = summary["sensor"]
        if executor is not None:
            extra.update(executor.describe())
        if record:
            extra.update(record)
        if cache is not None:
            extra["cache"] = cache.stats()
        run.write_json(
            "manifest.json",
            manifest(
                config.seed, experiment=name, started=started, wall_time_s=round(wall, 3), **extra
            ),
        )
    return run, summary


def headline_rows(
    summary: Mapping[str, Any], entry: ModuleType | str = "", *, limit: int = HEADLINE_ROWS
) -> list[tuple[str, str]]:
    """The headline numbers of a run as ``(quantity, value)`` rows: those of
    :func:`goalbayes.workflow.report.summary_rows` (the experiment's ``report_rows``, else the
    first numbers of its summary), at most ``limit``.

    Args:
        summary: What the experiment's ``main`` returned.
        entry: The experiment module (or its name).
        limit: Rows at most.
    """
    from goalbayes.workflow.report import summary_rows

    try:
        rows = summary_rows(entry, summary)
    except (KeyError, TypeError, ValueError):  # a summary its report_rows cannot read
        rows = summary_rows(getattr(entry, "NAME", ""), summary)
    return [(str(q), str(ours)) for q, _paper, ours in rows][:limit]


def print_result(
    run: RunDir,
    summary: Mapping[str, Any],
    entry: ModuleType | str = "",
    *,
    limit: int = HEADLINE_ROWS,
) -> None:
    """Print a run's human-readable tables (``summary_table.txt`` / ``compare.txt`` when
    it wrote them, else the :func:`headline_rows`), then where its files are. The full
    summary stays in ``summary.json``."""
    tables = [run.path / n for n in ("summary_table.txt", "compare.txt")]
    tables = [p for p in tables if p.exists()]
    if tables:
        for p in tables:
            print(p.read_text(encoding="utf-8").rstrip() + "\n")
    else:
        rows = headline_rows(summary, entry, limit=limit)
        if rows:
            width = max(len(q) for q, _ in rows)
            for q, v in rows:
                print(f"{q:<{width}}  {v}")
            print()
    print(f"summary: {run.path / 'summary.json'}")
    print(f"run directory: {run.path}")


def script_main(
    name: str,
    config_cls: type[ExperimentConfig],
    main: Callable[[Any, RunDir], Mapping[str, Any]],
    argv: list[str] | None = None,
) -> int:
    """``python -m goalbayes.experiments.<name> [--smoke] [--seed N] [--config F] [--out D]``.

    Prints the headline table (:func:`print_result`), like ``goalbayes run``.

    Returns:
        The exit code: 0, or 2 after a one-line ``error: ...`` on stderr.
    """
    parser = argparse.ArgumentParser(prog=f"python -m goalbayes.experiments.{name}")
    parser.add_argument("--smoke", action="store_true", help="seconds-long CI variant")
    parser.add_argument("--seed", type=int, default=None, help="override the config seed")
    parser.add_argument("--config", default=None, help="TOML config file")
    parser.add_argument("--out", default=None, help="run directory (default runs/NAME-HASH)")
    args = parser.parse_args(argv)
    try:
        cfg = load_config(config_cls, args.config) if args.config else config_cls()
        if args.smoke:
            cfg = cfg.smoke()
        if args.seed is not None:
            cfg = cfg.replace(seed=args.seed)
        run, summary = execute(name, main, cfg, args.out)
    except ConfigError as exc:
        print(f"error: {' '.join(str(exc).split())}", file=sys.stderr)
        return 2
    print_result(run, summary, sys.modules.get(getattr(main, "__module__", ""), name))
    return 0


# --------------------------------------------------------------------------- many runs
@dataclasses.dataclass(frozen=True)
class RunOptions:
    """The run settings of :func:`execute` shared by every experiment of a batch
    (:func:`execute_many`); picklable, so a worker process rebuilds its own cache."""

    cache_root: str | None = None
    record: Mapping[str, Any] | None = None
    progress: bool | None = None
    fresh: bool = False
    force: bool = False
    figure_format: str | None = None
    dpi: float | None = None

    def cache(self) -> Cache | None:
        """The cache at :attr:`cache_root` (``None``: no cache)."""
        if self.cache_root is None:
            return None
        from goalbayes.workflow.cache import Cache

        return Cache(self.cache_root)


def _import_experiment(name: str) -> ModuleType:
    import importlib

    return importlib.import_module(name)


def _experiment_cell(options: RunOptions, job: tuple[str, ExperimentConfig, str]) -> dict:
    """Executor cell: one whole experiment (``(module, config, out)``) in this process, its
    grids serial (a worker holds one core), no progress bars (workers share the terminal)."""
    module_name, config, out = job
    module = _import_experiment(module_name)
    start = time.perf_counter()
    execute(
        module.NAME,
        module.main,
        config,
        out,
        cache=options.cache(),
        progress=False,
        fresh=options.fresh,
        figure_format=options.figure_format,
        dpi=options.dpi,
        force=options.force,
        record={
            **(options.record or {}),
            "placement": "the whole experiment on one worker process (its grids serial)",
        },
    )
    return {"wall_s": time.perf_counter() - start, "pid": os.getpid()}


def execute_many(
    jobs: Sequence[tuple[ModuleType, ExperimentConfig, str | os.PathLike]],
    options: RunOptions,
    executor: Executor | None = None,
    *,
    in_cells: Collection[str] = (),
    announce: Callable[[str], None] | None = None,
) -> dict[str, float]:
    """Run several experiments, using every worker of a process pool.

    With a :class:`~goalbayes.workflow.executors.ProcessExecutor` the experiments named in
    ``in_cells`` (those whose time is in one large grid, e.g. Fig. 6's replicates) run
    first, one after another in this process, their cells on the pool; then every other
    experiment is one cell of the same pool, as a whole, in the order given (put the
    longest first), so the two cores are busy in both phases. Any other executor (serial,
    Dask) runs them one after another in this process, grids on the executor: the plain
    loop. Each experiment computes from its own config and seeds only, so the numbers do
    not depend on where it ran (workers hold one thread each; torch's float reductions are
    then single-threaded, as in the tests).

    Args:
        jobs: ``(module, config, out)`` per experiment.
        options: The run settings of every experiment.
        executor: The executor (default serial).
        in_cells: Names of the experiments run in this process with cells on the pool.
        announce: Called with ``"== NAME"`` as each experiment starts (in this process) or
            ``"== NAME (worker, S s)"`` as it finishes on a worker.

    Returns:
        ``{name: wall seconds}`` of each experiment.
    """
    from goalbayes.workflow.executors import ProcessExecutor

    say = announce or (lambda line: print(line, file=sys.stderr, flush=True))
    walls: dict[str, float] = {}
    pooled = isinstance(executor, ProcessExecutor) and executor.workers > 1
    here = [j for j in jobs if not pooled or j[0].NAME in set(in_cells)]
    rest = [j for j in jobs if pooled and j[0].NAME not in set(in_cells)]
    if len(rest) == 1:  # one whole experiment: no worker would share it, run it here
        here, rest = here + rest, []
    for module, config, out in here:
        say(f"== {module.NAME}")
        start = time.perf_counter()
        execute(
            module.NAME,
            module.main,
            config,
            out,
            executor=executor,
            cache=options.cache(),
            progress=options.progress,
            fresh=options.fresh,
            figure_format=options.figure_format,
            dpi=options.dpi,
            force=options.force,
            record={
                **(options.record or {}),
                **(
                    {"placement": "this process, its grid cells on the worker pool"}
                    if pooled
                    else {}
                ),
            },
        )
        walls[module.NAME] = time.perf_counter() - start
    if rest:
        cells = [(module.NAME, (module.__name__, config, str(out))) for module, config, out in rest]
        say(f"== {', '.join(k for k, _ in cells)} (on {executor.workers} workers)")
        try:
            for name, res in executor.map_cells(_experiment_cell, options, cells):
                walls[name] = float(res["wall_s"])
                say(f"== {name} done ({res['wall_s']:.1f} s on a worker)")
        except KeyboardInterrupt:
            # A whole experiment can take minutes: stop the workers now rather than after
            # it (the cells each finished are stored, so a rerun resumes from them).
            executor.terminate()
            raise
    return walls
