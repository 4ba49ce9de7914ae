"""The Body protocol (goalbayes.sim.protocol): a toy body and the pendulum satisfy it, broken
ones do not."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import pytest
import torch

from goalbayes.sim import EnergyController, Pendulum, simulate, trial_generator
from goalbayes.sim.protocol import Body, PendulumBody, check_body


@dataclass
class ToyRun:
    """A run of the toy body: ``x`` is ``(*batch, T)``."""

    x: torch.Tensor


@dataclass(frozen=True)
class ToyController:
    goal: Any


class ToyBody:
    """A point on a line relaxing toward ``goal`` with noise, stopped at a wall at x = 1."""

    goal_name = "target"
    dt = 0.1

    def default_goals(self) -> torch.Tensor:
        return torch.linspace(0.0, 2.0, 5, dtype=torch.float64)

    def is_infeasible(self, goal: Any) -> torch.Tensor:
        return torch.as_tensor(goal, dtype=torch.float64) > 1.0

    def controller(self, goal: Any) -> ToyController:
        return ToyController(torch.as_tensor(goal, dtype=torch.float64))

    def simulate(self, controller, *, duration, num_trials, seed, first_trial=0, drop=0.0):
        steps = int(round(duration / self.dt))
        noise = torch.stack(
            [
                torch.randn(
                    steps, generator=trial_generator(seed, first_trial + j), dtype=torch.float64
                )
                for j in range(num_trials)
            ]
        )  # (n, T): common random numbers across goals
        goal = controller.goal
        g = goal.reshape(-1, 1) if goal.ndim else goal
        x = torch.zeros(*((goal.shape[0],) if goal.ndim else ()), num_trials, dtype=torch.float64)
        out = []
        for t in range(steps):
            x = torch.clamp(x + self.dt * (g - x) + 0.05 * noise[:, t], max=1.0)
            out.append(x)
        run = torch.stack(out, dim=-1)
        start = int(round(drop / self.dt))
        return ToyRun(run[..., start:])

    def positions(self, traj: ToyRun) -> torch.Tensor:
        return traj.x[..., None]


def test_toy_body_satisfies_the_protocol():
    body = ToyBody()
    assert isinstance(body, Body)
    check_body(body)
    run = body.simulate(body.controller(body.default_goals()), duration=1.0, num_trials=3, seed=0)
    assert body.positions(run).shape == (5, 3, 10, 1)
    assert torch.equal(
        body.is_infeasible(body.default_goals()), torch.tensor([0, 0, 0, 1, 1]).bool()
    )


def test_missing_member_is_not_a_body():
    class Partial:
        goal_name = "g"
        dt = 0.1

    assert not isinstance(Partial(), Body)
    with pytest.raises(TypeError, match="missing default_goals"):
        check_body(Partial())


def test_check_body_catches_batch_dependence_and_bad_grids():
    class NotInvariant(ToyBody):
        def simulate(self, controller, *, duration, num_trials, seed, first_trial=0, drop=0.0):
            run = super().simulate(
                controller, duration=duration, num_trials=num_trials, seed=seed + first_trial
            )
            return run

    with pytest.raises(ValueError, match="batch-invariant"):
        check_body(NotInvariant())

    class Decreasing(ToyBody):
        def default_goals(self) -> torch.Tensor:
            return torch.tensor([1.0, 0.0], dtype=torch.float64)

    with pytest.raises(ValueError, match="increasing"):
        check_body(Decreasing())

    class FloatFlags(ToyBody):
        def is_infeasible(self, goal):
            return torch.as_tensor(goal, dtype=torch.float64)

    with pytest.raises(ValueError, match="is_infeasible"):
        check_body(FloatFlags())


# ----------------------------------------------------------------------------- the pendulum
def test_pendulum_body_satisfies_the_protocol_with_the_same_numbers():
    body = PendulumBody(Pendulum(theta_min=math.pi / 8), backend="eager")
    assert isinstance(body, Body) and body.goal_name == "G" and body.dt == 0.01
    check_body(body)
    goals = body.default_goals()
    assert goals.shape == (19,) and float(goals[-1]) == pytest.approx(0.9)
    # goals strictly inside the barrier |G| < pi/8 are infeasible (0, ..., 0.35)
    assert torch.equal(body.is_infeasible(goals), goals < math.pi / 8)
    # Seed 3, 2 goals x 2 trials of 3 s, 1 s dropped: bit-identical to simulate() + drop.
    ctrl = body.controller(torch.tensor([0.0, 0.5]))
    got = body.simulate(ctrl, duration=3.0, num_trials=2, seed=3, drop=1.0)
    ref = simulate(
        body.pendulum,
        EnergyController(torch.tensor([0.0, 0.5])),
        duration=3.0,
        num_trials=2,
        seed=3,
        backend="eager",
    ).drop(1.0)
    assert torch.equal(got.theta, ref.theta) and torch.equal(body.positions(got), ref.positions())


@pytest.mark.parametrize(
    ("kwargs", "name"),
    [
        ({"dt": 0.0}, "dt"),
        ({"gain": -1.0}, "gain"),
        ({"backend": "gpu"}, "backend"),
        ({"pendulum": "p"}, "pendulum"),
        ({"goal_grid": (0.5, 0.1, 5)}, "goal_grid"),
    ],
)
def test_pendulum_body_rejects_bad_parameters(kwargs, name):
    with pytest.raises(ValueError, match=name):
        PendulumBody(**kwargs)


def test_the_worked_example_in_the_module_docstring_is_a_body():
    import textwrap

    import goalbayes.sim.protocol as protocol

    doc = protocol.__doc__
    code = textwrap.dedent(
        doc[doc.index("    class Slider:") : doc.index("    check_body(Slider())")]
    )
    namespace = {"torch": torch, "trial_generator": trial_generator}
    exec(code, namespace)  # the example as printed
    check_body(namespace["Slider"]())
