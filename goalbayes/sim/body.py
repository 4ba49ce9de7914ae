"""The body and its torque laws: frozen, self-validating parameter dataclasses.

A :class:`Pendulum` holds the physical parameters of the single-link pendulum and its
barrier (docs/science.md §3); an :class:`EnergyController` or a :class:`ZeroController`
the torque law that drives it. Every parameter may be a float or a 1-D tensor of length
``B`` (a batch of bodies or goals simulated in one call). Units: kilograms, metres,
seconds and radians throughout.
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping
from dataclasses import dataclass, fields
from typing import Any

import numpy as np
import torch

__all__ = [
    "DTYPE",
    "Controller",
    "EnergyController",
    "Param",
    "Pendulum",
    "ZeroController",
]

Param = float | torch.Tensor
DTYPE = torch.float64


def _as_param(
    name: str,
    value: Any,
    *,
    low: float | None = None,
    high: float | None = None,
    low_open: bool = False,
    high_open: bool = False,
    expected: str,
) -> Param:
    """Validate a scalar or 1-D parameter; return a float or a 1-D float64 tensor."""
    if isinstance(value, bool):
        raise ValueError(f"{name} must be a number ({expected}), got a bool")
    if isinstance(value, (int, float, np.floating, np.integer)):
        arr = torch.tensor(float(value), dtype=DTYPE)
    else:
        try:
            arr = torch.as_tensor(
                np.asarray(value, dtype=np.float64)
                if not isinstance(value, torch.Tensor)
                else value
            ).to(DTYPE)
        except (TypeError, ValueError, RuntimeError) as exc:
            raise ValueError(f"{name} must be a number or a 1-D tensor ({expected})") from exc
    if arr.ndim > 1:
        raise ValueError(
            f"{name} must be a scalar or a 1-D tensor of length B, got shape {tuple(arr.shape)}"
        )
    if arr.ndim == 1 and arr.numel() == 0:
        raise ValueError(f"{name} must not be empty")
    if not torch.isfinite(arr).all():
        raise ValueError(f"{name} must be finite ({expected}), got {value!r}")
    if low is not None:
        bad = (arr <= low) if low_open else (arr < low)
        if bad.any():
            raise ValueError(f"{name} must be {expected}, got {value!r}")
    if high is not None:
        bad = (arr >= high) if high_open else (arr > high)
        if bad.any():
            raise ValueError(f"{name} must be {expected}, got {value!r}")
    return float(arr) if arr.ndim == 0 else arr.detach().clone()


def _param_to_json(value: Param) -> float | list[float]:
    return value.tolist() if isinstance(value, torch.Tensor) else float(value)


def _params_from_json(data: Mapping[str, Any]) -> dict[str, Any]:
    """Keyword arguments of a ``to_dict`` mapping (lists become 1-D tensors)."""
    return {
        k: (torch.tensor(v, dtype=DTYPE) if isinstance(v, list) else v)
        for k, v in data.items()
        if k != "type"
    }


def _batch_size(named: Mapping[str, Param]) -> int | None:
    """The common length B of the 1-D parameters, or None when all are scalars."""
    size: int | None = None
    first = ""
    for name, value in named.items():
        if isinstance(value, torch.Tensor):
            n = int(value.shape[0])
            if size is None:
                size, first = n, name
            elif n != size:
                raise ValueError(
                    f"{name} has batch length {n} but {first} has {size}: every 1-D "
                    "parameter must have the same length B"
                )
    return size


class _ParamsMixin:
    """Equality, JSON and batch helpers shared by the body and the controllers."""

    def to_dict(self) -> dict[str, Any]:
        out: dict[str, Any] = {"type": type(self).__name__}
        for f in fields(self):  # type: ignore[arg-type]
            out[f.name] = _param_to_json(getattr(self, f.name))
        return out

    def __eq__(self, other: object) -> bool:
        return type(self) is type(other) and self.to_dict() == other.to_dict()  # type: ignore[attr-defined]

    def __hash__(self) -> int:
        return hash(json.dumps(self.to_dict(), sort_keys=True))

    @property
    def batch_size(self) -> int | None:
        """Length B of the batched (1-D) parameters, None when every parameter is scalar."""
        return _batch_size({f.name: getattr(self, f.name) for f in fields(self)})  # type: ignore[arg-type]

    def pick(self, b: int) -> Any:
        """The unbatched copy at grid point ``b`` (scalar parameters are kept)."""
        kw = {}
        for f in fields(self):  # type: ignore[arg-type]
            v = getattr(self, f.name)
            kw[f.name] = float(v[b]) if isinstance(v, torch.Tensor) else v
        return type(self)(**kw)


@dataclass(frozen=True, eq=False)
class Pendulum(_ParamsMixin):
    """Physical parameters of a pendulum; each may be a float or a 1-D tensor of length B.

    Args:
        mass: Point mass ``m > 0`` (kg).
        length: Link length ``l > 0`` (m).
        gravity: Gravitational acceleration ``g >= 0`` (m/s^2); the paper uses 9.8.
        theta_min: Half-width of the infeasible region around the top, in ``[0, pi)``;
            0 means no barrier. The paper's swing-up-no-hit task uses ``pi / 8``.
        noise_std: Standard deviation ``sigma >= 0`` of the per-step torque noise (N m).

    Raises:
        ValueError: naming the parameter, when a value is non-finite, out of range, of
            rank > 1, or when 1-D parameters disagree in length.
    """

    mass: Param = 1.0
    length: Param = 1.0
    gravity: Param = 9.8
    theta_min: Param = 0.0
    noise_std: Param = 1.0

    def __post_init__(self) -> None:
        checks = {
            "mass": dict(low=0.0, low_open=True, expected="> 0"),
            "length": dict(low=0.0, low_open=True, expected="> 0"),
            "gravity": dict(low=0.0, expected=">= 0"),
            "theta_min": dict(low=0.0, high=math.pi, high_open=True, expected="in [0, pi)"),
            "noise_std": dict(low=0.0, expected=">= 0"),
        }
        for name, kw in checks.items():
            object.__setattr__(self, name, _as_param(name, getattr(self, name), **kw))
        _ = self.batch_size  # validates matching lengths

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> Pendulum:
        """The body of a :meth:`to_dict` mapping."""
        return cls(**_params_from_json(data))

    def replace(self, **changes: Any) -> Pendulum:
        """A copy with some parameters changed (validated again)."""
        kw = {f.name: getattr(self, f.name) for f in fields(self)}
        kw.update(changes)
        return Pendulum(**kw)


class Controller(_ParamsMixin):
    """A state-feedback torque law ``f(theta, omega)``; the simulator fuses each known law
    into its step, so subclasses are frozen parameter dataclasses."""

    @staticmethod
    def from_dict(data: Mapping[str, Any]) -> Controller:
        """The controller of a :meth:`to_dict` mapping (its ``type`` names the class)."""
        kind = data.get("type")
        if kind == "EnergyController":
            return EnergyController(**_params_from_json(data))
        if kind == "ZeroController":
            return ZeroController()
        raise ValueError(f"unknown controller type {kind!r}")


@dataclass(frozen=True, eq=False)
class EnergyController(Controller):
    """Energy-based swing-up controller ``f_G = -gain * (E - E(G, 0)) * omega`` (paper eq. 2.3).

    Args:
        goal: Goal angle ``G`` (rad), a float or a 1-D tensor of length B. The target
            energy ``E(G, 0) = m g l (cos G - 1)`` is that of rest at angle ``G``.
        gain: Non-negative gain ``k`` (s); the paper uses 1.
    """

    goal: Param = 0.0
    gain: Param = 1.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "goal", _as_param("goal", self.goal, expected="a finite angle"))
        object.__setattr__(self, "gain", _as_param("gain", self.gain, low=0.0, expected=">= 0"))
        _ = self.batch_size


@dataclass(frozen=True, eq=False)
class ZeroController(Controller):
    """No control input: the free (possibly noisy) pendulum."""
