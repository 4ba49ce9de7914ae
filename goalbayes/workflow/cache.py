"""A content-addressed on-disk cache keyed by a hash of the settings that produced a value
(docs/design.md §2).

``Cache(root).get_or_compute("likelihood", fields, compute)`` returns the value stored
under ``root/likelihood/<hash(fields)>.npz`` or computes, stores (atomically) and returns
it. ``fields`` must hold *every* setting that determines the value (plus a
:func:`source_digest` of the code that computes it), so a changed parameter or an edited
engine misses the cache.

Values are stored without pickle (:mod:`goalbayes.workflow.codec`: a JSON tree and raw
arrays in one ``.npz`` read with ``allow_pickle=False``), so a file planted in the cache
cannot run code. Each entry carries a SHA-256 of its arrays and value tree, checked on
every read, so altered numbers are never used. An entry that does not parse, does not
decode, was stored for other fields, fails its hash, is not a regular file (a FIFO is never
opened) or declares arrays larger than it holds is a miss (and is overwritten); a damaged
one is reported by a warning. Concurrent writers of one key are safe (temporary file +
rename).
"""

from __future__ import annotations

import hashlib
import json
import os
import types
import warnings
from collections.abc import Callable, Iterable, Mapping
from pathlib import Path
from typing import Any, TypeVar

import numpy as np

from goalbayes.workflow.codec import CodecError, decode, encode
from goalbayes.workflow.config import config_hash
from goalbayes.workflow.files import (
    atomic_write_bytes,
    npz_bytes,
    read_npz,
    to_jsonable,
)

__all__ = ["FORMAT", "Cache", "cached", "config_hash", "source_digest"]

T = TypeVar("T")

#: Format tag of a cache entry (a change of the storage layout misses old entries).
FORMAT = "goalbayes-cache/3"
_META = "__meta__"

_SOURCE_DIGESTS: dict[str, str] = {}


def _file_digest(path: Path) -> str:
    key = str(path)
    if key not in _SOURCE_DIGESTS:
        try:
            _SOURCE_DIGESTS[key] = hashlib.sha256(path.read_bytes()).hexdigest()
        except OSError:
            _SOURCE_DIGESTS[key] = path.name
    return _SOURCE_DIGESTS[key]


def _source_files(mod: types.ModuleType) -> list[Path]:
    """The ``.py`` files of a module, or every ``.py`` file below a package (sorted)."""
    locations = getattr(mod, "__path__", None)
    if locations is not None:  # a package: all of its source files
        files: set[Path] = set()
        for loc in locations:
            files.update(p for p in Path(loc).rglob("*.py") if "__pycache__" not in p.parts)
        return sorted(files)
    path = getattr(mod, "__file__", None)
    return [Path(path)] if path else []


def source_digest(*modules: types.ModuleType) -> str:
    """A digest of the source of ``modules``: put it in a key's fields so that an edit of
    the code that computes a value misses the cache.

    Args:
        *modules: Modules (their file) or packages (every ``.py`` file below them, in
            sorted order, each with its path relative to the package).

    Returns:
        16 hex digits.
    """
    h = hashlib.sha256()
    for mod in modules:
        files = _source_files(mod)
        if not files:
            h.update(mod.__name__.encode())
            continue
        is_package = hasattr(mod, "__path__")
        for path in files:
            if is_package:
                h.update(f"{mod.__name__}/{path.name}".encode())
            h.update(_file_digest(path).encode())
    return h.hexdigest()[:16]


def _content_digest(tree: Any, arrays: Mapping[str, np.ndarray]) -> str:
    """SHA-256 of a stored value: its JSON tree and every array's name, dtype, shape, bytes."""
    h = hashlib.sha256(json.dumps(tree, sort_keys=True).encode("utf-8"))
    for name in sorted(arrays):
        arr = np.ascontiguousarray(arrays[name])
        h.update(f"|{name}|{arr.dtype.str}|{arr.shape}|".encode())
        h.update(arr.tobytes())
    return h.hexdigest()


def _damaged(path: Path, reason: str) -> tuple[bool, Any]:
    warnings.warn(
        f"cache entry {path} {reason}; recomputed (it will be overwritten)",
        UserWarning,
        stacklevel=4,
    )
    return False, None


