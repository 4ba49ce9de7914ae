"""Work and memory estimates of a config, checked before a run starts (issue 15)."""

from __future__ import annotations

import dataclasses
import math

import pytest

from goalbayes.workflow import ConfigError, ExperimentConfig
from goalbayes.workflow.budget import MAX_GOALS, Workload, check_budget, estimate
from goalbayes.workflow.files import atomic_write_text


@dataclasses.dataclass(frozen=True)
class Grid(ExperimentConfig):
    theta_min: float = math.pi / 8
    goal_step: float = 0.05
    goal_max: float = 0.9
    conditions: tuple[str, ...] = ("same", "mass4")
    num_actions: int = 20
    duration: float = 60.0
    transient: float = 10.0
    dt: float = 0.01
    max_components: int = 8


def test_estimate_of_the_paper_grid():
    work = estimate(Grid())
    assert (work.goals, work.cells, work.steps_per_trial) == (19, 38, 6001)
    assert work.simulated_steps == 6001 * 20 * 38 and work.samples == 5000
    assert check_budget(Grid()) == work


@pytest.mark.parametrize(
    "changes, needle",
    [
        ({"goal_step": 1e-10}, "use goal_step >="),
        ({"goal_step": 0.9 / (MAX_GOALS + 5)}, "goal grid of"),
        ({"dt": 1e-8}, "use dt >="),
        ({"max_components": 1000}, "use max_components <= 64"),
        ({"max_components": 60, "duration": 12.0}, "only 200 samples .* at most 6 mixture"),
        ({"goal_max": 0.2}, "below theta_min"),
        ({"goal_step": 0.0002, "num_actions": 100, "duration": 600.0}, "time steps"),
    ],
)
def test_what_cannot_fit_is_refused_with_what_would(changes, needle):
    with pytest.raises(ConfigError, match=needle) as info:
        check_budget(Grid(**changes))
    assert "\n" not in str(info.value)


def test_memory_limit_is_the_machines():
    with pytest.raises(ConfigError, match="GiB"):
        check_budget(Grid(), memory=1 << 20)


def test_a_config_may_declare_its_own_workload():
    @dataclasses.dataclass(frozen=True)
    class Own(ExperimentConfig):
        def workload(self) -> Workload:
            return Workload(goals=MAX_GOALS + 1)

    with pytest.raises(ConfigError):
        check_budget(Own())
    assert check_budget(ExperimentConfig()).simulated_steps == 0


def test_atomic_write_errors_name_the_destination_not_the_temporary(tmp_path):
    target = tmp_path / "out"
    target.mkdir()
    with pytest.raises(IsADirectoryError) as info:
        atomic_write_text(target, "x")
    assert info.value.filename == str(target) and ".goalbayes-tmp" not in str(info.value)
    assert not list(tmp_path.glob(".*"))
