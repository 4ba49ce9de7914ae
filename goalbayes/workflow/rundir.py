"""Run directories: where an experiment writes its files, resumable grids, manifests and
the run lock (docs/design.md §2).

A run directory holds ``config.json`` (the effective config, ``experiment`` first),
``manifest.json`` (provenance), ``summary.json`` and whatever the experiment writes, each
written atomically, and ``cells/<grid>/<key>.npz``, one file per finished grid cell, so a
killed run started again recomputes only the unfinished cells.

Ownership: every file a run writes is recorded, with its SHA-256, in the run's ledger
``.goalbayes-files`` (one JSON line per write, appended before the file is renamed into
place). A run overwrites only files its ledger lists, resumes only cells whose content
still has the recorded hash (an altered, replaced or wrong-shaped cell is recomputed, with
a warning), and ``--fresh`` removes only the cells it wrote. A folder is a run directory
when it holds a ledger (or, for runs made before ledgers, a complete ``manifest.json``).
"""

from __future__ import annotations

import fcntl
import hashlib
import json
import os
import platform
import re
import subprocess
import sys
import warnings
from collections.abc import Callable, Iterable, Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from goalbayes._files import regular_file_os
from goalbayes._validation import check_choice, check_real
from goalbayes.workflow.config import ConfigError
from goalbayes.workflow.files import (
    FIGURE_FORMATS,
    TEMP_SUFFIX,
    atomic_write_bytes,
    figure_bytes,
    json_text,
    npz_bytes,
    read_npz,
    table_text,
)

if TYPE_CHECKING:
    from goalbayes.workflow.cache import Cache
    from goalbayes.workflow.executors import Executor

__all__ = [
    "LEDGER",
    "Ledger",
    "RunDir",
    "RunLock",
    "is_run_directory",
    "manifest",
    "method_record",
    "remove_stale_temporaries",
]

_KEY_CHARS = set("abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ0123456789_-=.+")
#: The name pattern of :func:`~goalbayes.workflow.files.atomic_write_bytes`'s temporaries
#: (``.<name>.<8 random characters>.goalbayes-tmp``).
_TEMP_NAME = re.compile(r"^\..+\.[A-Za-z0-9_]{8}" + re.escape(TEMP_SUFFIX) + "$")


def _check_key(key: str) -> str:
    if not key or not set(key) <= _KEY_CHARS or key.startswith("."):
        raise ValueError(f"cell key {key!r} must be a non-empty file-name-safe string")
    return key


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


def method_record(config: Any) -> dict[str, Any] | None:
    """The method configuration a run used, for its manifest, or ``None``.

    An experiment config that runs the DoF-dynamics method declares it with a ``method()``
    returning a :class:`~goalbayes.symbols.MethodConfig` (docs/design.md §2); its
    ``to_dict()`` is recorded. Configs without ``method()``, or whose ``method()`` returns
    something else (e.g. a plain dict of a study's own settings), record nothing.
    (Duck-typed, so the workflow layer does not import the method's package.)
    """
    fn = getattr(config, "method", None)
    if not callable(fn):
        return None
    value = fn()
    to_dict = getattr(value, "to_dict", None)
    if type(value).__name__ != "MethodConfig" or not callable(to_dict):
        return None
    return dict(to_dict())


def _json_object(path: Path) -> dict[str, Any] | None:
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    return data if isinstance(data, dict) else None


#: The file of a run directory that lists the files the run wrote (see the module docstring).
LEDGER = ".goalbayes-files"
_LEDGER_HEADER = "goalbayes-run-files/1"
#: Keys a ``manifest.json`` of a run made before ledgers holds (:func:`manifest`).
_MANIFEST_KEYS = frozenset({"experiment", "versions", "seed", "argv", "git_commit"})


def _has_ledger(path: Path) -> bool:
    try:
        with open(path / LEDGER, encoding="utf-8") as fh:
            return fh.readline().strip() == json.dumps(_LEDGER_HEADER)
    except (OSError, ValueError):
        return False


def is_legacy_run_directory(path: str | os.PathLike) -> bool:
    """Whether ``path`` holds a run made before ledgers: a ``manifest.json`` with every key
    :func:`manifest` writes (``{"experiment": "x"}`` alone is not a run)."""
    path = Path(path)
    data = _json_object(path / "manifest.json")
    return (
        data is not None
        and _MANIFEST_KEYS <= set(data)
        and isinstance(data.get("experiment"), str)
        and isinstance(data.get("versions"), dict)
    )


def is_run_directory(path: str | os.PathLike) -> bool:
    """Whether ``path`` holds a run: its ledger (:data:`LEDGER`, written before anything
    else, so also a run killed early), or a complete legacy ``manifest.json``."""
    path = Path(path)
    return _has_ledger(path) or is_legacy_run_directory(path)


