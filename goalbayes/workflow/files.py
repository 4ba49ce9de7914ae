"""Files of a run: atomic writes, JSON, tables and figures (docs/design.md §2).

Every result file is written through :func:`~goalbayes._files.atomic_write_bytes` (a
temporary file in the same folder, then a rename: a killed run never leaves a half-written
file behind) with the user's umask (``0644`` by default). The atomic writer and
:func:`~goalbayes._files.read_npz` live in the bottom-layer module :mod:`goalbayes._files`
and are re-exported here.
"""

from __future__ import annotations

import csv
import dataclasses
import io
import json
import math
import os
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from goalbayes._files import TEMP_SUFFIX, atomic_write_bytes, npz_bytes, read_npz

__all__ = [
    "FIGURE_FORMATS",
    "TEMP_SUFFIX",
    "atomic_write_bytes",
    "atomic_write_json",
    "atomic_write_text",
    "figure_bytes",
    "json_text",
    "netcdf_bytes",
    "npz_bytes",
    "read_npz",
    "save_figure",
    "table_csv",
    "table_markdown",
    "table_text",
    "to_jsonable",
    "write_table",
]

#: Figure formats :func:`save_figure` writes.
FIGURE_FORMATS = ("png", "pdf", "svg")
#: Resolution of raster figures unless told otherwise.
DEFAULT_DPI = 120


def atomic_write_text(path: str | os.PathLike, text: str) -> Path:
    """Atomic UTF-8 text write (see :func:`atomic_write_bytes`)."""
    return atomic_write_bytes(path, text.encode("utf-8"))


