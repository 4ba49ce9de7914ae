"""Experiment configs: frozen dataclasses checked on construction, read from and written to
TOML (docs/design.md §2).

An experiment's config subclasses :class:`ExperimentConfig`. Its fields are checked against
their type hints when it is built (``int`` -> ``float`` and ``list`` -> ``tuple`` coerced,
a mapping -> a nested frozen dataclass, e.g. one TOML ``[[variants]]`` table per element of
a ``tuple[Variant, ...]`` field), then against the constraints its classes declare
(``_parameter_constraints``), then by :meth:`~ExperimentConfig.validate` (the checks across
fields). Every failure is a one-line :class:`ConfigError` whose message names the key and
says what would work. A config's smoke variant is its classes' declared ``SMOKE`` values.

A field's one-line description (shown by ``goalbayes config``) is its
``dataclasses.field(metadata={"doc": ...})`` or, failing that, its entry in the class's
Google-style ``Attributes:`` docstring section (:mod:`goalbayes.workflow.fielddocs`).
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import math
import os
import tomllib
import types
import typing
from collections.abc import Mapping
from numbers import Integral, Real
from pathlib import Path
from typing import Any, ClassVar

import numpy as np

from goalbayes._files import read_text_file
from goalbayes._validation import interval, one_of, validate_params
from goalbayes.names import BACKENDS, DEFAULT_BACKEND
from goalbayes.workflow.fielddocs import field_docs
from goalbayes.workflow.files import to_jsonable

__all__ = [
    "MAX_GRID_POINTS",
    "MAX_SEED",
    "ArmDemonstrationConfig",
    "ConfigError",
    "DemonstrationConfig",
    "KEEP",
    "ExperimentConfig",
    "config_from_mapping",
    "config_hash",
    "field_docs",
    "load_config",
    "regular_grid",
    "toml_from_config",
]

#: Largest grid :func:`regular_grid` builds (a million points: 8 MB of goals, and far more
#: cells than any experiment can simulate on one machine).
MAX_GRID_POINTS = 1_000_000


#: Longest string a config value may hold (a path is at most 4096 bytes on Linux).
MAX_CONFIG_STRING = 4096
#: Largest seed (torch and NumPy take 64-bit signed seeds).
MAX_SEED = 2**63 - 1


class ConfigError(ValueError):
    """An invalid experiment configuration; the message names the key."""


class _Keep:
    def __repr__(self) -> str:
        return "KEEP"


#: A ``SMOKE`` value meaning "the full config's value": it cancels a base class's smoke
#: override of that field.
KEEP: Any = _Keep()


def config_hash(fields: Any, length: int = 16) -> str:
    """A stable hex digest of a mapping or config (canonical JSON of :func:`to_jsonable`:
    sorted keys, NumPy values and paths converted).

    Floats are hashed by their shortest round-trip repr, so ``0.1`` and ``0.1000001``
    differ, and JSON keeps ``1`` and ``1.0`` apart.

    Args:
        fields: A mapping, or an :class:`ExperimentConfig` (its fields).
        length: Hex digits kept.
    """
    data = fields.to_dict() if isinstance(fields, ExperimentConfig) else dict(fields)
    text = json.dumps(to_jsonable(data), sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(text.encode("utf-8")).hexdigest()[:length]


def regular_grid(step: float, maximum: float) -> np.ndarray:
    """The grid ``0, step, 2 step, ...`` up to ``maximum`` (inclusive, to rounding).

    Values are rounded to 10 decimals so that grids built from the same settings compare
    equal (the paper's goal grid is ``regular_grid(0.05, 0.9)``: 19 points).

    Args:
        step: Spacing (> 0).
        maximum: Last value (>= 0).

    Returns:
        ``(n,)`` float64 grid.

    Raises:
        ValueError: Bad step or maximum, or more than :data:`MAX_GRID_POINTS` points
            (checked before anything is allocated).
    """
    if not (step > 0 and maximum >= 0 and math.isfinite(step) and math.isfinite(maximum)):
        raise ValueError(f"need step > 0 and maximum >= 0, got step={step}, maximum={maximum}")
    n = int(math.floor(maximum / step + 1e-9)) + 1
    if n > MAX_GRID_POINTS:
        raise ValueError(
            f"a grid of step {step:g} up to {maximum:g} has {n:,} points, more than "
            f"{MAX_GRID_POINTS:,}; use a step of at least {maximum / (MAX_GRID_POINTS - 1):.3g}"
        )
    return np.round(np.arange(n) * step, 10)


# --------------------------------------------------------------------------- type checks
def _is_dataclass_type(tp: Any) -> bool:
    return isinstance(tp, type) and dataclasses.is_dataclass(tp)


def _build_dataclass(tp: type, value: Mapping[str, Any], where: str) -> Any:
    names = {f.name for f in dataclasses.fields(tp) if f.init}
    unknown = sorted(set(map(str, value)) - names)
    if unknown:
        raise ConfigError(
            f"unknown key(s) {', '.join(unknown)} in {where}; "
            f"known keys: {', '.join(sorted(names))}"
        )
    try:
        return tp(**dict(value))
    except (TypeError, ValueError) as exc:  # ConfigError included
        raise ConfigError(f"{where}: {exc}") from None


def _type_ok(value: Any, tp: Any, where: str = "") -> tuple[bool, Any]:
    """Check (and mildly coerce: int -> float, list -> tuple, mapping -> dataclass) a value
    against a type hint."""
    origin = typing.get_origin(tp)
    if tp is Any:
        return True, value
    if origin in (typing.Union, types.UnionType):
        for arg in typing.get_args(tp):
            ok, v = _type_ok(value, arg, where)
            if ok:
                return True, v
        return False, value
    if tp is type(None):
        return value is None, value
    if tp is bool:
        return isinstance(value, bool), value
    if tp is int:
        return isinstance(value, int) and not isinstance(value, bool), value
    if tp is float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            return False, value
        return True, float(value)
    if tp is str:
        return isinstance(value, str), value
    if _is_dataclass_type(tp):
        if isinstance(value, tp):
            return True, value
        if isinstance(value, Mapping):
            return True, _build_dataclass(tp, value, where or tp.__name__)
        return False, value
    if origin is tuple:
        if not isinstance(value, (list, tuple)):
            return False, value
        args = typing.get_args(tp)
        if len(args) == 2 and args[1] is Ellipsis:
            args = (args[0],) * len(value)
        elif len(args) != len(value):
            return False, value
        out = []
        for i, (v, a) in enumerate(zip(value, args, strict=True)):
            ok, vv = _type_ok(v, a, f"{where}[{i}]")
            if not ok:
                return False, value
            out.append(vv)
        return True, tuple(out)
    if isinstance(tp, type):
        return isinstance(value, tp), value
    return True, value


def _type_name(tp: Any) -> str:
    return getattr(tp, "__name__", None) or str(tp).replace("typing.", "")


def check_types(cfg: Any) -> None:
    """Check (and coerce in place) the fields of a frozen dataclass against its hints.

    Raises:
        ConfigError: naming the first field whose value does not fit its type.
    """
    hints = typing.get_type_hints(type(cfg))
    for f in dataclasses.fields(cfg):
        value = getattr(cfg, f.name)
        ok, coerced = _type_ok(value, hints.get(f.name, Any), f.name)
        if not ok:
            raise ConfigError(
                f"{f.name} must be of type {_type_name(hints.get(f.name))}, got {value!r}"
            )
        if coerced is not value:
            object.__setattr__(cfg, f.name, coerced)


# --------------------------------------------------------------------------- configs
def _merged(cls: type, attribute: str) -> dict[str, Any]:
    """The ``attribute`` mappings of ``cls`` and its bases, the nearest class winning."""
    out: dict[str, Any] = {}
    for klass in reversed(cls.__mro__):
        out.update(klass.__dict__.get(attribute, {}))
    return out


@dataclasses.dataclass(frozen=True)
class ExperimentConfig:
    """Base of every experiment config: frozen, checked on construction.

    A subclass adds fields with defaults and declares, as class attributes (not fields):

    - ``_parameter_constraints``: field -> constraint (or a list of alternatives), as
      scikit-learn's estimators declare theirs (:mod:`goalbayes._validation`: ``interval``,
      ``one_of``, ``each``, ``subset_of``, ``None``, a type); checked on construction after
      the types, a subclass's entry replacing its bases' for the same field;
    - ``SMOKE``: field -> value of the seconds-long variant CI runs (:meth:`smoke`), merged
      over the bases the same way (:data:`KEEP` cancels a base's entry).

    Only checks that relate several fields go in :meth:`validate` (call
    ``super().validate()``).

    Attributes:
        seed: Root seed of every random draw of the run (>= 0).
    """

    _parameter_constraints: ClassVar[Mapping[str, Any]] = {
        "seed": interval(Integral, 0, MAX_SEED, closed="both"),
    }
    SMOKE: ClassVar[Mapping[str, Any]] = {}

    seed: int = 0

    def __post_init__(self) -> None:
        check_types(self)
        try:
            validate_params(self, self.constraints(), caller="")
        except ValueError as exc:
            raise ConfigError(str(exc)) from None
        self.validate()

    @classmethod
    def constraints(cls) -> dict[str, Any]:
        """The declared constraints of every field, the bases' included."""
        return _merged(cls, "_parameter_constraints")

    @classmethod
    def smoke_changes(cls) -> dict[str, Any]:
        """The fields :meth:`smoke` changes and their values, the bases' included."""
        return {k: v for k, v in _merged(cls, "SMOKE").items() if v is not KEEP}

    def validate(self) -> None:
        """Checks across fields; raise :class:`ConfigError` naming the key."""

    def smoke(self) -> ExperimentConfig:
        """The smoke variant of this config: its ``SMOKE`` values (unchanged if none)."""
        changes = self.smoke_changes()
        return dataclasses.replace(self, **changes) if changes else self

    def replace(self, **changes: Any) -> ExperimentConfig:
        """A copy with ``changes`` applied (checked again)."""
        return dataclasses.replace(self, **changes)

    def to_dict(self) -> dict[str, Any]:
        """The fields as a JSON-able dict (nested dataclasses as dicts)."""
        return to_jsonable(self)


@dataclasses.dataclass(frozen=True)
class DemonstrationConfig(ExperimentConfig):
    """The demonstrator's body and the simulated demonstration, shared by the experiments
    that simulate one (docs/science.md §3).

    Attributes:
        theta_min: The demonstrator's bound on the swing angle (rad, in [0, pi)).
        noise_std: Standard deviation of the demonstrator's motor noise (>= 0).
        duration: Simulated seconds of each demonstration trial (> transient).
        transient: Seconds dropped at the start of each trial (>= 0).
        dt: Integration and sampling step (s, > 0).
        backend: Simulation backend: numba, eager or compiled.
    """

    _parameter_constraints: ClassVar[Mapping[str, Any]] = {
        "theta_min": interval(Real, 0, math.pi, closed="left"),
        "noise_std": interval(Real, 0, None, closed="left"),
        "transient": interval(Real, 0, None, closed="left"),
        "dt": interval(Real, 0, None, closed="neither"),
        "backend": one_of(*BACKENDS),
    }

    theta_min: float = math.pi / 8
    noise_std: float = 1.0
    duration: float = 60.0
    transient: float = 10.0
    dt: float = 0.01
    backend: str = DEFAULT_BACKEND

    def validate(self) -> None:
        super().validate()
        if self.duration <= self.transient:
            raise ConfigError(
                f"duration must exceed transient ({self.transient} s), got {self.duration}"
            )

    @property
    def goal_failed(self) -> float:
        """The goal of a goal-failed demonstration: ``G = 0`` (straight down)."""
        return 0.0

    @property
    def goal_achieved(self) -> float:
        """The goal of a goal-achieved demonstration: ``G = theta_min`` (the bound)."""
        return float(self.theta_min)

    def demo_body(self):
        """The demonstrator's :class:`~goalbayes.sim.Pendulum`."""
        from goalbayes.sim import Pendulum

        return Pendulum(theta_min=self.theta_min, noise_std=self.noise_std)

    def demonstration(
        self,
        goal: float,
        seed: int,
        *,
        num_trials: int = 1,
        duration: float | None = None,
        body: Any = None,
    ):
        """A simulated demonstration of ``goal``, its transient dropped.

        Args:
            goal: The energy controller's goal ``G`` (rad).
            seed: Seed of the motor noise (each experiment derives it by its own rule).
            num_trials: Independent trials.
            duration: Seconds per trial (default :attr:`duration`).
            body: The body (default :meth:`demo_body`).

        Returns:
            A :class:`~goalbayes.sim.Trajectory` of ``(num_trials, steps)`` samples.
        """
        from goalbayes.sim import EnergyController, simulate

        return simulate(
            self.demo_body() if body is None else body,
            EnergyController(float(goal)),
            duration=self.duration if duration is None else duration,
            dt=self.dt,
            num_trials=num_trials,
            seed=seed,
            backend=self.backend,
        ).drop(self.transient)


@dataclasses.dataclass(frozen=True)
class ArmDemonstrationConfig(ExperimentConfig):
    """The reaching arm's demonstration, shared by the arm experiments (goalbayes.sim.arm).

    Attributes:
        seed: Root seed of every random draw of the run (>= 0).
        wall_x: The wall (m); the goal-achieved target is at the wall.
        goal_failed: The goal-failed target (m), beyond the wall.
        noise_std: Standard deviation of the arm's motor noise (>= 0).
        duration: Simulated seconds of each demonstration (> transient).
        transient: Seconds dropped at the start of each demonstration (>= 0).
    """

    _parameter_constraints: ClassVar[Mapping[str, Any]] = {
        "noise_std": interval(Real, 0, None, closed="left"),
        "transient": interval(Real, 0, None, closed="left"),
    }

    seed: int = 10000
    wall_x: float = 0.4
    goal_failed: float = 0.5
    noise_std: float = 0.5
    duration: float = 60.0
    transient: float = 10.0

    def validate(self) -> None:
        super().validate()
        if not self.goal_failed > self.wall_x:
            raise ConfigError(
                f"goal_failed must be beyond wall_x ({self.wall_x} m), got {self.goal_failed}"
            )
        if self.transient >= self.duration:
            raise ConfigError(
                f"transient must be below duration ({self.duration} s), got {self.transient}"
            )

    @property
    def goal_achieved(self) -> float:
        """The goal-achieved target: at the wall."""
        return float(self.wall_x)


def config_from_mapping(cls: type[ExperimentConfig], data: Mapping[str, Any]) -> ExperimentConfig:
    """Build ``cls`` from a mapping; unknown keys, wrong types and bad values raise
    :class:`ConfigError` naming the key."""
    names = {f.name for f in dataclasses.fields(cls)}
    for key, value in data.items():
        if isinstance(value, str) and len(value) > MAX_CONFIG_STRING:
            raise ConfigError(
                f"{str(key)[:40]} is a string of {len(value):,} characters; a config value "
                f"holds at most {MAX_CONFIG_STRING:,} (a name or a path)"
            )
    unknown = sorted(set(data) - names)
    if unknown:
        raise ConfigError(
            f"unknown config key(s) {', '.join(unknown)} for {cls.__name__}; "
            f"known keys: {', '.join(sorted(names))}"
        )
    try:
        return cls(**dict(data))
    except ConfigError:
        raise
    except (TypeError, ValueError) as exc:
        raise ConfigError(str(exc)) from exc


def _read_text(path: Path, what: str) -> str:
    """A text file's contents (UTF-8, a leading BOM accepted) or a ConfigError naming it.

    Only a regular file of at most :data:`~goalbayes._files.MAX_TEXT_BYTES` is read: a named
    pipe, a device (``/dev/zero``), a symlink loop or a huge file is refused by name, never
    opened or read without bound.
    """
    try:
        data = read_text_file(path, what)
    except ValueError as exc:
        raise ConfigError(str(exc)) from None
    if data.startswith(b"\xef\xbb\xbf"):
        data = data[3:]
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise ConfigError(
            f"{what} {path} is not UTF-8 text (byte 0x{data[exc.start]:02x} at offset {exc.start})"
        ) from None
    if "\x00" in text:
        raise ConfigError(f"{what} {path} is binary, not text")
    return text


def load_config(cls: type[ExperimentConfig], path: str | os.PathLike) -> ExperimentConfig:
    """Read a TOML config file into ``cls`` (see :func:`config_from_mapping`).

    A UTF-8 byte-order mark is accepted; every failure (missing file, a directory, binary
    content, bad TOML, bad keys) is a one-line :class:`ConfigError` naming the file.
    """
    path = Path(path)
    text = _read_text(path, "config file")
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"config file {path} is not valid TOML: {exc}") from None
    except RecursionError:
        raise ConfigError(
            f"config file {path} nests tables or arrays too deeply; a config is a flat table "
            "with a few [sections]"
        ) from None
    try:
        return config_from_mapping(cls, data)
    except RecursionError:
        raise ConfigError(f"config file {path} nests values too deeply") from None


