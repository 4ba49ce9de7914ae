"""The reaching controller of the two-link arm (see :mod:`goalbayes.sim.arm`).

:class:`ReachController` is a joint-space PD tracker of a periodic minimum-jerk reference
between a home posture and a target at horizontal distance ``goal``; the reference needs the
arm only through its ``inverse_kinematics(x, y, name=...)`` method.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, fields
from typing import Any

import numpy as np
import torch

from goalbayes._validation import check_real

__all__ = ["ReachController", "min_jerk_cycle"]

DTYPE = torch.float64


def _as_goal(value: Any) -> float | torch.Tensor:
    if isinstance(value, bool):
        raise ValueError(f"ReachController: goal must be a number or a 1-D tensor; got {value!r}")
    try:
        g = torch.as_tensor(
            np.asarray(value, dtype=np.float64) if not isinstance(value, torch.Tensor) else value
        )
    except (TypeError, ValueError) as exc:
        raise ValueError(
            f"ReachController: goal must be a number or a 1-D tensor; got {value!r}"
        ) from exc
    g = g.to(DTYPE)
    if g.ndim > 1 or (g.ndim == 1 and g.numel() == 0):
        raise ValueError(
            f"ReachController: goal must be a scalar or a non-empty 1-D tensor; "
            f"got shape {tuple(g.shape)}"
        )
    if not bool(torch.isfinite(g).all()) or not bool((g > 0).all()):
        raise ValueError(f"ReachController: goal must be finite and > 0; got {value!r}")
    return float(g) if g.ndim == 0 else g.detach().clone()


@dataclass(frozen=True, eq=False)
class ReachController:
    """Periodic reaches to the target ``(goal, height)`` and back to ``(home, height)``.

    Args:
        goal: Target distance (m) along x, ``> 0``; a float or a ``(B,)`` tensor (batched).
        home: The home posture's hand x (m), ``> 0``.
        height: The hand's y at home and at the target (m).
        period: Duration (s) of one reach out and back, ``> 0``.
        frequency: Natural frequency ``wn`` (rad/s) of the joint tracking, ``> 0``.
        damping: Damping ratio ``zeta`` of the tracking, ``> 0``.

    The reference is ``q_ref(t) = q_home + (q_target - q_home) s(t)`` with
    ``s = 10 u^3 - 15 u^4 + 6 u^5`` (minimum jerk), ``u = 2 p`` going out and ``2 - 2 p``
    coming back, ``p = (t mod period) / period``. Home and target are reached through
    :meth:`TwoLinkArm.inverse_kinematics` (elbow branch ``0 < q2 < pi``).
    """

    goal: float | torch.Tensor = 0.5
    home: float = 0.1
    height: float = 0.25
    period: float = 2.0
    frequency: float = 10.0
    damping: float = 1.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "goal", _as_goal(self.goal))
        name = type(self).__name__
        object.__setattr__(
            self, "home", check_real("home", self.home, min=0.0, closed="neither", caller=name)
        )
        object.__setattr__(self, "height", check_real("height", self.height, caller=name))
        for key in ("period", "frequency", "damping"):
            v = check_real(key, getattr(self, key), min=0.0, closed="neither", caller=name)
            object.__setattr__(self, key, v)

    @property
    def batch_size(self) -> int | None:
        """``B`` for a batched goal, None for a scalar one."""
        return int(self.goal.shape[0]) if isinstance(self.goal, torch.Tensor) else None

    def replace(self, **changes: Any) -> ReachController:
        kw = {f.name: getattr(self, f.name) for f in fields(self)}
        kw.update(changes)
        return ReachController(**kw)

    def to_dict(self) -> dict[str, Any]:
        out: dict[str, Any] = {"type": type(self).__name__}
        for f in fields(self):
            v = getattr(self, f.name)
            out[f.name] = v.tolist() if isinstance(v, torch.Tensor) else v
        return out

    @classmethod
    def from_dict(cls, data: Mapping[str, Any] | None) -> ReachController | None:
        if data is None:
            return None
        kw = {
            k: (torch.tensor(v, dtype=DTYPE) if isinstance(v, list) else v)
            for k, v in data.items()
            if k != "type"
        }
        return cls(**kw)

    def __eq__(self, other: object) -> bool:
        return type(self) is type(other) and self.to_dict() == other.to_dict()  # type: ignore[attr-defined]

    def __hash__(self) -> int:
        return hash(repr(sorted(self.to_dict().items(), key=lambda kv: kv[0])))

    def endpoints(self, arm: Any) -> tuple[torch.Tensor, torch.Tensor]:
        """Joint angles of home ``(2,)`` and of the target(s) ``(*goal_shape, 2)``."""
        q_home = arm.inverse_kinematics(self.home, self.height, name="home")
        q_goal = arm.inverse_kinematics(self.goal, self.height, name="goal")
        return q_home, q_goal

    def reference(self, arm: Any, t: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """Joint reference and its velocity at times ``t``.

        Args:
            arm: The body (for the inverse kinematics).
            t: ``(...,)`` times (s).

        Returns:
            ``q_ref, q_ref'`` shaped ``(B, *t.shape, 2)`` (batched) or ``(*t.shape, 2)``.
        """
        q_home, q_goal = self.endpoints(arm)
        delta = q_goal - q_home
        if delta.ndim == 2:
            delta = delta.reshape(delta.shape[0], *([1] * t.ndim), 2)
        s, ds = min_jerk_cycle(t, self.period)
        return q_home + delta * s[..., None], delta * ds[..., None]


def min_jerk_cycle(t: torch.Tensor, period: float) -> tuple[torch.Tensor, torch.Tensor]:
    """The out-and-back minimum-jerk profile ``s(t)`` in ``[0, 1]`` and its derivative.

    Args:
        t: ``(...,)`` times (s).
        period: Cycle length (s); ``s = 1`` at ``t = period / 2 (mod period)``.

    Returns:
        ``s, s'`` shaped like ``t``.
    """
    p = torch.remainder(t, period) / period
    out = p < 0.5
    u = torch.where(out, 2.0 * p, 2.0 - 2.0 * p)
    du = torch.where(out, 2.0 / period, -2.0 / period)
    u2 = u * u
    s = u2 * u * (10.0 + u * (-15.0 + 6.0 * u))
    ds = 30.0 * u2 * (1.0 + u * (-2.0 + u)) * du
    return s, ds
