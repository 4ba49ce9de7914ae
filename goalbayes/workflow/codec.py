"""Values stored without pickle: a JSON tree plus raw NumPy arrays (docs/design.md §2).

:func:`encode` turns a value into ``(tree, arrays)``: ``tree`` is plain JSON and ``arrays``
maps names to NumPy arrays of numeric, boolean or string dtype; :func:`decode` turns them
back. Together with ``np.savez`` / ``np.load(allow_pickle=False)`` nothing read back can
run code: there is no pickle, and objects are rebuilt only as classes of the ``goalbayes``
package (or classes registered with :func:`register_type`) from data.

Supported values: ``None``, bools, ints, floats (NaN and infinities too), strings, lists,
tuples, dicts, NumPy arrays and scalars, torch tensors, and objects of allowed classes:

- a class with ``to_state() -> dict`` and ``@classmethod from_state(state)`` is stored as
  its state (the protocol a type implements to control its own format);
- otherwise a dataclass is stored as its ``init`` fields and rebuilt by its constructor
  (so its own checks run again);
- otherwise a scikit-learn estimator is stored as ``get_params(deep=False)`` and its fitted
  attributes (names ending in ``_``) and rebuilt by ``cls(**params)`` plus those attributes.

Anything that does not parse or does not fit raises :class:`CodecError` (a ValueError).
"""

from __future__ import annotations

import dataclasses
import importlib
import math
from typing import Any

import numpy as np

__all__ = ["CodecError", "decode", "encode", "register_type"]

_ALLOWED_PREFIX = "goalbayes."
_REGISTERED: dict[str, type] = {}


class CodecError(ValueError):
    """A value that cannot be stored, or stored data that does not decode."""


def _type_name(cls: type) -> str:
    return f"{cls.__module__}:{cls.__qualname__}"


def register_type(cls: type) -> type:
    """Allow objects of ``cls`` (outside the ``goalbayes`` package) to be stored; usable as
    a class decorator."""
    _REGISTERED[_type_name(cls)] = cls
    return cls


def _resolve(name: Any) -> type:
    if not isinstance(name, str) or name.count(":") != 1:
        raise CodecError(f"bad type name {name!r}")
    if name in _REGISTERED:
        return _REGISTERED[name]
    module_name, qualname = name.split(":")
    allowed = module_name == "goalbayes" or module_name.startswith(_ALLOWED_PREFIX)
    parts = qualname.split(".")
    if not allowed or "__main__" in module_name or any(p.startswith("__") for p in parts):
        raise CodecError(f"type {name} is not allowed")
    try:
        obj: Any = importlib.import_module(module_name)
        for part in parts:
            obj = getattr(obj, part)
    except (ImportError, AttributeError) as exc:
        raise CodecError(f"unknown type {name}") from exc
    # only a class defined at that place in the package (not one imported into it)
    if not isinstance(obj, type) or _type_name(obj) != name:
        raise CodecError(f"type {name} is not allowed")
    return obj


def _is_estimator(cls: type) -> bool:
    return any(k.__name__ == "BaseEstimator" for k in cls.__mro__) and hasattr(cls, "get_params")


class _Encoder:
    def __init__(self) -> None:
        self.arrays: dict[str, np.ndarray] = {}

    def _array(self, arr: np.ndarray) -> str:
        if arr.dtype.hasobject or arr.dtype.kind not in "biufcUS":
            raise CodecError(f"cannot store an array of dtype {arr.dtype}")
        key = f"a{len(self.arrays)}"
        self.arrays[key] = arr
        return key

    def node(self, value: Any) -> Any:
        if value is None or isinstance(value, (bool, str)):
            return value
        if isinstance(value, int):
            return value
        if isinstance(value, float):
            return value if math.isfinite(value) else {"$float": repr(value)}
        if isinstance(value, np.ndarray):
            return {"$array": self._array(value)}
        if isinstance(value, np.generic):
            return {"$scalar": self._array(np.asarray(value))}
        if type(value).__module__.startswith("torch") and type(value).__name__ == "Tensor":
            return {"$tensor": self._array(value.detach().cpu().numpy())}
        if isinstance(value, list):
            return [self.node(v) for v in value]
        if isinstance(value, tuple):
            return {"$tuple": [self.node(v) for v in value]}
        if isinstance(value, dict):
            return {"$dict": [[self.node(k), self.node(v)] for k, v in value.items()]}
        return self.obj(value)

    def obj(self, value: Any) -> Any:
        cls = type(value)
        name = _type_name(cls)
        if _resolve_or_none(name) is not cls:
            raise CodecError(f"cannot store an object of type {name}")
        if hasattr(cls, "to_state") and hasattr(cls, "from_state"):
            kind, state = "state", value.to_state()
        elif dataclasses.is_dataclass(value):
            kind = "fields"
            state = {f.name: getattr(value, f.name) for f in dataclasses.fields(value) if f.init}
        elif _is_estimator(cls):
            kind = "estimator"
            fitted = {
                k: v for k, v in vars(value).items() if k.endswith("_") and not k.startswith("_")
            }
            state = {"params": value.get_params(deep=False), "fitted": fitted}
        else:
            raise CodecError(f"cannot store an object of type {name}")
        return {"$object": name, "kind": kind, "state": self.node(state)}