def _toml_value(value: Any) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        if not math.isfinite(value):
            return {"inf": "inf", "-inf": "-inf"}.get(repr(value), "nan")
        return repr(value)
    if isinstance(value, str):
        return json.dumps(value)
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(_toml_value(v) for v in value) + "]"
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        items = (
            f"{f.name} = {_toml_value(getattr(value, f.name))}"
            for f in dataclasses.fields(value)
            if getattr(value, f.name) is not None
        )
        return "{ " + ", ".join(items) + " }"
    raise ConfigError(f"cannot write {value!r} as TOML")


def _is_table_field(value: Any) -> bool:
    def is_dc(v: Any) -> bool:
        return dataclasses.is_dataclass(v) and not isinstance(v, type)

    return is_dc(value) or (
        isinstance(value, tuple) and bool(value) and all(is_dc(v) for v in value)
    )


def _table_lines(name: str, value: Any) -> list[str]:
    items = value if isinstance(value, tuple) else (value,)
    head = f"[[{name}]]" if isinstance(value, tuple) else f"[{name}]"
    lines: list[str] = []
    for item in items:
        lines += ["", head]
        for f in dataclasses.fields(item):
            v = getattr(item, f.name)
            if v is None:
                lines.append(f"# {f.name} = (unset)")
            else:
                lines.append(f"{f.name} = {_toml_value(v)}")
    return lines


def toml_from_config(config: ExperimentConfig, header: str = "", comments: bool = False) -> str:
    """The TOML text of a config, one ``key = value`` line per field (round-trips through
    :func:`load_config`). ``None`` fields are written as comments; a nested dataclass field
    as a ``[name]`` table and a tuple of them as ``[[name]]`` tables, after the scalars.

    Args:
        config: The config.
        header: Text put first, each line as a comment.
        comments: Put each field's one-line description (:func:`field_docs`) above it.
    """
    lines = [f"# {line}".rstrip() for line in header.splitlines()] if header else []
    docs = field_docs(type(config)) if comments else {}
    tables: list[str] = []
    for f in dataclasses.fields(config):
        value = getattr(config, f.name)
        if _is_table_field(value):
            if docs.get(f.name):
                tables += ["", f"# {docs[f.name]}"]
            tables += _table_lines(f.name, value)[1 if docs.get(f.name) else 0 :]
            continue
        if docs.get(f.name):
            lines.append(f"# {docs[f.name]}")
        if value is None:
            lines.append(f"# {f.name} = (unset)")
        else:
            lines.append(f"{f.name} = {_toml_value(value)}")
    return "\n".join(lines + tables) + "\n"
