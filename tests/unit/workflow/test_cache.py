"""The content-addressed cache: hits, misses on a changed parameter, safe corruption, and
the pickle-free codec of stored values."""

from __future__ import annotations

import dataclasses
import json
import types

import numpy as np
import pytest
import torch
from sklearn.base import BaseEstimator

from goalbayes.workflow.cache import Cache, cached, config_hash, source_digest
from goalbayes.workflow.codec import CodecError, decode, encode, register_type


def test_config_hash_is_stable_and_sensitive():
    a = {"x": 1.0, "y": [1, 2], "z": "s"}
    assert config_hash(a) == config_hash(dict(reversed(list(a.items()))))
    assert config_hash(a) != config_hash({**a, "x": 1.0000001})
    assert config_hash({"x": 1}) != config_hash({"x": 1.0})
    assert config_hash({"v": np.float64(0.5)}) == config_hash({"v": 0.5})


def test_get_or_compute_hits_and_misses(tmp_path):
    cache = Cache(tmp_path / "c")
    calls = []

    def compute(v):
        calls.append(v)
        return {"value": v}

    assert cache.get_or_compute("ns", {"k": 1}, lambda: compute(1)) == {"value": 1}
    assert cache.get_or_compute("ns", {"k": 1}, lambda: compute(9)) == {"value": 1}
    assert cache.get_or_compute("ns", {"k": 2}, lambda: compute(2)) == {"value": 2}
    assert calls == [1, 2] and cache.hits == {"ns": 1} and cache.misses == {"ns": 2}
    # a corrupt entry is a miss, then repaired
    cache.path("ns", {"k": 1}).write_bytes(b"garbage")
    assert cache.get_or_compute("ns", {"k": 1}, lambda: compute(3)) == {"value": 3}
    assert Cache(tmp_path / "c").get("ns", {"k": 1}) == (True, {"value": 3})
    assert cached(None, "ns", {"k": 1}, lambda: 7) == 7
    assert json.loads(cache.path("ns", {"k": 2}).with_suffix(".json").read_text()) == {"k": 2}


def test_lookup_does_not_count_and_record_does(tmp_path):
    cache = Cache(tmp_path / "c")
    assert cache.lookup("ns", {"k": 1}, lambda: 5) == (5, False)
    assert cache.lookup("ns", {"k": 1}, lambda: 6) == (5, True)
    assert cache.hits == {} and cache.misses == {}
    cache.record("ns", True)
    cache.record_many("ns", [False, True])
    assert cache.stats()["hits"] == {"ns": 2} and cache.stats()["misses"] == {"ns": 1}


def test_an_entry_stored_for_other_fields_is_a_miss(tmp_path):
    cache = Cache(tmp_path / "c")
    cache.put("ns", {"k": 1}, 1.5)
    other = cache.path("ns", {"k": 2})
    other.write_bytes(cache.path("ns", {"k": 1}).read_bytes())  # copied under another key
    assert cache.get("ns", {"k": 2}) == (False, None)


def test_a_value_that_cannot_be_stored_is_still_returned(tmp_path):
    cache = Cache(tmp_path / "c")
    value = object()
    assert cache.get_or_compute("ns", {"k": 1}, lambda: value) is value
    assert not cache.path("ns", {"k": 1}).exists()
    with pytest.raises(CodecError, match="cannot store"):
        cache.put("ns", {"k": 1}, value)


def test_source_digest_of_modules_and_packages(tmp_path):
    pkg = tmp_path / "pkg"
    (pkg / "sub").mkdir(parents=True)
    (pkg / "__init__.py").write_text("")
    (pkg / "a.py").write_text("x = 1\n")
    (pkg / "sub" / "b.py").write_text("y = 2\n")
    package = types.ModuleType("pkg_digest_test")
    package.__path__ = [str(pkg)]
    module = types.ModuleType("pkg_digest_test.a")
    module.__file__ = str(pkg / "a.py")
    before_pkg, before_mod = source_digest(package), source_digest(module)
    assert len(before_pkg) == 16 and before_pkg != before_mod
    (pkg / "sub" / "b.py").write_text("y = 3\n")
    from goalbayes.workflow import cache as cache_module

    cache_module._SOURCE_DIGESTS.clear()  # the digests are memoised per process
    assert source_digest(package) != before_pkg  # a file deep in the package counts
    assert source_digest(module) == before_mod


