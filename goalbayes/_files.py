"""Atomic files and plain ``.npz`` archives: the bottom layer's file helpers (standard
library and NumPy only, so that every layer, down to :mod:`goalbayes.sim`, can use them;
docs/design.md §2).

Every result file is written through :func:`atomic_write_bytes` (a temporary file in the
same folder, then a rename), so a killed process never leaves a half-written file behind.
Files get the permissions of an ordinary ``open()`` (``0666`` less the user's umask,
``0644`` by default), so colleagues on a shared file system can read results.
:func:`read_npz` reads an archive without pickle and turns every way it can be wrong into
one ``ValueError`` line naming the file.
"""

from __future__ import annotations

import io
import os
import tempfile
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["TEMP_SUFFIX", "atomic_write_bytes", "npz_bytes", "read_npz"]

#: Suffix of the temporary files of :func:`atomic_write_bytes` (``.<name>.<random>.goalbayes-tmp``),
#: distinctive so that cleaning up after a killed run never touches a user's own files.
TEMP_SUFFIX = ".goalbayes-tmp"


def _umask() -> int:
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


def atomic_write_bytes(path: str | os.PathLike, data: bytes, *, fsync: bool = True) -> Path:
    """Write ``data`` to ``path`` through a temporary file in the same folder and a rename.

    Args:
        path: Destination; its folder is created.
        data: The bytes.
        fsync: Flush the file to disk before the rename (results). ``False`` for files that
            can be recomputed (cache entries): the rename still means a reader sees the
            whole file or none; only a power loss can leave a truncated file, which the
            reader must then treat as missing.

    Returns:
        ``path`` as a :class:`~pathlib.Path`.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=TEMP_SUFFIX)
    try:
        os.fchmod(fd, 0o666 & ~_umask())
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
            fh.flush()
            if fsync:
                os.fsync(fh.fileno())
        os.replace(tmp, path)
    except OSError as exc:
        Path(tmp).unlink(missing_ok=True)
        # name the destination the caller gave, never the temporary
        raise type(exc)(exc.errno, exc.strerror, str(path)) from None
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return path


def npz_bytes(arrays: Mapping[str, Any]) -> bytes:
    """The bytes of an uncompressed ``.npz`` of ``arrays`` (each through ``np.asarray``)."""
    buf = io.BytesIO()
    np.savez(buf, **{k: np.asarray(v) for k, v in arrays.items()})
    return buf.getvalue()


def read_npz(path: str | os.PathLike) -> dict[str, np.ndarray]:
    """Every array of an ``.npz`` file, read without pickle.

    Raises:
        ValueError: The file is not a readable ``.npz`` of plain arrays (truncated, not a
            zip archive, a single ``.npy``, pickled objects).
        OSError: The file cannot be opened.
    """
    import zipfile

    with open(path, "rb") as fh:
        magic = fh.read(4)
    if magic not in (b"PK\x03\x04", b"PK\x05\x06"):
        kind = "a single .npy array" if magic == b"\x93NUM" else "empty" if not magic else None
        detail = f" ({kind})" if kind else ""
        raise ValueError(f"{path} is not an .npz archive{detail}")
    try:
        with np.load(path, allow_pickle=False) as data:
            return {k: data[k] for k in data.files}
    except (zipfile.BadZipFile, EOFError, KeyError, ValueError) as exc:
        reason = "it holds pickled objects" if "pickle" in str(exc) else str(exc)
        raise ValueError(f"{path} is not a readable .npz archive ({reason})") from None