class Cache:
    """A directory of stored values, one sub-folder per namespace.

    A :class:`Cache` is small and picklable (its root and counters), so grid cells can carry
    it to workers, look values up with :meth:`lookup`, and report back whether they hit;
    the main process then counts those with :meth:`record` (or
    :meth:`goalbayes.workflow.rundir.RunDir.record_cache_hits`).

    Args:
        root: The cache directory (created on first write).

    Attributes:
        hits, misses: Counters of this process's lookups (per namespace).
    """

    def __init__(self, root: str | os.PathLike) -> None:
        self.root = Path(root)
        self.hits: dict[str, int] = {}
        self.misses: dict[str, int] = {}

    def path(self, namespace: str, fields: Mapping[str, Any]) -> Path:
        """The entry file of ``fields`` in ``namespace``."""
        return self.root / namespace / f"{config_hash(fields)}.npz"

    def get(
        self,
        namespace: str,
        fields: Mapping[str, Any],
        check: Callable[[Any], Any] | None = None,
    ) -> tuple[bool, Any]:
        """``(True, value)`` on a hit, ``(False, None)`` on a miss (including an entry
        that does not parse, decode, match ``fields`` or its content hash, or that
        ``check`` refuses; a damaged entry also warns).

        Args:
            namespace, fields: The key.
            check: Optional ``check(value)`` raising ``ValueError``/``TypeError``/
                ``KeyError`` for a value of the wrong shape, dtype or keys (a miss).
        """
        p = self.path(namespace, fields)
        if not p.exists() and not p.is_symlink():
            return False, None
        try:
            arrays = read_npz(p)
        except (OSError, ValueError) as exc:
            reason = " ".join(str(exc).replace(f"{p}: ", "").replace(str(p), "").split())
            return _damaged(p, f"is unreadable ({reason[:160]})")
        meta_array = arrays.pop(_META, None)
        if meta_array is None or meta_array.dtype.kind != "U" or meta_array.ndim != 0:
            return _damaged(p, "has no metadata")
        try:
            meta = json.loads(str(meta_array[()]))
            if not isinstance(meta, dict) or meta.get("format") != FORMAT:
                return False, None  # another version's entry: a plain miss
            if meta.get("fields") != json.loads(json.dumps(to_jsonable(dict(fields)))):
                return False, None
            if meta.get("digest") != _content_digest(meta.get("value"), arrays):
                return _damaged(p, "does not match its content hash (altered?)")
            value = decode(meta.get("value"), arrays)
            if check is not None:
                check(value)
            return True, value
        except (ValueError, TypeError, KeyError, IndexError, RecursionError) as exc:
            return _damaged(p, f"does not hold a usable value ({type(exc).__name__})")

    def put(self, namespace: str, fields: Mapping[str, Any], value: Any) -> Path:
        """Store ``value`` (and, beside it, the fields as JSON for humans).

        Entries are written atomically but not flushed to disk (``fsync=False``): they can
        be recomputed, a reader sees a whole file or none, and the one thing a power loss
        can leave, a truncated entry, does not parse and is a miss. The flushes were a
        second of a cold Fig. 10 here (two per entry, 57 entries; notes/runs_report.md).

        Raises:
            CodecError: ``value`` holds something that cannot be stored without pickle.
            OSError: The cache cannot be written.
        """
        tree, arrays = encode(value)
        if _META in arrays:  # pragma: no cover - the encoder names arrays a0, a1, ...
            raise CodecError(f"array name {_META} is reserved")
        meta = {
            "format": FORMAT,
            "fields": to_jsonable(dict(fields)),
            "value": tree,
            "digest": _content_digest(tree, arrays),
        }
        p = self.path(namespace, fields)
        payload = {**arrays, _META: np.array(json.dumps(meta, sort_keys=True))}
        atomic_write_bytes(p, npz_bytes(payload), fsync=False)
        sidecar = json.dumps(to_jsonable(dict(fields)), indent=2, sort_keys=True) + "\n"
        atomic_write_bytes(p.with_suffix(".json"), sidecar.encode("utf-8"), fsync=False)
        return p

    def lookup(
        self,
        namespace: str,
        fields: Mapping[str, Any],
        compute: Callable[[], T],
        check: Callable[[Any], Any] | None = None,
    ) -> tuple[T, bool]:
        """``(value, hit)``: the stored value, or ``compute()`` stored for next time.

        Does not count (safe in a worker process); count with :meth:`record`. A value that
        cannot be stored (read-only or full cache, unsupported type) is returned all the
        same. ``check`` as in :meth:`get`.
        """
        hit, value = self.get(namespace, fields, check)
        if hit:
            return value, True
        value = compute()
        try:
            self.put(namespace, fields, value)
        except (OSError, CodecError):  # a cache that cannot store must not fail the run
            pass
        return value, False

    def record(self, namespace: str, hit: bool) -> None:
        """Count one lookup of ``namespace`` (made here or in a worker)."""
        counter = self.hits if hit else self.misses
        counter[namespace] = counter.get(namespace, 0) + 1

    def record_many(self, namespace: str, hits: Iterable[bool]) -> None:
        """Count several lookups (see :meth:`record`)."""
        for hit in hits:
            self.record(namespace, bool(hit))

    def get_or_compute(
        self,
        namespace: str,
        fields: Mapping[str, Any],
        compute: Callable[[], T],
        check: Callable[[Any], Any] | None = None,
    ) -> T:
        """:meth:`lookup`, counted."""
        value, hit = self.lookup(namespace, fields, compute, check)
        self.record(namespace, hit)
        return value

    def stats(self) -> dict[str, Any]:
        """``{"root", "hits", "misses"}`` of this process."""
        return {"root": str(self.root), "hits": dict(self.hits), "misses": dict(self.misses)}

    def __repr__(self) -> str:
        return f"Cache({str(self.root)!r})"


def cached(
    cache: Cache | None,
    namespace: str,
    fields: Mapping[str, Any],
    compute: Callable[[], T],
    check: Callable[[Any], Any] | None = None,
) -> T:
    """``cache.get_or_compute(...)``, or just ``compute()`` when ``cache`` is None."""
    if cache is None:
        return compute()
    return cache.get_or_compute(namespace, fields, compute, check)
