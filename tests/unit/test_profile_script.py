"""The stage grouping of benchmarks/profile_reproduce.py on a synthetic pstats table
(no experiment is run)."""

from __future__ import annotations

import pytest

from benchmarks.profile_reproduce import STAGES, compare, group_by_stage, module_of, stage_of

SITE = "/venv/lib/python3.11/site-packages"


def _key(path: str, func: str, line: int = 1) -> tuple[str, int, str]:
    return (path, line, func)


@pytest.fixture
def stats(tmp_path):
    """A call tree: runner -> experiment main -> {simulate, fit (EM), savefig, an import};
    numpy's sum called by both simulate (3 s) and the EM (1 s); a builtin write; a file
    read half by the import machinery, half by savefig."""
    from benchmarks import profile_reproduce as pr

    root = str(pr._ROOT)
    runner = _key(f"{root}/goalbayes/workflow/runner.py", "execute")
    main = _key(f"{root}/experiments/fig10_completion.py", "main")
    sim = _key(f"{root}/goalbayes/sim/simulator.py", "simulate_pendulum")
    em = _key(f"{root}/goalbayes/dimension/em.py", "fit_em")
    knn = _key(f"{SITE}/scipy/spatial/_kdtree.py", "query")
    savefig = _key(f"{SITE}/matplotlib/figure.py", "savefig")
    npsum = _key(f"{SITE}/numpy/_core/fromnumeric.py", "sum")
    write = _key("~", "<method 'write' of '_io.BufferedWriter' objects>", 0)
    load = _key(f"{SITE}/torch/__init__.py", "<module>")
    boot = _key("<frozen importlib._bootstrap>", "_call_with_frames_removed", 233)
    read = _key("~", "<method 'read' of '_io.BufferedReader' objects>", 0)
    table = {
        runner: (1, 1, 0.5, 20.0, {}),
        main: (1, 1, 0.5, 19.5, {runner: (1, 1, 0.5, 19.5)}),
        sim: (1, 1, 2.0, 5.0, {main: (1, 1, 2.0, 5.0)}),
        em: (1, 1, 4.0, 6.0, {main: (1, 1, 4.0, 6.0)}),
        knn: (2, 2, 1.0, 1.0, {em: (2, 2, 1.0, 1.0)}),
        npsum: (4, 4, 4.0, 4.0, {sim: (3, 3, 3.0, 3.0), em: (1, 1, 1.0, 1.0)}),
        savefig: (1, 1, 6.0, 8.0, {main: (1, 1, 6.0, 8.0)}),
        write: (1, 1, 2.0, 2.0, {savefig: (1, 1, 2.0, 2.0)}),
        boot: (1, 1, 0.25, 1.75, {main: (1, 1, 0.25, 1.75)}),
        load: (1, 1, 0.5, 1.0, {boot: (1, 1, 0.5, 1.0)}),
        read: (2, 2, 1.0, 1.0, {boot: (1, 1, 0.5, 0.5), savefig: (1, 1, 0.5, 0.5)}),
    }
    return table


def test_module_path_gives_the_stage():
    from benchmarks import profile_reproduce as pr

    root = str(pr._ROOT)
    assert module_of(f"{root}/experiments/fig06_recognition.py") == (
        "goalbayes.experiments.fig06_recognition"
    )
    assert module_of(f"{root}/models/goal_table.py") == "goalbayes.models.goal_table"
    assert module_of(f"{SITE}/sklearn/mixture/_base.py") == "sklearn.mixture._base"
    assert module_of(f"{root}/goalbayes/sim/__init__.py") == "goalbayes.sim"
    assert stage_of("goalbayes.sim.simulator") == "simulation"
    assert stage_of("goalbayes.sim.io") == "I/O"  # the longer prefix wins
    assert stage_of("goalbayes.simulation_notes") is None  # a prefix is a whole name
    assert stage_of("goalbayes.dimension.neighbors") == "embedding/neighbours"
    assert stage_of("goalbayes.dimension.em") == "mixture EM"
    assert stage_of("sklearn.mixture._gaussian_mixture") == "mixture EM"
    assert stage_of("goalbayes.models.goal_table") == "symbolisation/transitions"
    assert stage_of("goalbayes.models.goal") == "inference"
    assert stage_of("matplotlib.figure") == "plotting"
    assert stage_of("numba.core.dispatcher") == "numba JIT"
    assert stage_of("goalbayes.workflow.rundir") is None  # orchestration: its callers'
    assert stage_of("goalbayes.workflow.cache") == "I/O"
    assert stage_of("numpy._core.fromnumeric") is None  # inherits its callers'
    assert set(pr.STAGE_OF_MODULE.values()) <= set(STAGES)


def test_self_time_is_split_by_stage_and_callers(stats):
    out = group_by_stage(stats, top=3)
    s = out["stages"]
    # numpy's 4 s: 3 s from simulate, 1 s from the EM; the write's 2 s is I/O
    assert s["simulation"] == pytest.approx(2.0 + 3.0)
    assert s["mixture EM"] == pytest.approx(4.0 + 1.0)
    assert s["embedding/neighbours"] == pytest.approx(1.0)
    assert s["plotting"] == pytest.approx(6.0)
    # a file read is I/O, except the half of it that the import machinery did
    assert s["I/O"] == pytest.approx(2.0 + 0.5)
    assert s["import"] == pytest.approx(0.25 + 0.5 + 0.5)  # a module's body, its file read
    assert s["other"] == pytest.approx(1.0)  # runner and main: orchestration
    assert sum(s.values()) == pytest.approx(sum(v[2] for v in stats.values()))
    assert list(s) == [st for st in STAGES if st in s]  # print order
    # listed under its largest share, by cumulative time, at most `top` per stage
    sim_rows = [r["module"] for r in out["top"]["simulation"]]
    assert sim_rows == ["goalbayes.sim.simulator", "numpy._core.fromnumeric"]
    assert [r["cumtime_s"] for r in out["top"]["other"]] == [20.0, 19.5]


def test_compare_prints_the_ratio_to_a_baseline():
    def entry(wall, sim):
        return {"wall_s": wall, "cpu_s": wall / 2, "stages": {"simulation": sim, "I/O": 0.01}}

    old = {"experiments": {"fig10": entry(10.0, 4.0)}, "infer_goal": {"import_s": 1.0}}
    new = {
        "experiments": {"fig10": entry(15.0, 8.0), "fig11": entry(1.0, 1.0)},
        "infer_goal": {"cold": entry(2.0, 1.0)},
    }
    assert compare(new, old) == ["fig10: wall x1.50, CPU x1.50, simulation 8.00/4.00 s"]
