"""Parameter checks shared by the whole package (docs/design.md §2).

Two ways to check a parameter, both raising :class:`ValueError` with one line that names it:

- the scalar helpers :func:`check_int`, :func:`check_real`, :func:`check_bool` and
  :func:`check_choice`, for a single argument of a function;
- declared constraints, the way scikit-learn's estimators declare ``_parameter_constraints``:
  a dict mapping a parameter name to one constraint or a list of alternatives (any one
  satisfied is enough), checked by :func:`validate_params`. A frozen dataclass declares the
  dict as a class attribute and calls ``validate_params(self)`` in ``__post_init__``.

A constraint is whatever :func:`sklearn.utils._param_validation.make_constraint` accepts
(:class:`Interval`, :class:`StrOptions`, :class:`Options`, a type, ``None``, ``"boolean"``,
``"array-like"``, ``callable``, ...) and, unlike scikit-learn, an :class:`Interval` never
admits a ``bool`` and never admits NaN. The string ``"no_validation"`` skips a parameter.

The constraint classes are imported from scikit-learn on first access, so the scalar helpers
stay cheap to import. For declarations that must not import scikit-learn when their class is
defined (the experiment configs of :mod:`goalbayes.workflow.config`, read by the command
line), :func:`interval` declares an :class:`Interval` built on its first check, and
:func:`one_of`, :func:`each` and :func:`subset_of` declare a choice, a non-empty tuple of
values each satisfying a constraint, and a non-empty subset of choices.

Example:
    >>> from dataclasses import dataclass
    >>> from goalbayes._validation import Integral, Interval, validate_params
    >>> @dataclass(frozen=True)
    ... class Grid:
    ...     _parameter_constraints = {"n": Interval(Integral, 1, None, closed="left")}
    ...     n: int
    ...     def __post_init__(self):
    ...         validate_params(self)
    >>> Grid(0)
    Traceback (most recent call last):
    ...
    ValueError: Grid: n must be an int in the range [1, inf); got 0
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Iterable, Mapping
from numbers import Integral, Real
from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:
    from sklearn.utils._param_validation import Interval, Options, StrOptions

_SKLEARN_NAMES = ("Interval", "Options", "StrOptions")


def __getattr__(name: str):
    # scikit-learn's constraint classes load on first use, so that the scalar helpers (used
    # by the command line) do not pay for importing scikit-learn and SciPy.
    if name in _SKLEARN_NAMES:
        from sklearn.utils import _param_validation

        return getattr(_param_validation, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


__all__ = [
    "Integral",
    "Interval",
    "Options",
    "Real",
    "StrOptions",
    "as_float_array",
    "check_bool",
    "check_choice",
    "check_int",
    "check_real",
    "each",
    "interval",
    "one_of",
    "subset_of",
    "validate_params",
]

_CLOSED = ("both", "left", "right", "neither")
_REPR_MAX = 60


def _show(value: Any) -> str:
    """A short one-line ``repr`` of ``value`` for an error message."""
    text = repr(value).replace("\n", " ")
    return text if len(text) <= _REPR_MAX else text[: _REPR_MAX - 3] + "..."


def _prefix(caller: str | None) -> str:
    return f"{caller}: " if caller else ""


def check_int(
    name: str,
    value: Any,
    *,
    min: int | None = None,
    max: int | None = None,
    caller: str | None = None,
) -> int:
    """Check that ``value`` is an integer (not a bool) within ``[min, max]``.

    Args:
        name: Parameter name used in the message.
        value: The value to check; Python and NumPy integers are accepted.
        min: Smallest allowed value (inclusive), or None for no bound.
        max: Largest allowed value (inclusive), or None for no bound.
        caller: Optional owner named in front of the message (a class or function name).

    Returns:
        ``value`` as a Python ``int``.

    Raises:
        ValueError: If ``value`` is not an integer or lies outside the bounds.
    """
    if isinstance(value, bool) or not isinstance(value, numbers.Integral):
        raise ValueError(f"{_prefix(caller)}{name} must be an integer; got {_show(value)}")
    value = int(value)
    if (min is not None and value < min) or (max is not None and value > max):
        low = "-inf" if min is None else str(min)
        high = "inf" if max is None else str(max)
        raise ValueError(
            f"{_prefix(caller)}{name} must be an integer in [{low}, {high}]; got {value}"
        )
    return value


def check_real(
    name: str,
    value: Any,
    *,
    min: float | None = None,
    max: float | None = None,
    closed: str = "both",
    caller: str | None = None,
) -> float:
    """Check that ``value`` is a finite real number (not a bool) within the given bounds.

    Args:
        name: Parameter name used in the message.
        value: The value to check; Python/NumPy integers and floats are accepted.
        min: Lower bound, or None for none.
        max: Upper bound, or None for none.
        closed: Which bounds are inclusive: ``"both"``, ``"left"``, ``"right"`` or
            ``"neither"``.
        caller: Optional owner named in front of the message.

    Returns:
        ``value`` as a Python ``float``.

    Raises:
        ValueError: If ``value`` is not a finite real or lies outside the bounds.
    """
    if closed not in _CLOSED:
        raise ValueError(f"closed must be one of {_CLOSED}; got {closed!r}")
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise ValueError(f"{_prefix(caller)}{name} must be a real number; got {_show(value)}")
    value = float(value)
    if not math.isfinite(value):
        raise ValueError(f"{_prefix(caller)}{name} must be finite; got {value}")
    left_in = closed in ("both", "left")
    right_in = closed in ("both", "right")
    too_low = min is not None and (value < min if left_in else value <= min)
    too_high = max is not None and (value > max if right_in else value >= max)
    if too_low or too_high:
        low = "-inf" if min is None else repr(float(min))
        high = "inf" if max is None else repr(float(max))
        bracket = ("[" if left_in and min is not None else "(") + f"{low}, {high}"
        bracket += "]" if right_in and max is not None else ")"
        raise ValueError(f"{_prefix(caller)}{name} must be in {bracket}; got {value!r}")
    return value


def check_bool(name: str, value: Any, *, caller: str | None = None) -> bool:
    """Check that ``value`` is a bool (Python or NumPy).

    Args:
        name: Parameter name used in the message.
        value: The value to check.
        caller: Optional owner named in front of the message.

    Returns:
        ``value`` as a Python ``bool``.

    Raises:
        ValueError: If ``value`` is not a bool.
    """
    if isinstance(value, bool) or isinstance(value, np.bool_):
        return bool(value)
    raise ValueError(f"{_prefix(caller)}{name} must be true or false; got {_show(value)}")


def check_choice(name: str, value: Any, options: Iterable[Any], *, caller: str | None = None):
    """Check that ``value`` is one of ``options``.

    Args:
        name: Parameter name used in the message.
        value: The value to check.
        options: The allowed values.
        caller: Optional owner named in front of the message.

    Returns:
        ``value`` unchanged.

    Raises:
        ValueError: If ``value`` is not among ``options``.
    """
    options = tuple(options)
    try:
        ok = value in options
    except TypeError:  # an unhashable or incomparable value
        ok = False
    if not ok:
        shown = ", ".join(repr(o) for o in options)
        raise ValueError(f"{_prefix(caller)}{name} must be one of {shown}; got {_show(value)}")
    return value


# --------------------------------------------------------------------------- declarations
class _Declared:
    """Base of the constraints declared here; :meth:`built` is what gets checked."""

    def built(self) -> Any:
        return self

    def is_satisfied_by(self, value: Any) -> bool:
        raise NotImplementedError

    def __str__(self) -> str:
        raise NotImplementedError


class _LazyInterval(_Declared):
    """A scikit-learn :class:`Interval`, built on its first check."""

    def __init__(self, kind: type, left: float | None, right: float | None, closed: str):
        if closed not in _CLOSED:
            raise ValueError(f"closed must be one of {_CLOSED}; got {closed!r}")
        self._args = (kind, left, right, closed)
        self._interval: Any = None

    def built(self) -> Any:
        if self._interval is None:
            from sklearn.utils._param_validation import Interval

            kind, left, right, closed = self._args
            self._interval = Interval(kind, left, right, closed=closed)
        return self._interval

    def __str__(self) -> str:
        return str(self.built())


class _OneOf(_Declared):
    def __init__(self, values: tuple[Any, ...]):
        self.values = values

    def is_satisfied_by(self, value: Any) -> bool:
        try:
            return any(value == v and type(value) is type(v) for v in self.values)
        except TypeError:
            return False

    def __str__(self) -> str:
        return "one of " + ", ".join(repr(v) for v in self.values)


class _Each(_Declared):
    def __init__(self, constraint: Any, allow_empty: bool):
        self.constraint = constraint
        self.allow_empty = allow_empty

    def is_satisfied_by(self, value: Any) -> bool:
        if not isinstance(value, tuple) or not (value or self.allow_empty):
            return False
        inner = _made(self.constraint)
        return all(_satisfied(inner, v) for v in value)

    def __str__(self) -> str:
        kind = "a list" if self.allow_empty else "a non-empty list"
        return f"{kind}, each {_made(self.constraint)}"


class _SubsetOf(_Declared):
    def __init__(self, values: tuple[Any, ...]):
        self.values = values

    def is_satisfied_by(self, value: Any) -> bool:
        if not isinstance(value, tuple) or not value:
            return False
        return all(_OneOf(self.values).is_satisfied_by(v) for v in value)

    def __str__(self) -> str:
        return "a non-empty list of values among " + ", ".join(repr(v) for v in self.values)


def interval(
    kind: type, left: float | None, right: float | None, *, closed: str = "both"
) -> _Declared:
    """Declare ``Interval(kind, left, right, closed=closed)`` without importing scikit-learn
    until it is first checked (``kind``: :class:`numbers.Integral` or :class:`numbers.Real`)."""
    return _LazyInterval(kind, left, right, closed)


def one_of(*values: Any) -> _Declared:
    """Declare a choice among ``values`` (same type and value)."""
    return _OneOf(tuple(values))


def each(constraint: Any, *, allow_empty: bool = False) -> _Declared:
    """Declare a tuple (non-empty unless ``allow_empty``) whose every element satisfies
    ``constraint``."""
    return _Each(constraint, allow_empty)


def subset_of(*values: Any) -> _Declared:
    """Declare a non-empty tuple of choices among ``values`` (repeats allowed)."""
    return _SubsetOf(tuple(values))


def _made(constraint: Any) -> Any:
    """The checkable form of one declared constraint."""
    if isinstance(constraint, _Declared):
        return constraint.built()
    from sklearn.utils._param_validation import make_constraint

    return make_constraint(constraint)


def _satisfied(constraint: Any, value: Any) -> bool:
    """Whether ``value`` satisfies one sklearn constraint object (bools and NaN excluded
    from intervals)."""
    from sklearn.utils._param_validation import Interval

    if isinstance(constraint, Interval):
        if isinstance(value, bool) or isinstance(value, np.bool_):
            return False
        if isinstance(value, numbers.Real) and math.isnan(value):
            return False
    return bool(constraint.is_satisfied_by(value))


def _describe(constraints: list[Any]) -> str:
    parts = [str(c) for c in constraints]
    if len(parts) == 1:
        return parts[0]
    return ", ".join(parts[:-1]) + " or " + parts[-1]


def validate_params(
    obj_or_dict: Any,
    constraints: Mapping[str, Any] | None = None,
    *,
    caller: str | None = None,
) -> None:
    """Check parameters against declared constraints.

    Args:
        obj_or_dict: A mapping of parameter name -> value, or an object whose attributes are
            the parameters (a dataclass instance, say).
        constraints: Mapping of parameter name -> constraint or list of alternative
            constraints (see the module docstring). Defaults to the object's class attribute
            ``_parameter_constraints``. Names missing from ``obj_or_dict`` are skipped.
        caller: Name put in front of the message; defaults to the object's class name
            (nothing for a mapping).

    Raises:
        ValueError: The first parameter that satisfies none of its constraints, in one line:
            ``"<caller>: <name> must be <constraint>; got <value>"``.
    """
    is_mapping = isinstance(obj_or_dict, Mapping)
    if constraints is None:
        constraints = getattr(obj_or_dict, "_parameter_constraints", None)
        if constraints is None:
            raise ValueError("validate_params needs constraints or a _parameter_constraints")
    if caller is None and not is_mapping:
        caller = type(obj_or_dict).__name__
    for name, allowed in constraints.items():
        if allowed == "no_validation":
            continue
        if is_mapping:
            if name not in obj_or_dict:
                continue
            value = obj_or_dict[name]
        else:
            if not hasattr(obj_or_dict, name):
                continue
            value = getattr(obj_or_dict, name)
        alternatives = allowed if isinstance(allowed, list) else [allowed]
        made = [_made(c) for c in alternatives]
        if any(_satisfied(c, value) for c in made):
            continue
        visible = [c for c in made if not getattr(c, "hidden", False)] or made
        raise ValueError(
            f"{_prefix(caller)}{name} must be {_describe(visible)}; got {_show(value)}"
        )


def as_float_array(x: Any, name: str, *, min_ndim: int = 0, shape: str = "") -> Any:
    """``x`` (numpy, torch, nested lists) as a finite float64 numpy array.

    Args:
        x: The array-like.
        name: Name used in error messages.
        min_ndim: Minimal rank.
        shape: How the expected shape reads in the rank error, e.g. ``"(..., N, D)"``.

    Returns:
        The float64 array (a view when no conversion is needed).

    Raises:
        ValueError: one line, if ``x`` is not numeric, has rank below ``min_ndim``, or
            contains NaN or inf.
    """
    import numpy as np

    if hasattr(x, "detach") and hasattr(x, "cpu"):  # a torch tensor, without importing torch
        x = x.detach().cpu().numpy()
    try:
        arr = np.asarray(x, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name} must be a numeric array, got {type(x).__name__}") from exc
    if arr.ndim < min_ndim:
        expected = (
            f"shape {shape} with rank >= {min_ndim}"
            if shape
            else f"at least {min_ndim} dimension(s)"
        )
        raise ValueError(f"{name} must have {expected}, got shape {arr.shape}")
    if not np.isfinite(arr).all():
        raise ValueError(f"{name} contains NaN or inf")
    return arr
