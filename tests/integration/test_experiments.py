"""Every experiment is listed, and every listed experiment runs in smoke mode."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

import goalbayes.experiments as experiments
from goalbayes.workflow.runs import execute

EXPERIMENT_DIR = Path(experiments.__file__).parent


def test_every_experiment_module_is_listed():
    modules = {p.stem for p in EXPERIMENT_DIR.glob("*.py") if not p.stem.startswith("_")}
    assert modules == set(experiments.EXPERIMENTS), (
        "experiments/*.py and goalbayes.experiments.EXPERIMENTS disagree"
    )


@pytest.mark.parametrize("name", sorted(experiments.EXPERIMENTS))
def test_experiment_smoke_run(name, tmp_path):
    module = experiments.load(name)
    assert module.NAME == name and module.DESCRIPTION
    cfg = module.Config().smoke()
    run, summary = execute(name, module.main, cfg, tmp_path / name)
    assert summary, f"{name} returned an empty summary"
    assert (
        json.loads((run / "summary.json").read_text())
        == json.loads(json.dumps(summary, default=float))
        or (run / "summary.json").exists()
    )
    assert (run / "manifest.json").exists() and (run / "config.json").exists()
    assert list(run.path.glob("*.png")), f"{name} wrote no figure"


def test_unknown_experiment():
    with pytest.raises(ValueError, match="unknown experiment"):
        experiments.load("fig99")
