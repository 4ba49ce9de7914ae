"""Cache entries that parse but are wrong (issue 26): wrong shape, NaN, a missing array,
a huge declared array, altered numbers, a FIFO. Each is a miss with a warning, the value
recomputed and the entry repaired, never a failure on every retry."""

from __future__ import annotations

import io
import os
import zipfile

import numpy as np
import pytest

from goalbayes.workflow.cache import Cache

FIELDS = {"kind": "candidates", "k": 1}
VALUE = {"theta": np.linspace(0.0, 1.0, 50).reshape(5, 10), "dt": 0.01}


def _stored(tmp_path):
    cache = Cache(tmp_path / "cache")
    cache.put("ns", FIELDS, VALUE)
    path = cache.path("ns", FIELDS)
    with np.load(path, allow_pickle=False) as data:
        arrays = {k: data[k] for k in data.files}
    return cache, path, arrays


def _rewrite(path, arrays):
    buf = io.BytesIO()
    np.savez(buf, **arrays)
    path.write_bytes(buf.getvalue())


def _array_name(arrays):
    return next(k for k in arrays if k != "__meta__")


@pytest.mark.parametrize("damage", ["shape", "nan", "numbers", "missing"])
def test_an_entry_that_parses_but_is_wrong_is_a_warned_miss(tmp_path, damage):
    """`movement 0 has 7 samples`, `unexpected KeyError` on every retry until --no-cache;
    altered numbers were used silently."""
    cache, path, arrays = _stored(tmp_path)
    name = _array_name(arrays)
    if damage == "shape":
        arrays[name] = arrays[name][:, :7]
    elif damage == "nan":
        arrays[name] = np.full_like(arrays[name], np.nan)
    elif damage == "numbers":
        arrays[name] = arrays[name] + 1e-3
    else:
        del arrays[name]
    _rewrite(path, arrays)
    with pytest.warns(UserWarning, match="cache entry .* recomputed"):
        hit, value = cache.get("ns", FIELDS)
    assert (hit, value) == (False, None)
    calls = []
    value = cache.get_or_compute("ns", FIELDS, lambda: calls.append(1) or VALUE)
    np.testing.assert_array_equal(value["theta"], VALUE["theta"])
    hit, again = cache.get("ns", FIELDS)  # repaired: the next run hits
    assert hit and calls == [1]
    np.testing.assert_array_equal(again["theta"], VALUE["theta"])


def test_a_huge_declared_array_is_a_miss_without_allocating(tmp_path):
    cache, path, arrays = _stored(tmp_path)
    with zipfile.ZipFile(path, "w") as zf:
        with zf.open("__meta__.npy", "w") as fh:
            np.lib.format.write_array(fh, arrays["__meta__"])
        with zf.open(_array_name(arrays) + ".npy", "w") as fh:
            np.lib.format.write_array_header_1_0(
                fh, {"descr": "<f8", "fortran_order": False, "shape": (10**11,)}
            )
            fh.write(bytes(400))
    with pytest.warns(UserWarning, match="unreadable.*declares an array"):
        assert cache.get("ns", FIELDS) == (False, None)


def test_a_fifo_as_an_entry_is_a_miss_not_a_hang(tmp_path):
    """A FIFO as a cache entry blocked forever."""
    cache, path, _ = _stored(tmp_path)
    path.unlink()
    os.mkfifo(path)
    with pytest.warns(UserWarning, match="unreadable"):
        assert cache.get("ns", FIELDS) == (False, None)
    assert cache.get_or_compute("ns", FIELDS, lambda: 7) == 7
    assert path.is_file() and cache.get("ns", FIELDS) == (True, 7)


def test_a_consumers_check_makes_a_wrong_value_a_miss(tmp_path):
    """A value that passes the hash but not the consumer's shape check (e.g. an entry of
    an older layout) is recomputed, not a failure on every retry."""
    cache = Cache(tmp_path / "cache")
    cache.put("ns", FIELDS, {"theta": np.zeros((5, 7))})

    def check(value):
        if value["theta"].shape[1] != 10:
            raise ValueError(f"movement 0 has {value['theta'].shape[1]} samples")

    with pytest.warns(UserWarning, match="ValueError"):
        value = cache.get_or_compute("ns", FIELDS, lambda: VALUE, check=check)
    assert value["theta"].shape == (5, 10)
    assert cache.get("ns", FIELDS, check)[0]
