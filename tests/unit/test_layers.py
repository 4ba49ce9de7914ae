"""The layers of docs/design.md §2 hold: import-linter's contracts of pyproject.toml.

import-linter reads a package from one folder, but ``goalbayes.models`` and
``goalbayes.experiments`` install from models/ and experiments/ (setuptools' package-dir). So
each check copies the sources into a temporary tree shaped as installed (goalbayes/models/,
goalbayes/experiments/) and runs ``lint-imports`` on it in a subprocess (about a second).
Every import counts, ``from goalbayes import experiments`` and imports inside functions
included; only imports by name string (``importlib.import_module``) are invisible.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import tomllib
from pathlib import Path

import importlinter  # noqa: F401  (the test extra installs it; a missing one fails here)
import pytest

ROOT = Path(__file__).resolve().parents[2]
PYPROJECT = ROOT / "pyproject.toml"
LINT = (
    "import sys; from importlinter.cli import lint_imports; "
    "sys.exit(lint_imports(config_filename=sys.argv[1], no_cache=True, no_logo=True))"
)
#: Violations of each contract, planted in a copy: (file, code).
PLANTED = {
    "goalbayes/sim/_planted.py": "from goalbayes import experiments\n",
    "goalbayes/symbols/_planted.py": "def f():\n    from goalbayes.workflow import config\n",
    "goalbayes/models/_planted.py": "import goalbayes.experiments.fig04_demonstrations\n",
    "goalbayes/experiments/fig04_demonstrations.py": "from goalbayes.experiments import sbc_goal\n",
}


def installed_tree(dest: Path) -> Path:
    """Copy the Python sources to ``dest`` as installed: goalbayes/{models,experiments}/."""
    only_py = shutil.ignore_patterns("__pycache__", "*.pyc", "*.toml", "*.md", "*.png")
    shutil.copytree(ROOT / "goalbayes", dest / "goalbayes", ignore=only_py)
    for folder in ("models", "experiments"):
        shutil.copytree(ROOT / folder, dest / "goalbayes" / folder, ignore=only_py)
    return dest


def start_lint(tree: Path) -> subprocess.Popen:
    env = {**os.environ, "PYTHONPATH": str(tree)}
    return subprocess.Popen(
        [sys.executable, "-c", LINT, str(PYPROJECT)],
        cwd=tree,
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
    )


@pytest.fixture(scope="module")
def lint_results(tmp_path_factory) -> dict[str, tuple[int, str]]:
    """``{"as_is" | "planted": (exit code, output)}``, both runs in parallel."""
    clean = installed_tree(tmp_path_factory.mktemp("layers_clean"))
    planted = installed_tree(tmp_path_factory.mktemp("layers_planted"))
    for name, code in PLANTED.items():
        path = planted / name
        path.write_text((path.read_text() if path.exists() else "") + code, encoding="utf-8")
    procs = {"as_is": start_lint(clean), "planted": start_lint(planted)}
    out = {}
    for key, proc in procs.items():
        text, _ = proc.communicate(timeout=120)
        out[key] = (proc.returncode, text)
    return out


def test_the_layers_hold(lint_results):
    code, text = lint_results["as_is"]
    assert code == 0 and "4 kept, 0 broken" in text, text


def test_a_planted_violation_of_each_contract_breaks_it(lint_results):
    code, text = lint_results["planted"]
    assert code != 0 and "0 kept, 4 broken" in text, text
    assert "goalbayes.sim._planted -> goalbayes.experiments" in text
    assert "goalbayes.symbols._planted -> goalbayes.workflow" in text


def test_the_engine_contract_lists_every_engine_module():
    config = tomllib.loads(PYPROJECT.read_text(encoding="utf-8"))["tool"]["importlinter"]
    engine = next(c for c in config["contracts"] if c["id"] == "engine")
    found = {
        f"goalbayes.{p.stem}"
        for p in (ROOT / "goalbayes").iterdir()
        if (p.suffix == ".py" and p.stem not in ("__init__", "cli"))
        or (p.is_dir() and (p / "__init__.py").is_file())
    }
    assert set(engine["source_modules"]) == found, "update [tool.importlinter] in pyproject"
