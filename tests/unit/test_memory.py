"""One memory probe for the package, in GiB everywhere."""

import goalbayes.dimension.resources as resources
import goalbayes.sim.simulator as simulator
import goalbayes.workflow.budget as budget
from goalbayes._memory import available_memory, gib


def test_one_probe_shared_by_the_simulator_the_mixture_and_the_budget(monkeypatch):
    assert budget.available_memory is available_memory is resources.available_memory
    assert simulator.available_memory is available_memory
    free = available_memory()
    assert isinstance(free, int) and free > 0
    monkeypatch.setattr(simulator, "available_memory", lambda: 10 * 2**30)
    assert simulator._memory_limit() == 5 * 2**30  # a simulation may take half of it


def test_sizes_are_said_in_gib():
    assert gib(1.5 * 2**30) == "1.5 GiB" and gib(2**40) == "1.02e+03 GiB"
