"""A content-addressed on-disk cache keyed by a hash of the config that produced a value.

``Cache(root).get_or_compute("likelihood", fields, compute)`` returns the value stored
under ``root/likelihood/<hash(fields)>.pkl`` or computes, stores (atomically) and returns
it. ``fields`` must hold *every* setting that determines the value (plus a ``version``
string when the code that computes it changes meaning), so a changed parameter misses the
cache. Values are pickled; a corrupt or unreadable entry counts as a miss and is
overwritten. Concurrent writers of one key are safe (temporary file + rename).
"""

from __future__ import annotations

import hashlib
import json
import os
import pickle
import types
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any, TypeVar

from goalbayes.workflow.runs import _jsonable, atomic_write_bytes, atomic_write_json

__all__ = ["Cache", "cached", "config_hash", "source_digest"]

T = TypeVar("T")


def config_hash(fields: Mapping[str, Any], length: int = 16) -> str:
    """A stable hex digest of a mapping (canonical JSON: sorted keys, numpy/paths converted).

    Floats are hashed by their shortest round-trip repr, so ``0.1`` and ``0.1000001``
    differ while ``1`` and ``1.0`` are kept apart by JSON (``1`` vs ``1.0``).
    """
    text = json.dumps(_jsonable(dict(fields)), sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(text.encode("utf-8")).hexdigest()[:length]


_SOURCE_DIGESTS: dict[str, str] = {}


def source_digest(*modules: types.ModuleType) -> str:
    """A digest of the source files of ``modules``: put it in a key's fields so that an
    edit of the code that computes a value misses the cache."""
    h = hashlib.sha256()
    for mod in modules:
        path = getattr(mod, "__file__", None)
        if path is None:
            h.update(mod.__name__.encode())
            continue
        if path not in _SOURCE_DIGESTS:
            try:
                _SOURCE_DIGESTS[path] = hashlib.sha256(Path(path).read_bytes()).hexdigest()
            except OSError:
                _SOURCE_DIGESTS[path] = mod.__name__
        h.update(_SOURCE_DIGESTS[path].encode())
    return h.hexdigest()[:16]


class Cache:
    """A directory of pickled values, one sub-folder per namespace.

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
        return self.root / namespace / f"{config_hash(fields)}.pkl"

    def get(self, namespace: str, fields: Mapping[str, Any]) -> tuple[bool, Any]:
        """``(True, value)`` on a hit, ``(False, None)`` on a miss."""
        p = self.path(namespace, fields)
        try:
            with open(p, "rb") as fh:
                return True, pickle.load(fh)
        except FileNotFoundError:
            return False, None
        except (OSError, pickle.UnpicklingError, EOFError, AttributeError, ImportError):
            return False, None

    def put(self, namespace: str, fields: Mapping[str, Any], value: Any) -> Path:
        """Store ``value`` (and, beside it, the fields as JSON for humans)."""
        p = self.path(namespace, fields)
        atomic_write_bytes(p, pickle.dumps(value, protocol=pickle.HIGHEST_PROTOCOL))
        atomic_write_json(p.with_suffix(".json"), dict(fields))
        return p

    def get_or_compute(
        self, namespace: str, fields: Mapping[str, Any], compute: Callable[[], T]
    ) -> T:
        hit, value = self.get(namespace, fields)
        if hit:
            self.hits[namespace] = self.hits.get(namespace, 0) + 1
            return value
        self.misses[namespace] = self.misses.get(namespace, 0) + 1
        value = compute()
        try:
            self.put(namespace, fields, value)
        except OSError:  # a read-only or full cache must not fail the run
            pass
        return value

    def stats(self) -> dict[str, Any]:
        return {"root": str(self.root), "hits": dict(self.hits), "misses": dict(self.misses)}

    def __repr__(self) -> str:
        return f"Cache({str(self.root)!r})"


def cached(
    cache: Cache | None, namespace: str, fields: Mapping[str, Any], compute: Callable[[], T]
) -> T:
    """``cache.get_or_compute(...)``, or just ``compute()`` when ``cache`` is None."""
    if cache is None:
        return compute()
    return cache.get_or_compute(namespace, fields, compute)
