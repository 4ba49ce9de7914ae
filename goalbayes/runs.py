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
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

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
    "script_main",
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
class RunDir:
    """A run directory; every file written through it is written atomically."""

    def __init__(self, path: str | os.PathLike) -> None:
        self.path = Path(path)
        try:
            self.path.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise ConfigError(f"cannot create run directory {self.path}: {exc.strerror}") from exc
        if not os.access(self.path, os.W_OK):
            raise ConfigError(f"run directory {self.path} is not writable")

    def __truediv__(self, name: str) -> Path:
        return self.path / name

    def write_json(self, name: str, obj: Any) -> Path:
        return atomic_write_json(self.path / name, obj)

    def write_text(self, name: str, text: str) -> Path:
        return atomic_write_text(self.path / name, text)

    def save_figure(self, name: str, fig: Any) -> Path:
        return save_figure(fig, self.path / name)

    def __repr__(self) -> str:
        return f"RunDir({str(self.path)!r})"


def default_run_path(name: str, root: str | os.PathLike = "runs") -> Path:
    stamp = _dt.datetime.now().strftime("%Y%m%d-%H%M%S")
    return Path(root) / f"{name}-{stamp}"


def execute(
    name: str,
    main: Callable[[Any, RunDir], Mapping[str, Any]],
    config: ExperimentConfig,
    out: str | os.PathLike | None = None,
) -> tuple[RunDir, dict[str, Any]]:
    """Run ``main(config, run)`` in a run directory and record config, manifest and summary.

    Returns:
        The run directory and the summary dict.
    """
    run = RunDir(out if out is not None else default_run_path(name))
    run.write_json("config.json", {"experiment": name, **config.to_dict()})
    start = time.perf_counter()
    started = _dt.datetime.now(_dt.UTC).isoformat()
    summary = dict(main(config, run))
    wall = time.perf_counter() - start
    run.write_json("summary.json", summary)
    run.write_json(
        "manifest.json",
        manifest(config.seed, experiment=name, started=started, wall_time_s=round(wall, 3)),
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
    parser.add_argument("--out", default=None, help="run directory (default runs/NAME-TIME)")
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
