"""One copy of each small helper: the memory probe (GiB everywhere), the ``.npz`` reader,
the pass-rate interval."""

import numpy as np
import pytest

import goalbayes._files as files
import goalbayes.dimension.resources as resources
import goalbayes.sim.simulator as simulator
import goalbayes.sim.trajectory as trajectory
import goalbayes.workflow.budget as budget
import goalbayes.workflow.files as workflow_files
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


def test_one_npz_reader_for_trajectories_series_cache_and_cells(tmp_path):
    assert trajectory.read_npz is files.read_npz is workflow_files.read_npz
    path = tmp_path / "a.npz"
    path.write_bytes(files.npz_bytes({"a": np.arange(3), "b": np.zeros(2)}))
    assert set(files.read_npz(path)) == {"a", "b"}
    assert set(files.read_npz(path, ("a",))) == {"a"}
    with pytest.raises(ValueError, match=r"not a series file \(missing array\(s\) c; need a, c\)"):
        files.read_npz(path, ("a", "c"), what="series file")


def test_one_pass_rate_interval_is_scipys_wilson():
    from scipy.stats import binomtest

    from goalbayes.workflow.report import pass_rate_interval

    ci = binomtest(7, 9).proportion_ci(0.9, method="wilson")
    assert pass_rate_interval(7, 9, 0.9) == (ci.low, ci.high)
