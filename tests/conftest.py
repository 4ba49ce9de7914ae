"""Session fixtures shared by the test suite.

Every experiment's smoke run is computed at most once per session and shared:

- ``smoke_run(name)`` -> ``(RunDir, summary)``: the experiment's default config
  ``.smoke()``, serial executor, no cache, in ``<session tmp>/smoke/<name>/`` (the layout
  of ``goalbayes reproduce``: ``OUT/<name>/``);
- ``fig10_smoke``: ``smoke_run("fig10_completion")``;
- ``paper_smoke``: the folder holding the smoke runs of every paper figure (for
  report.md), after running them.

The run directories are shared: read them, never write into them (copy one with
``shutil.copytree`` to mutate it).

Under pytest-xdist (``make test`` runs ``-n auto --dist loadgroup``) session fixtures are
per worker, so every test that uses a smoke run is put in one ``xdist_group``: the smoke runs
are still computed once, on one worker, while the other workers take the rest of the suite.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

import pytest

SmokeRun = Callable[[str], tuple[Any, dict]]

#: Fixtures whose tests share one xdist worker (each smoke run is computed once per worker).
SMOKE_FIXTURES = frozenset({"smoke_root", "smoke_run", "fig10_smoke", "paper_smoke"})


def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    """Group the tests of the smoke runs on one xdist worker (no-op without xdist)."""
    for item in items:
        if SMOKE_FIXTURES & set(getattr(item, "fixturenames", ())):
            item.add_marker(pytest.mark.xdist_group("smoke"))


@pytest.fixture(scope="session")
def smoke_root(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The folder of the session's smoke runs, one sub-folder per experiment."""
    return tmp_path_factory.mktemp("smoke")


@pytest.fixture(scope="session")
def smoke_run(smoke_root: Path) -> SmokeRun:
    """``smoke_run(name) -> (RunDir, summary)``, computed once per session."""
    import goalbayes.experiments as experiments
    from goalbayes.workflow import execute

    done: dict[str, tuple[Any, dict]] = {}

    def run(name: str) -> tuple[Any, dict]:
        if name not in done:
            module = experiments.load(name)
            done[name] = execute(name, module.main, module.Config().smoke(), smoke_root / name)
        return done[name]

    return run


@pytest.fixture(scope="session")
def fig10_smoke(smoke_run: SmokeRun) -> tuple[Any, dict]:
    """The Fig. 10 smoke run ``(RunDir, summary)``."""
    return smoke_run("fig10_completion")


@pytest.fixture(scope="session")
def paper_smoke(smoke_run: SmokeRun, smoke_root: Path) -> Path:
    """The folder holding the smoke run of every paper figure (``OUT/<name>/``)."""
    import goalbayes.experiments as experiments

    for name in experiments.REPRODUCE:
        smoke_run(name)
    return smoke_root