def _resolve_or_none(name: str) -> type | None:
    try:
        return _resolve(name)
    except CodecError:
        return None


def encode(value: Any) -> tuple[Any, dict[str, np.ndarray]]:
    """``(tree, arrays)`` of ``value``: a JSON-able tree and the arrays it refers to.

    Raises:
        CodecError: ``value`` holds something that cannot be stored.
    """
    enc = _Encoder()
    try:
        return enc.node(value), enc.arrays
    except RecursionError:  # a cycle, or nesting deeper than any stored value needs
        raise CodecError("cannot store a value nested this deeply (a cycle?)") from None


def decode(tree: Any, arrays: dict[str, np.ndarray]) -> Any:
    """The value :func:`encode` gave ``(tree, arrays)`` for.

    Raises:
        CodecError: The data is malformed, names a type that is not allowed, or does not
            rebuild (a constructor's checks fail).
    """
    try:
        return _decode(tree, arrays)
    except CodecError:
        raise
    except (TypeError, ValueError, KeyError, AttributeError, IndexError, RecursionError) as exc:
        raise CodecError(f"stored value does not decode: {type(exc).__name__}: {exc}") from exc


def _get_array(arrays: dict[str, np.ndarray], key: Any) -> np.ndarray:
    if not isinstance(key, str) or key not in arrays:
        raise CodecError(f"missing array {key!r}")
    return arrays[key]


def _decode(node: Any, arrays: dict[str, np.ndarray]) -> Any:
    if node is None or isinstance(node, (bool, int, float, str)):
        return node
    if isinstance(node, list):
        return [_decode(v, arrays) for v in node]
    if not isinstance(node, dict) or len(node) == 0:
        raise CodecError("malformed stored value")
    if "$float" in node:
        text = node["$float"]
        if text not in ("nan", "inf", "-inf"):
            raise CodecError(f"bad float {text!r}")
        return float(text)
    if "$array" in node:
        return _get_array(arrays, node["$array"])
    if "$scalar" in node:
        return _get_array(arrays, node["$scalar"])[()]
    if "$tensor" in node:
        import torch

        return torch.from_numpy(np.array(_get_array(arrays, node["$tensor"]), copy=True))
    if "$tuple" in node:
        return tuple(_decode(v, arrays) for v in node["$tuple"])
    if "$dict" in node:
        out = {}
        for pair in node["$dict"]:
            if not isinstance(pair, list) or len(pair) != 2:
                raise CodecError("malformed stored mapping")
            key = _decode(pair[0], arrays)
            if not isinstance(key, (str, int, float, bool, tuple)) and key is not None:
                raise CodecError("malformed stored mapping key")
            out[key] = _decode(pair[1], arrays)
        return out
    if "$object" in node:
        cls = _resolve(node["$object"])
        kind, state = node.get("kind"), _decode(node.get("state"), arrays)
        if not isinstance(state, dict):
            raise CodecError("malformed stored object")
        if kind == "state" and hasattr(cls, "from_state"):
            return cls.from_state(state)
        if kind == "fields" and dataclasses.is_dataclass(cls):
            return cls(**state)
        if kind == "estimator" and _is_estimator(cls):
            params, fitted = state.get("params"), state.get("fitted")
            if not isinstance(params, dict) or not isinstance(fitted, dict):
                raise CodecError("malformed stored estimator")
            obj = cls(**params)
            for k, v in fitted.items():
                if not (isinstance(k, str) and k.endswith("_") and not k.startswith("_")):
                    raise CodecError(f"bad fitted attribute {k!r}")
                setattr(obj, k, v)
            return obj
        raise CodecError(f"cannot rebuild {node['$object']} as {kind!r}")
    raise CodecError("malformed stored value")
