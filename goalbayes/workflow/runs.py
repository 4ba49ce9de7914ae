"""Reproducible experiment runs: configs, seeds, run directories, manifests, atomic files.

An experiment is a module with a frozen config dataclass (a subclass of
:class:`ExperimentConfig`) and a function ``main(config, run: RunDir) -> dict`` that writes
its figures and tables into ``run`` and returns the headline numbers. :func:`execute`
wraps it: it makes the run directory, writes ``config.json`` (the effective config),
``manifest.json`` (versions, git commit, seed, wall time) and ``summary.json`` (what
``main`` returned), each atomically (temporary file + rename, so a killed run never
leaves a half-written file behind).

Randomness: every draw in an experiment comes from generators derived from the config's
``seed`` through :func:`child_seed` / :func:`numpy_rng` (``numpy.random.SeedSequence``
spawn keys), never from global state.
"""

from __future__ import annotations

import argparse
import dataclasses
import datetime as _dt
import fcntl
import hashlib
import io
import json
import math
import os
import platform
import subprocess
import sys
import tempfile
import time
import tomllib
import types
import typing
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from goalbayes.workflow.cache import Cache
    from goalbayes.workflow.executors import Executor

import numpy as np

__all__ = [
    "ConfigError",
    "ExperimentConfig",
    "RunDir",
    "atomic_write_bytes",
    "atomic_write_json",
    "atomic_write_text",
    "child_seed",
    "config_from_mapping",
    "execute",
    "load_config",
    "manifest",
    "numpy_rng",
    "regular_grid",
    "script_main",
    "toml_from_config",
]


class ConfigError(ValueError):
    """An invalid experiment configuration; the message names the key."""


# --------------------------------------------------------------------------- seeds
def child_seed(seed: int, *keys: int | str) -> int:
    """A 63-bit seed derived from ``seed`` and a path of keys (ints or strings).

    ``child_seed(s, "demo", 3)`` is stable across runs, Python versions and machines
    (strings are hashed with a fixed byte encoding, not Python's salted ``hash``).
    """
    words = [int(seed)]
    for k in keys:
        if isinstance(k, str):
            words.extend(k.encode("utf-8"))
            words.append(0x1F)
        else:
            words.append(int(k))
    state = np.random.SeedSequence(words).generate_state(2, np.uint32)
    return (int(state[0]) << 31 | int(state[1]) >> 1) & ((1 << 63) - 1)


def numpy_rng(seed: int, *keys: int | str) -> np.random.Generator:
    """A numpy Generator seeded by :func:`child_seed`."""
    return np.random.default_rng(child_seed(seed, *keys))


def regular_grid(step: float, maximum: float) -> np.ndarray:
    """The grid ``0, step, 2 step, ...`` up to ``maximum`` (inclusive, to rounding).

    Values are rounded to 10 decimals so that grids built from the same settings compare
    equal (the paper's goal grid is ``regular_grid(0.05, 0.9)``: 19 points).
    """
    if not (step > 0 and maximum >= 0 and math.isfinite(step) and math.isfinite(maximum)):
        raise ValueError(f"need step > 0 and maximum >= 0, got step={step}, maximum={maximum}")
    n = int(math.floor(maximum / step + 1e-9)) + 1
    return np.round(np.arange(n) * step, 10)


