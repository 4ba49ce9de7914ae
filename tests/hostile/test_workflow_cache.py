"""Hostile cache entries (issue 15, "Security"): a planted pickle must never run."""

from __future__ import annotations

import io
import json
import pickle

import numpy as np
import pytest

from goalbayes.workflow.cache import FORMAT, Cache

FIELDS = {"kind": "demo", "k": 1}


class _Payload:
    """Pickles to a call that writes a marker file: proof that code ran."""

    def __init__(self, marker):
        self.marker = str(marker)

    def __reduce__(self):
        return (open, (self.marker, "w"))


def _plant(path, data: bytes) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_bytes(data)


def test_a_planted_pickle_payload_does_not_run(tmp_path):
    marker = tmp_path / "pwned"
    cache = Cache(tmp_path / "cache")
    payload = pickle.dumps(_Payload(marker))
    entry = cache.path("ns", FIELDS)
    _plant(entry, payload)  # under the name the cache reads
    _plant(entry.with_suffix(".pkl"), payload)  # and under the old pickle name
    buf = io.BytesIO()  # an npz whose array is pickled objects
    np.savez(buf, __meta__=np.array([_Payload(marker)], dtype=object))
    _plant(cache.path("ns", {"kind": "demo", "k": 2}), buf.getvalue())
    assert cache.get("ns", FIELDS) == (False, None)
    assert cache.get("ns", {"kind": "demo", "k": 2}) == (False, None)
    assert cache.get_or_compute("ns", FIELDS, lambda: 42) == 42  # a miss, then repaired
    assert not marker.exists(), "code from the cache ran"
    assert cache.get("ns", FIELDS) == (True, 42)


@pytest.mark.parametrize(
    "tree",
    [
        {"$object": "os:system", "kind": "fields", "state": {"$dict": []}},
        {"$object": "subprocess:Popen", "kind": "fields", "state": {"$dict": []}},
        {
            "$object": "goalbayes.workflow.rundir:subprocess.Popen",
            "kind": "state",
            "state": {"$dict": []},
        },  # fmt: skip
        {"$array": "missing"},
        {"$float": "__import__('os')"},
    ],
)
def test_a_planted_entry_naming_code_is_a_miss(tmp_path, tree):
    cache = Cache(tmp_path / "cache")
    meta = {"format": FORMAT, "fields": FIELDS, "value": tree}
    buf = io.BytesIO()
    np.savez(buf, __meta__=np.array(json.dumps(meta)))
    _plant(cache.path("ns", FIELDS), buf.getvalue())
    assert cache.get("ns", FIELDS) == (False, None)


@pytest.mark.parametrize(
    "meta",
    [
        "not json",
        json.dumps([1, 2]),
        json.dumps({"format": "other", "fields": FIELDS}),
        json.dumps({"format": FORMAT, "fields": {"k": 999}, "value": 1}),
    ],  # fmt: skip
)
def test_entries_that_do_not_validate_are_misses(tmp_path, meta):
    cache = Cache(tmp_path / "cache")
    buf = io.BytesIO()
    np.savez(buf, __meta__=np.array(meta))
    _plant(cache.path("ns", FIELDS), buf.getvalue())
    assert cache.get("ns", FIELDS) == (False, None)
    _plant(cache.path("ns", FIELDS), b"PK\x03\x04" + b"\x00" * 50)  # a broken zip
    assert cache.get("ns", FIELDS) == (False, None)