# --------------------------------------------------------------------------- codec
@register_type
@dataclasses.dataclass(frozen=True)
class _Point:
    x: float
    label: str = ""

    def __post_init__(self):
        if self.x < 0:
            raise ValueError("x must be >= 0")


@register_type
class _Estimator(BaseEstimator):
    def __init__(self, k: int = 2):
        self.k = k

    def fit(self):
        self.weights_ = np.arange(self.k, dtype=float)
        self.n_iter_ = 3
        return self


def _roundtrip(value):
    tree, arrays = encode(value)
    return decode(json.loads(json.dumps(tree)), arrays)


def test_codec_roundtrips_plain_values_arrays_tensors_and_objects():
    value = {
        "a": np.arange(6.0).reshape(2, 3),
        "t": torch.tensor([1.0, 2.0], dtype=torch.float64),
        "mask": np.array([True, False]),
        "nan": float("nan"),
        "inf": -float("inf"),
        "tuple": (1, "x", None, True),
        3: [np.int64(4), np.float32(0.5)],
        "point": _Point(1.5, "p"),
        "est": _Estimator(3).fit(),
    }
    back = _roundtrip(value)
    np.testing.assert_array_equal(back["a"], value["a"])
    assert torch.equal(back["t"], value["t"]) and back["t"].dtype == torch.float64
    assert back["mask"].dtype == bool and np.isnan(back["nan"]) and back["inf"] == -np.inf
    assert back["tuple"] == (1, "x", None, True)
    assert back[3][0] == 4 and back[3][1].dtype == np.float32
    assert back["point"] == _Point(1.5, "p")
    est = back["est"]
    assert isinstance(est, _Estimator) and est.k == 3 and est.n_iter_ == 3
    np.testing.assert_array_equal(est.weights_, np.arange(3.0))


@pytest.mark.parametrize(
    "value",
    [object(), np.array([object()], dtype=object), {1j: 1}.keys(), types.SimpleNamespace(a=1)],
)
def test_codec_refuses_what_it_cannot_store(value):
    with pytest.raises(CodecError):
        encode(value)


@pytest.mark.parametrize(
    "name",
    [
        "os:system",
        "builtins:eval",
        "subprocess:Popen",
        "goalbayes.workflow.rundir:subprocess.Popen",  # imported into a package module
        "goalbayes.workflow.rundir:Path",
        "goalbayes.workflow.codec:_Encoder.__init__",
        "goalbayes.__main__:x",
        "nonsense",
    ],
)
def test_codec_rebuilds_only_allowed_classes(name):
    tree = {"$object": name, "kind": "fields", "state": {"$dict": []}}
    with pytest.raises(CodecError):
        decode(tree, {})


@pytest.mark.parametrize(
    "tree",
    [
        {"$array": "a9"},
        {"$float": "1e308"},
        {"$dict": [[1]]},
        {"$unknown": 1},
        {},
        {"$object": "tests.x:Y"},
    ],
)
def test_codec_malformed_data_is_an_error(tree):
    with pytest.raises(CodecError):
        decode(tree, {})


def test_codec_refuses_cycles():
    loop: list = []
    loop.append(loop)
    with pytest.raises(CodecError, match="deeply"):
        encode(loop)


def test_codec_rebuilt_objects_are_checked_again():
    tree, arrays = encode(_Point(1.0))
    tree["state"]["$dict"][0][1] = -1.0
    with pytest.raises(CodecError, match="x must be >= 0"):
        decode(tree, arrays)
