"""Simulated runs of the two-link arm: :class:`ArmTrajectory` and its ``.npz`` file format.

The trajectory reaches its body only through the body's ``forward_kinematics``, ``energy``,
``to_dict`` and ``dt``; the body class that :meth:`ArmTrajectory.load` rebuilds is looked
up by name among the classes registered with :func:`register_body` (the arm module
registers :class:`~goalbayes.sim.arm.TwoLinkArm`), so this module does not import it.
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, ClassVar

import torch

from goalbayes.sim.arm_control import ReachController
from goalbayes.sim.trajectory import TrajectoryBase, onsets, read_npz

__all__ = ["ArmTrajectory", "register_body"]

DTYPE = torch.float64
_BODIES: dict[str, Any] = {}


def register_body(cls: type) -> type:
    """Class decorator: make ``cls`` (with ``from_dict``) loadable by :meth:`ArmTrajectory.load`."""
    _BODIES[cls.__name__] = cls
    return cls


@dataclass(frozen=True, eq=False)
class ArmTrajectory(TrajectoryBase):
    """Simulated states of one call to :func:`goalbayes.sim.simulate` of a
    :class:`~goalbayes.sim.TwoLinkArm`.

    Shapes: ``batch = (B, num_trials)`` for a batched goal and ``(num_trials,)`` otherwise;
    ``steps`` samples in time.

    Attributes:
        time: ``(steps,)`` sample times (s) since the start of the run.
        q: ``(*batch, steps, 2)`` joint angles ``(q1, q2)`` (rad).
        qd: ``(*batch, steps, 2)`` joint velocities (rad/s).
        contact: ``(*batch, steps)`` True where the step ended with the hand stopped at the
            wall.
        offset: ``(num_trials,)`` each trial's phase, as the reference time (s) at sample 0
            of the run: the reference at sample ``t`` is evaluated at ``time[t] + offset``.
        arm: The body simulated.
        controller: The :class:`ReachController` used, or None (free arm).
        meta: Seed, first trial and duration of the call.
    """

    time: torch.Tensor
    q: torch.Tensor
    qd: torch.Tensor
    contact: torch.Tensor
    offset: torch.Tensor
    arm: Any
    controller: ReachController | None
    meta: dict[str, Any] = field(default_factory=dict)

    SAMPLES: ClassVar[dict[str, int]] = {"q": 1, "qd": 1, "contact": 0}
    PER_TRIAL: ClassVar[tuple[str, ...]] = ("offset",)

    @property
    def dt(self) -> float:
        """The arm's time step (s)."""
        return float(self.arm.dt)

    # -- derived ----------------------------------------------------------------------
    def positions(self) -> torch.Tensor:
        """``(*batch, steps, 4)`` coordinates ``(hand x, hand y, elbow x, elbow y)`` (m)."""
        return self.arm.forward_kinematics(self.q)

    def hand(self) -> torch.Tensor:
        """``(*batch, steps, 2)`` hand position (m)."""
        return self.positions()[..., :2]

    def energy(self) -> torch.Tensor:
        """``(*batch, steps)`` mechanical energy ``0.5 q'^T M q' + V`` (J)."""
        return self.arm.energy(self.q, self.qd)

    @property
    def hits(self) -> torch.Tensor:
        """``(*batch,)`` number of wall contacts (a contact step not preceded by one)."""
        return onsets(self.contact)

    @property
    def reaches(self) -> torch.Tensor:
        """``(num_trials,)`` reference turnarounds at the target within the recorded times.

        The reference is at the target at ``time + offset = period (k + 1/2)``; 0 for the
        free arm.
        """
        if self.controller is None:
            return torch.zeros(self.offset.shape, dtype=torch.long)
        p = self.controller.period
        lo = (self.time[0] + self.offset) / p - 0.5
        hi = (self.time[-1] + self.offset) / p - 0.5
        return (torch.floor(hi) - torch.ceil(lo) + 1).clamp(min=0).long()

    @property
    def contact_reaches(self) -> torch.Tensor:
        """``(*batch,)`` reach cycles with at least one wall contact.

        Cycle ``k`` holds the samples whose reference time ``time + offset`` lies in
        ``[k period, (k + 1) period)`` (its turnaround at the target is in the middle). A hand
        pressed on the wall may leave it and touch it again within one reach; this counts the
        reach once where :attr:`hits` counts every touch. 0 for the free arm.
        """
        if self.controller is None:
            return torch.zeros(self.batch_shape, dtype=torch.long)
        t = self.time[None, :] + self.offset[:, None]  # (n, steps)
        cycle = torch.floor(t / self.controller.period).long().expand(self.contact.shape)
        first = cycle[..., :1]
        k = cycle - first  # 0, 1, ... within each trial
        width = int(k.max()) + 1
        touched = torch.zeros(*self.batch_shape, width, dtype=torch.long)
        touched.scatter_add_(-1, k, self.contact.long())
        return (touched > 0).sum(-1)

    def reference(self) -> tuple[torch.Tensor, torch.Tensor]:
        """The controller's joint reference and its velocity, each shaped like ``q``."""
        if self.controller is None:
            raise ValueError("the free arm (controller None) has no reference")
        t = self.time[None, :] + self.offset[:, None]  # (n, steps)
        q_ref, qd_ref = self.controller.reference(self.arm, t)
        return q_ref.expand_as(self.q), qd_ref.expand_as(self.qd)

    def _reduced(self, row: int) -> dict[str, Any]:
        if self.controller is None:
            return {}
        return {"controller": self.controller.replace(goal=float(self.controller.goal[row]))}

    # -- I/O --------------------------------------------------------------------------
    def _header(self) -> dict[str, Any]:
        return {
            "arm": self.arm.to_dict(),
            "controller": None if self.controller is None else self.controller.to_dict(),
            "meta": self.meta,
        }

    @classmethod
    def load(cls, path: str | os.PathLike) -> ArmTrajectory:
        """Read a file written by :meth:`save`.

        Raises:
            ValueError: one line naming the file, for an unreadable archive, a missing
                array or a header that is not valid JSON or names an unregistered body.
        """
        path = Path(path)
        data = read_npz(path, (*_ARRAYS, "header"), what="arm trajectory file")
        try:
            header = json.loads(str(data["header"]))
            kind = header["arm"].get("type")
            if kind not in _BODIES:
                raise ValueError(f"unknown body type {kind!r}")
            arm = _BODIES[kind].from_dict(header["arm"])
            controller = ReachController.from_dict(header["controller"])
        except (json.JSONDecodeError, KeyError, TypeError, AttributeError, ValueError) as exc:
            raise ValueError(f"{path}: invalid header ({' '.join(str(exc).split())})") from None
        return cls(
            **{k: torch.from_numpy(data[k]) for k in _ARRAYS},
            arm=arm,
            controller=controller,
            meta=header.get("meta", {}),
        )


_ARRAYS = ("time", "q", "qd", "contact", "offset")
