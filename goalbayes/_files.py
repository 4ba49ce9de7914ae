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

import errno
import io
import os
import stat
import tempfile
import zlib
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

__all__ = [
    "MAX_NPZ_BYTES",
    "MAX_TEXT_BYTES",
    "TEMP_SUFFIX",
    "atomic_write_bytes",
    "check_npz_members",
    "npz_bytes",
    "read_npz",
    "read_text_file",
    "write_reason",
    "regular_file",
]

#: Largest uncompressed content of an ``.npz`` read (all members together): 1 GiB, about
#: 2 000 trial-minutes of a 100-Hz angle series, far more than any input or stored value.
MAX_NPZ_BYTES = 2**30
#: A compressed ``.npz`` member inflating more than this many times (and beyond 1 MiB) is
#: refused as a deflate bomb; angle series and stored values compress a few times at most.
MAX_NPZ_RATIO = 200
#: Largest text file (a config) read: 16 MiB.
MAX_TEXT_BYTES = 16 * 2**20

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
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=TEMP_SUFFIX)
    except OSError as exc:
        raise type(exc)(exc.errno, write_reason(exc), str(path)) from None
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
        raise type(exc)(exc.errno, write_reason(exc), str(path)) from None
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return path


def write_reason(exc: OSError) -> str:
    """The reason a write failed, in words a user acts on."""
    if exc.errno in (errno.ENOSPC, errno.EDQUOT):
        return "cannot write: no space left on the device (or over quota)"
    if exc.errno == errno.EFBIG:
        return "cannot write: file size limit exceeded (ulimit -f?)"
    if exc.errno in (errno.EACCES, errno.EPERM, errno.EROFS):
        return "cannot write: permission denied (a read-only folder?)"
    return f"cannot write: {exc.strerror or exc}"


def regular_file(path: str | os.PathLike, what: str = "file") -> Path:
    """``path`` if it names a readable regular file; else a one-line ValueError that says
    what it is instead (missing, a directory, a named pipe, a device, a symlink loop, a
    broken symlink, unreadable).

    Checked before opening, so a FIFO or ``/dev/zero`` never blocks or fills memory.
    """
    path = Path(path)
    try:
        st = os.stat(path)
    except FileNotFoundError:
        if os.path.islink(path):
            raise ValueError(
                f"{what} {path} is a broken symbolic link (to {os.readlink(path)})"
            ) from None
        raise ValueError(f"{what} {path} does not exist (no such file)") from None
    except OSError as exc:
        if exc.errno == errno.ELOOP:
            raise ValueError(f"{what} {path} is a symbolic link loop") from None
        if exc.errno in (errno.EACCES, errno.EPERM):
            raise ValueError(f"{what} {path} cannot be read (permission denied)") from None
        if exc.errno == errno.ENOTDIR:
            raise ValueError(f"{what} {path}: a part of the path is not a directory") from None
        raise ValueError(f"{what} {path} cannot be read ({exc.strerror or exc})") from None
    mode = st.st_mode
    if stat.S_ISDIR(mode):
        raise ValueError(f"{what} {path} is a directory, not a file")
    if stat.S_ISFIFO(mode):
        raise ValueError(f"{what} {path} is a named pipe (FIFO), not a regular file")
    if stat.S_ISCHR(mode) or stat.S_ISBLK(mode):
        raise ValueError(f"{what} {path} is a device, not a regular file")
    if stat.S_ISSOCK(mode):
        raise ValueError(f"{what} {path} is a socket, not a regular file")
    if not stat.S_ISREG(mode):
        raise ValueError(f"{what} {path} is not a regular file")
    if not os.access(path, os.R_OK):
        raise ValueError(f"{what} {path} cannot be read (permission denied)")
    return path


def read_text_file(
    path: str | os.PathLike, what: str = "file", limit: int = MAX_TEXT_BYTES
) -> bytes:
    """The bytes of a regular file of at most ``limit`` bytes (:func:`regular_file` first;
    opened non-blocking, read at most ``limit + 1`` bytes, so nothing blocks or grows)."""
    path = regular_file(path, what)
    try:
        fd = os.open(path, os.O_RDONLY | getattr(os, "O_NONBLOCK", 0))
        with os.fdopen(fd, "rb") as fh:
            data = fh.read(limit + 1)
    except OSError as exc:
        raise ValueError(f"{what} {path} cannot be read ({exc.strerror or exc})") from None
    if len(data) > limit:
        raise ValueError(
            f"{what} {path} is larger than {limit // 2**20} MiB; not a config or data file"
        )
    return data


