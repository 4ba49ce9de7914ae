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


def read_npz(
    path: str | os.PathLike, names: tuple[str, ...] | None = None, *, what: str = "NPZ file"
) -> dict[str, np.ndarray]:
    """The arrays of an ``.npz`` archive, read without unpickling anything: the one reader
    of every ``.npz`` the package opens (trajectories, a user's series, the cache, a run's
    cells).

    Args:
        path: The file.
        names: Arrays that must be present (only these are read); None reads them all.
        what: How the file is named in messages (``"trajectory file"``, ...).

    Returns:
        ``{name: array}``.

    Raises:
        ValueError: one line naming the file, for a missing path, a directory, a ``.npy``
            array, a text or other file instead of an archive, an empty, truncated or
            corrupt archive, a missing array, or an array stored as pickled objects.
    """
    import zipfile
    import zlib

    path = Path(path)
    if path.is_dir():
        raise ValueError(f"{path}: is a directory, not a {what}")
    if not path.is_file():
        raise ValueError(f"{path}: no such file")
    with open(path, "rb") as fh:
        magic = fh.read(4)
    if magic == b"\x93NUM":
        raise ValueError(f"{path}: a single .npy array, not an .npz archive of named arrays")
    if not magic:
        raise ValueError(f"{path}: empty, not an NPZ archive")
    if magic not in (b"PK\x03\x04", b"PK\x05\x06"):
        raise ValueError(f"{path}: not an NPZ archive (text or other binary content)")
    try:
        data = np.load(path, allow_pickle=False)
    except ValueError:  # numpy tried to unpickle
        raise ValueError(f"{path}: not an NPZ archive (text or other binary content)") from None
    except (OSError, EOFError, zipfile.BadZipFile) as exc:
        raise ValueError(f"{path}: not a valid NPZ archive ({_one_line(exc)})") from None
    try:
        with data:
            wanted = tuple(data.files) if names is None else tuple(names)
            missing = [k for k in wanted if k not in data.files]
            if missing:
                raise ValueError(
                    f"{path}: not a {what} (missing array(s) {', '.join(missing)}; "
                    f"need {', '.join(wanted)})"
                )
            out = {k: data[k] for k in wanted}
    except ValueError as exc:
        if str(exc).startswith(str(path)):
            raise
        reason = "it holds pickled objects" if "pickle" in str(exc) else _one_line(exc)
        raise ValueError(f"{path}: unreadable array ({reason})") from None
    except (OSError, EOFError, zipfile.BadZipFile, KeyError, zlib.error) as exc:
        raise ValueError(
            f"{path}: truncated or corrupt, not a readable NPZ archive ({_one_line(exc)})"
        ) from None
    for k, v in out.items():
        if not isinstance(v, np.ndarray):  # numpy hands back the raw bytes of a non-.npy member
            raise ValueError(f"{path}: member {k} is not a .npy array")
    return out


def _one_line(exc: BaseException) -> str:
    return " ".join(str(exc).split()) or type(exc).__name__
