"""Result files: atomic writes with the user's permissions, tables, figures, npz reading."""

from __future__ import annotations

import os
import stat

import numpy as np
import pytest

from goalbayes.workflow import (
    RunDir,
    atomic_write_json,
    save_figure,
    table_csv,
    table_markdown,
    to_jsonable,
    write_table,
)
from goalbayes.workflow.files import npz_bytes, read_npz


def _mode(path) -> int:
    return stat.S_IMODE(os.stat(path).st_mode)


def test_result_files_get_the_users_umask(tmp_path):
    """Issue 16: every result file was mode 0600 (mkstemp), unreadable by colleagues."""
    old = os.umask(0o022)
    try:
        assert _mode(atomic_write_json(tmp_path / "a.json", {"x": 1})) == 0o644
        os.umask(0o077)
        assert _mode(atomic_write_json(tmp_path / "b.json", {"x": 1})) == 0o600
        os.umask(0o002)
        run = RunDir(tmp_path / "run")
        assert _mode(run.write_text("t.txt", "x")) == 0o664
        assert _mode(run.write_npz("c.npz", a=np.zeros(2))) == 0o664
    finally:
        os.umask(old)


def test_tables_from_sequences_and_mappings(tmp_path):
    header, rows = ["a", "b"], [[1, 0.123456], ["x,y", 2]]
    assert table_csv(header, rows) == 'a,b\r\n1,0.123456\r\n"x,y",2\r\n'
    assert table_csv(header, rows, lineterminator="\n").endswith('"x,y",2\n')
    assert table_markdown(header, rows) == "| a | b |\n|---|---|\n| 1 | 0.1235 |\n| x,y | 2 |\n"
    dict_rows = [{"a": 1, "b": 2}, {"a": 3}]
    assert table_csv(None, dict_rows) == "a,b\r\n1,2\r\n3,\r\n"
    assert write_table(tmp_path / "t.md", header, rows).read_text().startswith("| a | b |")
    assert write_table(tmp_path / "t.csv", header, rows).read_text().startswith("a,b")
    with pytest.raises(ValueError, match="needs a header"):
        table_csv(None, rows)
    with pytest.raises(ValueError, match="csv or markdown"):
        write_table(tmp_path / "t.txt", header, rows, fmt="html")


def test_to_jsonable():
    got = to_jsonable({"a": np.float64("nan"), "b": (np.int64(1), np.bool_(True)), 2: [1.5]})
    assert got == {"a": "nan", "b": [1, True], "2": [1.5]}


@pytest.mark.parametrize("fmt", ["png", "pdf", "svg"])
def test_figures_in_every_format(tmp_path, fmt):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots()
    ax.plot([0, 1])
    path = save_figure(fig, tmp_path / "f.png", format=fmt, dpi=50)
    assert path.suffix == "." + fmt and path.stat().st_size > 0
    head = path.read_bytes()[:5]
    assert {"png": b"\x89PNG", "pdf": b"%PDF", "svg": b"<?xml"}[fmt] in head
    with pytest.raises(ValueError, match="figure format"):
        save_figure(fig, tmp_path / "g.png", format="gif")


def test_read_npz_refuses_what_is_not_a_plain_npz(tmp_path):
    good = tmp_path / "good.npz"
    good.write_bytes(npz_bytes({"a": np.arange(3)}))
    np.testing.assert_array_equal(read_npz(good)["a"], np.arange(3))
    cases = {
        "truncated.npz": good.read_bytes()[:-30],
        "text.npz": b"time,theta\n0,1\n",
        "empty.npz": b"",
    }
    for name, data in cases.items():
        (tmp_path / name).write_bytes(data)
        with pytest.raises(ValueError, match="not"):
            read_npz(tmp_path / name)
    np.save(tmp_path / "bare.npy", np.arange(3))
    with pytest.raises(ValueError, match="not an .npz archive"):
        read_npz(tmp_path / "bare.npy")
    buf = tmp_path / "pickled.npz"
    np.savez(buf, a=np.array([object()], dtype=object))
    with pytest.raises(ValueError):
        read_npz(buf)