def _sha256(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()


class Ledger:
    """The record of the files a run wrote: ``relative path -> SHA-256``.

    One JSON line per event, appended (and flushed) before the file is renamed into place,
    so a killed run leaves at most an entry for a file it did not finish (which then does
    not match its hash and is recomputed or overwritten). A legacy run directory (made
    before ledgers) is adopted: its files are trusted as the run's, as they always were.

    Args:
        root: The run directory.
        legacy: Adopt a run directory made before ledgers.
    """

    def __init__(self, root: Path, *, legacy: bool = False) -> None:
        self.root = Path(root)
        self.path = self.root / LEDGER
        self.legacy = legacy
        self.entries: dict[str, str] = {}
        self._load()
        if legacy and not self.legacy_recorded:
            self._append(["*", "legacy"])
            self.legacy_recorded = True

    def _load(self) -> None:
        self.legacy_recorded = False
        try:
            lines = self.path.read_text(encoding="utf-8").splitlines()
        except FileNotFoundError:
            return
        except (OSError, ValueError) as exc:
            raise ConfigError(f"run ledger {self.path} cannot be read: {exc}") from None
        for line in lines[1:]:
            try:
                op, rel = json.loads(line)
            except (ValueError, TypeError):
                continue  # a line cut by a kill: ignored
            if op == "-":
                self.entries.pop(rel, None)
            elif op == "*":
                self.legacy = self.legacy_recorded = True
            elif isinstance(op, str) and isinstance(rel, str):
                self.entries[rel] = op

    def _append(self, item: list[str]) -> None:
        new = not self.path.exists()
        try:
            with open(self.path, "a", encoding="utf-8") as fh:
                if new:
                    fh.write(json.dumps(_LEDGER_HEADER) + "\n")
                fh.write(json.dumps(item) + "\n")
        except OSError as exc:
            from goalbayes._files import write_reason

            raise type(exc)(exc.errno, write_reason(exc), str(self.path)) from None

    def rel(self, path: Path) -> str:
        """``path`` relative to the run directory (POSIX form)."""
        return Path(os.path.relpath(path, self.root)).as_posix()

    def owns(self, path: Path) -> bool:
        """Whether the run wrote ``path`` (or the directory is a legacy one)."""
        return self.legacy or self.rel(path) in self.entries

    def matches(self, path: Path, data: bytes) -> bool:
        """Whether ``data`` (``path``'s content) is what the run wrote there."""
        if self.legacy and self.rel(path) not in self.entries:
            return True
        return self.entries.get(self.rel(path)) == _sha256(data)

    def record(self, path: Path, data: bytes) -> None:
        """Note that the run writes ``data`` to ``path`` (call before the rename)."""
        digest = _sha256(data)
        rel = self.rel(path)
        self._append([digest, rel])
        self.entries[rel] = digest

    def forget(self, path: Path) -> None:
        """Note that ``path`` was removed."""
        rel = self.rel(path)
        if rel in self.entries:
            self._append(["-", rel])
            self.entries.pop(rel)

    def files(self) -> dict[str, str]:
        """``relative path -> SHA-256`` of every file the run wrote (sorted)."""
        return dict(sorted(self.entries.items()))


def remove_own_cells(root: Path, ledger: Ledger) -> tuple[int, int]:
    """Delete the cell files of ``root/cells`` that the run wrote and that still hold what
    it wrote; everything else there (a user's files, a changed file) is kept.

    Returns:
        ``(removed, kept)`` file counts.
    """
    cells = root / "cells"
    if cells.is_symlink():  # drop the link, never what it points to
        cells.unlink()
        return 0, 0
    removed = kept = 0
    if not cells.is_dir():
        return 0, 0
    for p in sorted(cells.rglob("*")):
        if p.is_dir() and not p.is_symlink():
            continue
        try:
            ours = p.is_file() and not p.is_symlink() and ledger.owns(p)
            if ours and not ledger.legacy:
                ours = ledger.matches(p, p.read_bytes())
        except OSError:
            ours = False
        if ours or (p.is_symlink() and ledger.owns(p)):
            p.unlink()
            ledger.forget(p)
            removed += 1
        else:
            kept += 1
    for d in sorted((d for d in cells.rglob("*") if d.is_dir()), reverse=True):
        try:
            d.rmdir()  # only empty folders
        except OSError:
            pass
    try:
        cells.rmdir()
    except OSError:
        pass
    return removed, kept


#: How deep below a run directory its own folders go (``rows/<row>/cells/<grid>``).
_OWN_DEPTH = 4


def _own_folders(root: Path) -> list[Path]:
    """``root`` and the folders below it (at most :data:`_OWN_DEPTH` deep) that belong to
    this run: symlinks are not followed, and a folder that is a run directory of its own
    (e.g. a run started inside this one) is left to that run."""
    folders, stack = [], [(root, 0)]
    while stack:
        folder, depth = stack.pop()
        folders.append(folder)
        if depth == _OWN_DEPTH:
            continue
        try:
            children = sorted(p for p in folder.iterdir() if p.is_dir() and not p.is_symlink())
        except OSError:
            continue
        stack += [(c, depth + 1) for c in children if not is_run_directory(c)]
    return folders


def remove_stale_temporaries(root: str | os.PathLike) -> int:
    """Delete the temporaries a killed run left behind, and nothing else.

    Only inside a run directory (:func:`is_run_directory`), only files named the way
    :func:`~goalbayes.workflow.files.atomic_write_bytes` names them
    (``.<name>.<8 characters>.goalbayes-tmp``), in the run's own folders (sub-runs such as
    ``rows/<row>/cells/`` included; nested run directories and symlinks excluded). Anything
    else, hidden or not, is left alone.

    Returns:
        The number of files deleted.
    """
    root = Path(root)
    if not is_run_directory(root):
        return 0
    n = 0
    for folder in _own_folders(root):
        for p in folder.glob(f".*{TEMP_SUFFIX}"):
            if not _TEMP_NAME.match(p.name) or p.is_symlink() or not p.is_file():
                continue
            try:
                p.unlink()
                n += 1
            except OSError:
                pass
    return n


class RunLock:
    """An exclusive ``flock`` on ``<run>/.lock``, released by the kernel if the holder dies.

    The lock file is kept after release: unlinking it while locked would let a second
    process lock a new file of the same name while a third still holds the old one.
    """

    def __init__(self, path: str | os.PathLike) -> None:
        self.path = Path(path) / ".lock"
        self.fh = None

    def __enter__(self) -> RunLock:
        self.fh = open(self.path, "a")  # noqa: SIM115 - held for the run's lifetime
        try:
            fcntl.flock(self.fh.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError as exc:
            self.fh.close()
            self.fh = None
            raise ConfigError(
                f"run directory {self.path.parent} is in use by another process"
            ) from exc
        return self

    def __exit__(self, *exc: object) -> None:
        if self.fh is not None:
            fcntl.flock(self.fh.fileno(), fcntl.LOCK_UN)
            self.fh.close()
            self.fh = None


# --------------------------------------------------------------------------- run dirs
class RunDir:
    """A run directory; every file written through it is written atomically.

    Args:
        path: The directory (created).
        executor: Where :meth:`grid` runs cells (default: serial, in this process).
        cache: Content-addressed cache of expensive intermediate values, or None.
        progress: Draw progress bars (default: only when stderr is a terminal).
        figure_format: Format of the figures :meth:`save_figure` writes (``png``, ``pdf``
            or ``svg``); default: the name's suffix.
        dpi: Resolution of raster figures (default 120).

    Attributes:
        cell_stats: ``{"computed": n, "resumed": n}`` cells of :meth:`grid` in this process.
    """

    def __init__(
        self,
        path: str | os.PathLike,
        *,
        executor: Executor | None = None,
        cache: Cache | None = None,
        progress: bool | None = None,
        figure_format: str | None = None,
        dpi: float | None = None,
        ledger: Ledger | None = None,
    ) -> None:
        if str(path) == "":
            raise ConfigError("the run directory must not be empty (use --out DIR)")
        try:
            if figure_format is not None:
                check_choice("figure format", figure_format, FIGURE_FORMATS)
            if dpi is not None:
                dpi = check_real("dpi", dpi, min=1, max=2400)
        except ValueError as exc:
            raise ConfigError(str(exc)) from None
        self.path = Path(path)
        try:
            self.path.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise ConfigError(
                f"cannot create run directory {self.path}: {exc.strerror or exc}"
            ) from exc
        if not os.access(self.path, os.W_OK):
            raise ConfigError(f"run directory {self.path} is not writable")
        self._executor = executor
        self.ledger = ledger if ledger is not None else Ledger(self.path)
        self.cache = cache
        self.progress = progress
        self.figure_format = figure_format
        self.dpi = dpi
        self.cell_stats = {"computed": 0, "resumed": 0}

    @property
    def executor(self) -> Executor:
        """The executor of :meth:`grid` (serial unless one was given)."""
        if self._executor is None:
            from goalbayes.workflow.executors import SerialExecutor

            self._executor = SerialExecutor()
        return self._executor

    def __truediv__(self, name: str) -> Path:
        return self.path / name

    def subdir(self, name: str) -> RunDir:
        """A run directory below this one sharing its executor, cache, progress and figure
        settings (and cell counters)."""
        sub = RunDir(
            self.path / name,
            executor=self._executor,
            cache=self.cache,
            progress=self.progress,
            figure_format=self.figure_format,
            dpi=self.dpi,
            ledger=self.ledger,
        )
        sub.cell_stats = self.cell_stats
        return sub

    def write_bytes(self, name: str, data: bytes, *, fsync: bool = True) -> Path:
        """Atomic file ``name`` of ``data``, recorded in the run's ledger.

        Raises:
            ConfigError: ``name`` exists and the run did not write it (a user's file is
                never overwritten).
            OSError: The file cannot be written (a full disk, no permission): one line,
                and no partial file is left.
        """
        path = self.path / name
        if (path.exists() or path.is_symlink()) and not self.ledger.owns(path):
            raise ConfigError(
                f"{path} exists and was not written by this run; it is left as it is (move "
                "it away or use another --out)"
            )
        self.ledger.record(path, data)
        return atomic_write_bytes(path, data, fsync=fsync)

    def write_json(self, name: str, obj: Any) -> Path:
        """Atomic JSON file ``name`` (see :func:`~goalbayes.workflow.files.to_jsonable`)."""
        return self.write_bytes(name, json_text(obj).encode("utf-8"))

    def write_text(self, name: str, text: str) -> Path:
        """Atomic UTF-8 text file ``name``."""
        return self.write_bytes(name, text.encode("utf-8"))

    def write_npz(self, name: str, **arrays: Any) -> Path:
        """Atomic ``np.savez``."""
        return self.write_bytes(name, npz_bytes(arrays))

    def write_table(self, name: str, header: Sequence[str] | None, rows: Sequence[Any]) -> Path:
        """Atomic CSV or Markdown table (by the suffix; see
        :func:`~goalbayes.workflow.files.write_table`)."""
        return self.write_bytes(name, table_text(name, header, rows).encode("utf-8"))

    def save_figure(self, name: str, fig: Any) -> Path:
        """Save and close ``fig`` as ``name`` in the run's figure format and resolution
        (the suffix of ``name`` is replaced when a format was chosen)."""
        name, data = figure_bytes(fig, name, format=self.figure_format, dpi=self.dpi)
        return self.write_bytes(name, data)

    def write_netcdf(self, name: str, idata: Any) -> Path:
        """An arviz ``InferenceData`` as NetCDF ``name``, built in memory first so a full
        disk is one ``OSError`` line (HDF5 writing to a full disk crashed the process)."""
        from goalbayes.workflow.files import netcdf_bytes

        return self.write_bytes(name, netcdf_bytes(idata))

    def record_cache_hits(self, namespace: str, hits: Iterable[bool]) -> None:
        """Count cache lookups made elsewhere (in grid cells, on workers) into the run's
        cache counters; no-op without a cache."""
        if self.cache is not None:
            self.cache.record_many(namespace, hits)

    def grid(
        self,
        fn: Callable[[Any, Any], Mapping[str, Any]],
        shared: Any,
        cells: Sequence[tuple[str, Any]],
        *,
        name: str = "grid",
    ) -> dict[str, dict[str, np.ndarray]]:
        """Run the cells of a grid, each stored as ``cells/<name>/<key>.npz``, resumably.

        A cell whose file exists and reads back is loaded instead of computed (a truncated
        or garbage file is recomputed), so a killed run started again recomputes only the
        unfinished cells. Each result is written atomically as soon as it arrives, whatever
        the order in which the executor finishes cells.

        Args:
            fn: Module-level (picklable) ``fn(shared, args) -> {name: array-like}``.
            shared: Read-only object every cell needs, sent to each worker once.
            cells: ``(key, args)`` pairs; keys are unique file-name-safe strings.
            name: Sub-folder of ``cells/`` (one per grid of the run).

        Returns:
            ``{key: {name: ndarray}}`` in the order of ``cells``.
        """
        from goalbayes.workflow.executors import progress_bar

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
                    regular_file_os(p)
                    if not self.ledger.matches(p, p.read_bytes()):
                        warnings.warn(
                            f"cell {p} is not what this run wrote there (its content "
                            "changed); recomputed",
                            UserWarning,
                            stacklevel=2,
                        )
                        raise ValueError("changed")
                    results[key] = read_npz(p)
                    continue
                except (OSError, ValueError):  # unreadable or changed: recompute
                    pass
            todo.append((key, args))
        self.cell_stats["resumed"] += len(cells) - len(todo)
        with progress_bar(
            len(cells), name, enabled=self.progress, initial=len(cells) - len(todo)
        ) as bar:
            for key, res in self.executor.map_cells(fn, shared, todo):
                arrays = {k: np.asarray(v) for k, v in res.items()}
                self.write_bytes(f"cells/{name}/{key}.npz", npz_bytes(arrays))
                results[key] = arrays
                self.cell_stats["computed"] += 1
                bar.update()
        return {k: results[k] for k in keys}

    def __repr__(self) -> str:
        return f"RunDir({str(self.path)!r})"