def to_jsonable(obj: Any) -> Any:
    """``obj`` made JSON-serialisable: dataclasses and mappings -> dicts, tuples and arrays
    -> lists, NumPy/torch scalars -> Python numbers, paths -> strings, non-finite floats ->
    the strings ``"nan"``, ``"inf"``, ``"-inf"``. Other values are returned unchanged."""
    if dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        return {f.name: to_jsonable(getattr(obj, f.name)) for f in dataclasses.fields(obj)}
    if isinstance(obj, Mapping):
        return {str(k): to_jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [to_jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return to_jsonable(obj.tolist())
    if isinstance(obj, np.integer):
        return int(obj)
    if isinstance(obj, (np.floating, float)):
        v = float(obj)
        return v if math.isfinite(v) else str(v)
    if isinstance(obj, np.bool_):
        return bool(obj)
    if isinstance(obj, Path):
        return str(obj)
    if hasattr(obj, "tolist"):  # torch tensors
        return to_jsonable(obj.tolist())
    return obj


def json_text(obj: Any) -> str:
    """The JSON text of :func:`to_jsonable` ``(obj)`` (sorted keys, indented, final newline)."""
    return json.dumps(to_jsonable(obj), indent=2, sort_keys=True) + "\n"


def atomic_write_json(path: str | os.PathLike, obj: Any) -> Path:
    """Atomic JSON write of :func:`to_jsonable` ``(obj)`` (sorted keys, indented)."""
    return atomic_write_text(path, json_text(obj))


def netcdf_bytes(idata: Any) -> bytes:
    """The NetCDF-4 bytes of an arviz ``InferenceData`` (one HDF5 group per arviz group,
    numeric variables zlib-compressed, as ``InferenceData.to_netcdf`` writes them), built in
    memory: HDF5 writing onto a full disk or past ``ulimit -f`` crashed the process."""
    buf = io.BytesIO()
    mode = "w"
    for group in idata.groups():
        ds = getattr(idata, group)
        encoding = {
            name: {"zlib": True}
            for name, var in ds.data_vars.items()
            if np.issubdtype(var.dtype, np.number) or np.issubdtype(var.dtype, np.bool_)
        }
        ds.to_netcdf(buf, mode=mode, group=group, engine="h5netcdf", encoding=encoding)
        mode = "a"
    return buf.getvalue()


# --------------------------------------------------------------------------- tables
def _header_rows(
    header: Sequence[str] | None, rows: Sequence[Sequence[Any]] | Sequence[Mapping[str, Any]]
) -> tuple[list[str], list[list[Any]]]:
    rows = list(rows)
    if rows and isinstance(rows[0], Mapping):
        keys = list(header) if header is not None else list(rows[0])
        return keys, [[row.get(k, "") for k in keys] for row in rows]
    if header is None:
        raise ValueError("a table of sequences needs a header")
    return list(header), [list(row) for row in rows]


def table_csv(
    header: Sequence[str] | None,
    rows: Sequence[Sequence[Any]] | Sequence[Mapping[str, Any]],
    *,
    lineterminator: str = "\r\n",
) -> str:
    """A CSV table (the :mod:`csv` module's quoting).

    Args:
        header: Column names; ``None`` when ``rows`` are mappings (then the keys of the
            first row, in order).
        rows: Sequences of cells, or mappings of column -> cell.
        lineterminator: Line ending (the :mod:`csv` default ``"\\r\\n"``).
    """
    header, body = _header_rows(header, rows)
    buf = io.StringIO()
    writer = csv.writer(buf, lineterminator=lineterminator)
    writer.writerow(header)
    writer.writerows(body)
    return buf.getvalue()


def table_markdown(
    header: Sequence[str] | None, rows: Sequence[Sequence[Any]] | Sequence[Mapping[str, Any]]
) -> str:
    """A Markdown (pipe) table; floats shown with 4 significant digits.

    Args:
        header: Column names, or ``None`` for mapping rows (see :func:`table_csv`).
        rows: Sequences of cells, or mappings of column -> cell.
    """
    header, body = _header_rows(header, rows)

    def fmt(v: Any) -> str:
        return f"{v:.4g}" if isinstance(v, float) else str(v)

    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(fmt(v) for v in row) + " |" for row in body]
    return "\n".join(lines) + "\n"


def write_table(
    path: str | os.PathLike,
    header: Sequence[str] | None,
    rows: Sequence[Sequence[Any]] | Sequence[Mapping[str, Any]],
    *,
    fmt: str | None = None,
) -> Path:
    """Write a table atomically as CSV or Markdown.

    Args:
        path: Destination.
        header: Column names, or ``None`` for mapping rows.
        rows: The rows (see :func:`table_csv`).
        fmt: ``"csv"`` or ``"markdown"``; default from the suffix (``.md`` -> Markdown,
            anything else CSV).
    """
    return atomic_write_text(path, table_text(path, header, rows, fmt=fmt))


def table_text(
    path: str | os.PathLike,
    header: Sequence[str] | None,
    rows: Sequence[Sequence[Any]] | Sequence[Mapping[str, Any]],
    *,
    fmt: str | None = None,
) -> str:
    """The text :func:`write_table` writes to ``path`` (CSV, or Markdown for ``.md``)."""
    path = Path(path)
    if fmt is None:
        fmt = "markdown" if path.suffix.lower() in (".md", ".markdown") else "csv"
    if fmt == "csv":
        return table_csv(header, rows)
    if fmt == "markdown":
        return table_markdown(header, rows)
    raise ValueError(f"table format must be csv or markdown, got {fmt!r}")


# --------------------------------------------------------------------------- figures
def save_figure(
    fig: Any,
    path: str | os.PathLike,
    *,
    format: str | None = None,
    dpi: float | None = None,
    **kwargs: Any,
) -> Path:
    """Save a matplotlib figure atomically and close it.

    Args:
        fig: The figure.
        path: Destination. With ``format``, its suffix is replaced by the format's.
        format: ``"png"``, ``"pdf"`` or ``"svg"``; default: from the suffix (png without).
        dpi: Resolution of raster output (default 120).
        **kwargs: Further ``Figure.savefig`` arguments.

    Returns:
        The path written.
    """
    path, data = figure_bytes(fig, path, format=format, dpi=dpi, **kwargs)
    return atomic_write_bytes(path, data)


def figure_bytes(
    fig: Any,
    path: str | os.PathLike,
    *,
    format: str | None = None,
    dpi: float | None = None,
    **kwargs: Any,
) -> tuple[Path, bytes]:
    """``(path, bytes)`` :func:`save_figure` would write (the figure is closed)."""
    import matplotlib.pyplot as plt

    path = Path(path)
    if format is not None:
        if format not in FIGURE_FORMATS:
            raise ValueError(f"figure format must be one of {', '.join(FIGURE_FORMATS)}")
        path = path.with_suffix("." + format)
    fmt = path.suffix.lstrip(".").lower() or "png"
    buf = io.BytesIO()
    fig.savefig(
        buf,
        format=fmt,
        dpi=DEFAULT_DPI if dpi is None else dpi,
        bbox_inches="tight",
        **kwargs,
    )
    plt.close(fig)
    return path, buf.getvalue()