# --------------------------------------------------------------------------- atomic files
def atomic_write_bytes(path: str | os.PathLike, data: bytes) -> Path:
    """Write ``data`` to ``path`` through a temporary file in the same folder and a rename."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return path


def atomic_write_text(path: str | os.PathLike, text: str) -> Path:
    """Atomic UTF-8 text write."""
    return atomic_write_bytes(path, text.encode("utf-8"))


def _jsonable(obj: Any) -> Any:
    if dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        return {f.name: _jsonable(getattr(obj, f.name)) for f in dataclasses.fields(obj)}
    if isinstance(obj, Mapping):
        return {str(k): _jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return _jsonable(obj.tolist())
    if isinstance(obj, (np.integer,)):
        return int(obj)
    if isinstance(obj, (np.floating, float)):
        v = float(obj)
        return v if math.isfinite(v) else str(v)
    if isinstance(obj, Path):
        return str(obj)
    if hasattr(obj, "tolist"):  # torch tensors
        return _jsonable(obj.tolist())
    return obj


def atomic_write_json(path: str | os.PathLike, obj: Any) -> Path:
    """Atomic JSON write (numpy/torch values converted; non-finite floats as strings)."""
    return atomic_write_text(path, json.dumps(_jsonable(obj), indent=2, sort_keys=True) + "\n")


def save_figure(fig: Any, path: str | os.PathLike, **kwargs: Any) -> Path:
    """Save a matplotlib figure atomically (format from the suffix) and close it."""
    import io

    import matplotlib.pyplot as plt

    path = Path(path)
    buf = io.BytesIO()
    fig.savefig(
        buf,
        format=path.suffix.lstrip(".") or "png",
        dpi=kwargs.pop("dpi", 120),
        bbox_inches="tight",
        **kwargs,
    )
    plt.close(fig)
    return atomic_write_bytes(path, buf.getvalue())


# --------------------------------------------------------------------------- configs
@dataclasses.dataclass(frozen=True)
class ExperimentConfig:
    """Base of every experiment config: frozen, validated on construction.

    Subclasses add fields with defaults and may override :meth:`validate` (call
    ``super().validate()``) and :meth:`smoke` (the seconds-long variant CI runs).
    """

    seed: int = 0

    def __post_init__(self) -> None:
        _check_types(self)
        self.validate()

    def validate(self) -> None:
        """Range checks; raise :class:`ConfigError` naming the key."""
        if self.seed < 0:
            raise ConfigError(f"seed must be >= 0, got {self.seed}")

    def smoke(self) -> ExperimentConfig:
        """The smoke variant of this config (default: unchanged)."""
        return self

    def replace(self, **changes: Any) -> ExperimentConfig:
        return dataclasses.replace(self, **changes)

    def to_dict(self) -> dict[str, Any]:
        return _jsonable(self)


def _type_ok(value: Any, tp: Any) -> tuple[bool, Any]:
    """Check (and mildly coerce: int -> float, list -> tuple) a value against a type hint."""
    origin = typing.get_origin(tp)
    if tp is Any:
        return True, value
    if origin in (typing.Union, types.UnionType):
        for arg in typing.get_args(tp):
            ok, v = _type_ok(value, arg)
            if ok:
                return True, v
        return False, value
    if tp is type(None):
        return value is None, value
    if tp is bool:
        return isinstance(value, bool), value
    if tp is int:
        return isinstance(value, int) and not isinstance(value, bool), value
    if tp is float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            return False, value
        return True, float(value)
    if tp is str:
        return isinstance(value, str), value
    if origin is tuple:
        if not isinstance(value, (list, tuple)):
            return False, value
        args = typing.get_args(tp)
        if len(args) == 2 and args[1] is Ellipsis:
            out = []
            for v in value:
                ok, vv = _type_ok(v, args[0])
                if not ok:
                    return False, value
                out.append(vv)
            return True, tuple(out)
        if len(args) != len(value):
            return False, value
        out = []
        for v, a in zip(value, args, strict=True):
            ok, vv = _type_ok(v, a)
            if not ok:
                return False, value
            out.append(vv)
        return True, tuple(out)
    if isinstance(tp, type):
        return isinstance(value, tp), value
    return True, value


def _check_types(cfg: Any) -> None:
    hints = typing.get_type_hints(type(cfg))
    for f in dataclasses.fields(cfg):
        value = getattr(cfg, f.name)
        ok, coerced = _type_ok(value, hints.get(f.name, Any))
        if not ok:
            raise ConfigError(
                f"{f.name} must be of type {_type_name(hints.get(f.name))}, got {value!r}"
            )
        if coerced is not value:
            object.__setattr__(cfg, f.name, coerced)


def _type_name(tp: Any) -> str:
    return getattr(tp, "__name__", None) or str(tp).replace("typing.", "")


def config_from_mapping(cls: type[ExperimentConfig], data: Mapping[str, Any]) -> ExperimentConfig:
    """Build ``cls`` from a mapping; unknown keys, wrong types and bad values raise
    :class:`ConfigError` naming the key."""
    names = {f.name for f in dataclasses.fields(cls)}
    unknown = sorted(set(data) - names)
    if unknown:
        raise ConfigError(
            f"unknown config key(s) {', '.join(unknown)} for {cls.__name__}; "
            f"known keys: {', '.join(sorted(names))}"
        )
    try:
        return cls(**dict(data))
    except ConfigError:
        raise
    except (TypeError, ValueError) as exc:
        raise ConfigError(str(exc)) from exc


def load_config(cls: type[ExperimentConfig], path: str | os.PathLike) -> ExperimentConfig:
    """Read a TOML config file into ``cls`` (see :func:`config_from_mapping`)."""
    path = Path(path)
    try:
        data = tomllib.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError as exc:
        raise ConfigError(f"config file {path} does not exist") from exc
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"config file {path} is not valid TOML: {exc}") from exc
    return config_from_mapping(cls, data)


def _toml_value(value: Any) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        if not math.isfinite(value):
            return {"inf": "inf", "-inf": "-inf"}.get(repr(value), "nan")
        return repr(value)
    if isinstance(value, str):
        return json.dumps(value)
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(_toml_value(v) for v in value) + "]"
    raise ConfigError(f"cannot write {value!r} as TOML")


def toml_from_config(config: ExperimentConfig, header: str = "") -> str:
    """The TOML text of a config, one ``key = value`` line per field (round-trips through
    :func:`load_config`). ``None`` fields are written as comments."""
    lines = [f"# {line}".rstrip() for line in header.splitlines()] if header else []
    for f in dataclasses.fields(config):
        value = getattr(config, f.name)
        if value is None:
            lines.append(f"# {f.name} = (unset)")
        else:
            lines.append(f"{f.name} = {_toml_value(value)}")
    return "\n".join(lines) + "\n"


def config_digest(config: ExperimentConfig | Mapping[str, Any], length: int = 10) -> str:
    """Short stable hash of a config's fields (the default run directory's suffix)."""
    data = config.to_dict() if isinstance(config, ExperimentConfig) else dict(config)
    text = json.dumps(_jsonable(data), sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(text.encode("utf-8")).hexdigest()[:length]


# --------------------------------------------------------------------------- manifests
def _git_commit() -> str | None:
    here = Path(__file__).resolve().parent
    try:
        out = subprocess.run(
            ["git", "rev-parse", "HEAD"], cwd=here, capture_output=True, text=True, timeout=5
        )
    except (OSError, subprocess.SubprocessError):
        return None
    return out.stdout.strip() or None if out.returncode == 0 else None


def manifest(seed: int, **extra: Any) -> dict[str, Any]:
    """Provenance of a run: package versions, git commit, platform, seed, command line."""
    from importlib import metadata

    versions = {}
    for pkg in (
        "goalbayes",
        "torch",
        "pyro-ppl",
        "numpy",
        "scipy",
        "scikit-learn",
        "arviz",
        "matplotlib",
    ):
        try:
            versions[pkg] = metadata.version(pkg)
        except metadata.PackageNotFoundError:
            versions[pkg] = None
    return {
        "versions": versions,
        "python": sys.version.split()[0],
        "platform": platform.platform(),
        "git_commit": _git_commit(),
        "seed": int(seed),
        "argv": list(sys.argv),
        **extra,
    }


# --------------------------------------------------------------------------- run dirs
def _npz_bytes(arrays: Mapping[str, Any]) -> bytes:
    buf = io.BytesIO()
    np.savez(buf, **{k: np.asarray(v) for k, v in arrays.items()})
    return buf.getvalue()


def _load_npz(path: Path) -> dict[str, np.ndarray]:
    with np.load(path, allow_pickle=False) as data:
        return {k: data[k] for k in data.files}


_KEY_CHARS = set("abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ0123456789_-=.+")


def _check_key(key: str) -> str:
    if not key or not set(key) <= _KEY_CHARS or key.startswith("."):
        raise ValueError(f"cell key {key!r} must be a non-empty file-name-safe string")
    return key


class RunDir:
    """A run directory; every file written through it is written atomically.

    Args:
        path: The directory (created).
        executor: Where :meth:`grid` runs cells (default: serial, in this process).
        cache: Content-addressed cache of expensive intermediate values, or None.
        progress: Draw progress bars (default: only when stderr is a terminal).
    """

    def __init__(
        self,
        path: str | os.PathLike,
        *,
        executor: Executor | None = None,
        cache: Cache | None = None,
        progress: bool | None = None,
    ) -> None:
        self.path = Path(path)
        try:
            self.path.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise ConfigError(f"cannot create run directory {self.path}: {exc.strerror}") from exc
        if not os.access(self.path, os.W_OK):
            raise ConfigError(f"run directory {self.path} is not writable")
        self._executor = executor
        self.cache = cache
        self.progress = progress
        #: Cells computed / resumed by :meth:`grid` in this process.
        self.cell_stats = {"computed": 0, "resumed": 0}

    @property
    def executor(self) -> Executor:
        if self._executor is None:
            from goalbayes.workflow.executors import SerialExecutor

            self._executor = SerialExecutor()
        return self._executor

    def __truediv__(self, name: str) -> Path:
        return self.path / name

    def subdir(self, name: str) -> RunDir:
        """A run directory below this one sharing its executor, cache and progress."""
        sub = RunDir(
            self.path / name, executor=self._executor, cache=self.cache, progress=self.progress
        )
        sub.cell_stats = self.cell_stats
        return sub

    def write_json(self, name: str, obj: Any) -> Path:
        return atomic_write_json(self.path / name, obj)

    def write_text(self, name: str, text: str) -> Path:
        return atomic_write_text(self.path / name, text)

    def write_npz(self, name: str, **arrays: Any) -> Path:
        """Atomic ``np.savez``."""
        return atomic_write_bytes(self.path / name, _npz_bytes(arrays))

    def save_figure(self, name: str, fig: Any) -> Path:
        return save_figure(fig, self.path / name)

    def grid(
        self,
        fn: Callable[[Any, Any], Mapping[str, Any]],
        shared: Any,
        cells: Sequence[tuple[str, Any]],
        *,
        name: str = "grid",
    ) -> dict[str, dict[str, np.ndarray]]:
        """Run the cells of a grid, each stored as ``cells/<name>/<key>.npz``, resumably.

        A cell whose file exists is loaded instead of computed, so a killed run started
        again recomputes only the unfinished cells. Each result is written atomically as
        soon as it arrives, whatever the order in which the executor finishes cells.

        Args:
            fn: Module-level (picklable) ``fn(shared, args) -> {name: array-like}``.
            shared: Read-only object every cell needs, sent to each worker once.
            cells: ``(key, args)`` pairs; keys are unique file-name-safe strings.
            name: Sub-folder of ``cells/`` (one per grid of the run).

        Returns:
            ``{key: {name: ndarray}}`` in the order of ``cells``.
        """
        from goalbayes.workflow.executors import Progress

        keys = [_check_key(k) for k, _ in cells]
        if len(set(keys)) != len(keys):
            raise ValueError(f"grid {name!r} has duplicate cell keys")
        folder = self.path / "cells" / _check_key(name)
        results: dict[str, dict[str, np.ndarray]] = {}
        todo = []
        for key, args in cells:
            p = folder / f"{key}.npz"
            if p.exists():
                try:
                    results[key] = _load_npz(p)
                    continue
                except (OSError, ValueError, EOFError):  # unreadable: recompute
                    pass
            todo.append((key, args))
        self.cell_stats["resumed"] += len(cells) - len(todo)
        bar = Progress(len(cells), name, enabled=self.progress, initial=len(cells) - len(todo))
        try:
            for key, res in self.executor.map_cells(fn, shared, todo):
                arrays = {k: np.asarray(v) for k, v in res.items()}
                atomic_write_bytes(folder / f"{key}.npz", _npz_bytes(arrays))
                results[key] = arrays
                self.cell_stats["computed"] += 1
                bar.update()
        finally:
            bar.close()
        return {k: results[k] for k in keys}

    def __repr__(self) -> str:
        return f"RunDir({str(self.path)!r})"


def default_run_path(
    name: str, config: ExperimentConfig | None = None, root: str | os.PathLike = "runs"
) -> Path:
    """``runs/NAME-<config hash>``: the same command resumes the same directory.

    Without a config, a timestamped ``runs/NAME-YYYYmmdd-HHMMSS``.
    """
    if config is not None:
        return Path(root) / f"{name}-{config_digest(config)}"
    stamp = _dt.datetime.now().strftime("%Y%m%d-%H%M%S")
    return Path(root) / f"{name}-{stamp}"


def _remove_stale_temporaries(root: Path) -> int:
    n = 0
    for p in root.rglob(".*.tmp"):
        try:
            p.unlink()
            n += 1
        except OSError:
            pass
    return n


class _RunLock:
    """An exclusive ``flock`` on ``<run>/.lock`` (released by the kernel if killed)."""

    def __init__(self, path: Path) -> None:
        self.path = path / ".lock"
        self.fh = None

    def __enter__(self) -> _RunLock:
        self.fh = open(self.path, "a")  # noqa: SIM115 - held for the run's lifetime
        try:
            fcntl.flock(self.fh.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError as exc:
            self.fh.close()
            raise ConfigError(
                f"run directory {self.path.parent} is in use by another process"
            ) from exc
        return self

    def __exit__(self, *exc: object) -> None:
        if self.fh is not None:
            self.path.unlink(missing_ok=True)
            fcntl.flock(self.fh.fileno(), fcntl.LOCK_UN)
            self.fh.close()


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
) -> tuple[RunDir, dict[str, Any]]:
    """Run ``main(config, run)`` in a run directory and record config, manifest and summary.

    Re-running into a directory that holds the same config resumes it (finished grid
    cells are kept); a directory holding a different config is refused, unless
    ``fresh`` (its stored cells are then deleted first).

    Args:
        name: Experiment name.
        main: ``main(config, run) -> summary``.
        config: The effective config (saved as ``config.json``).
        out: Run directory (default :func:`default_run_path` of the config).
        executor: Executor of the run's grids (default serial).
        cache: Cache of intermediate values (default none).
        progress: Progress bars on/off (default: on a terminal only).
        fresh: Discard stored cells and any previous config in ``out``.

    Returns:
        The run directory and the summary dict.
    """
    run = RunDir(
        out if out is not None else default_run_path(name, config),
        executor=executor,
        cache=cache,
        progress=progress,
    )
    effective = {"experiment": name, **config.to_dict()}
    with _RunLock(run.path):
        _remove_stale_temporaries(run.path)
        previous = run / "config.json"
        if previous.exists() and not fresh:
            try:
                old = json.loads(previous.read_text(encoding="utf-8"))
            except (OSError, ValueError):
                old = None
            if old != json.loads(json.dumps(_jsonable(effective))):
                diff = _config_diff(old or {}, _jsonable(effective)) if old else ["config.json"]
                raise ConfigError(
                    f"run directory {run.path} holds a run with a different config "
                    f"({', '.join(diff)}); use another --out or --fresh"
                )
        if fresh:
            import shutil

            shutil.rmtree(run / "cells", ignore_errors=True)
        run.write_json("config.json", effective)
        start = time.perf_counter()
        started = _dt.datetime.now(_dt.UTC).isoformat()
        summary = dict(main(config, run))
        wall = time.perf_counter() - start
        run.write_json("summary.json", summary)
        extra: dict[str, Any] = {"cells": dict(run.cell_stats)}
        if executor is not None:
            extra.update(executor.describe())
        if cache is not None:
            extra["cache"] = cache.stats()
        run.write_json(
            "manifest.json",
            manifest(
                config.seed, experiment=name, started=started, wall_time_s=round(wall, 3), **extra
            ),
        )
    return run, summary


def script_main(
    name: str,
    config_cls: type[ExperimentConfig],
    main: Callable[[Any, RunDir], Mapping[str, Any]],
    argv: list[str] | None = None,
) -> int:
    """``python -m goalbayes.experiments.<name> [--smoke] [--seed N] [--config F] [--out D]``."""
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
        print(f"error: {exc}", file=sys.stderr)
        return 2
    print(json.dumps(_jsonable(summary), indent=2, sort_keys=True))
    print(f"run directory: {run.path}")
    return 0