def check_npz_members(path: str | os.PathLike, limit: int = MAX_NPZ_BYTES) -> None:
    """Refuse an ``.npz`` whose members would inflate beyond ``limit`` bytes in all, a
    member compressed more than :data:`MAX_NPZ_RATIO` times (a deflate bomb), or a
    ``.npy`` member whose header declares more data than it holds; before anything is
    decompressed or allocated.

    Raises:
        ValueError: one line naming the file and the member.
    """
    import zipfile

    try:
        with zipfile.ZipFile(path) as zf:
            infos = zf.infolist()
            total = sum(i.file_size for i in infos)
            if total > limit:
                raise ValueError(
                    f"{path}: its arrays would take {total / 2**20:.0f} MiB, more than "
                    f"{limit // 2**20} MiB; not an angle series or stored value"
                )
            for info in infos:
                ratio = info.file_size / max(info.compress_size, 1)
                if info.file_size > 2**20 and ratio > MAX_NPZ_RATIO:
                    raise ValueError(
                        f"{path}: member {info.filename} inflates {ratio:.0f} times "
                        f"(to {info.file_size / 2**20:.0f} MiB); refused as a compression bomb"
                    )
                if not info.filename.endswith(".npy"):
                    continue
                with zf.open(info) as fh:
                    declared = _npy_declared_bytes(fh)
                if declared is not None and declared > info.file_size:
                    raise ValueError(
                        f"{path}: member {info.filename} declares an array of {declared:,} "
                        f"bytes but holds {info.file_size:,}; truncated or forged"
                    )
    except (zipfile.BadZipFile, EOFError, OSError, RuntimeError, NotImplementedError):
        return  # not a readable zip: the reader names that


def _npy_declared_bytes(fh) -> int | None:
    """The data size an ``.npy`` header declares, or None when it does not parse."""
    try:
        version = np.lib.format.read_magic(fh)
        if version == (1, 0):
            shape, _, dtype = np.lib.format.read_array_header_1_0(fh)
        elif version in ((2, 0), (3, 0)):
            shape, _, dtype = np.lib.format.read_array_header_2_0(fh)
        else:
            return None
    except (ValueError, OSError, EOFError, SyntaxError, TypeError):
        return None
    if dtype.hasobject:  # pickled objects: np.load refuses them by name
        return None
    n = 1
    for d in shape:
        n *= int(d)
    return n * dtype.itemsize


def npz_bytes(arrays: Mapping[str, Any]) -> bytes:
    """The bytes of an uncompressed ``.npz`` of ``arrays`` (each through ``np.asarray``)."""
    buf = io.BytesIO()
    np.savez(buf, **{k: np.asarray(v) for k, v in arrays.items()})
    return buf.getvalue()


def regular_file_os(path: str | os.PathLike) -> None:
    """Like :func:`regular_file` but raising ``OSError`` (a missing entry stays a miss) or
    ``ValueError`` for what is not a regular file: never opens a FIFO or a device."""
    st = os.stat(path)  # FileNotFoundError etc. propagate
    if not stat.S_ISREG(st.st_mode):
        raise ValueError(f"{path} is not a regular file")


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

    path = Path(path)
    if path.is_dir():
        raise ValueError(f"{path}: is a directory, not a {what}")
    regular_file(path, what)  # a FIFO, a device, a symlink loop: said, never opened
    with open(path, "rb") as fh:
        magic = fh.read(4)
    if magic == b"\x93NUM":
        raise ValueError(f"{path}: a single .npy array, not an .npz archive of named arrays")
    if not magic:
        raise ValueError(f"{path}: empty, not an NPZ archive")
    if magic not in (b"PK\x03\x04", b"PK\x05\x06"):
        raise ValueError(f"{path}: not an NPZ archive (text or other binary content)")
    check_npz_members(path)  # a deflate bomb or a forged header: refused before allocating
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
