"""Run scaffolding: seeds, atomic files, configs, manifests (goalbayes.workflow)."""

from __future__ import annotations

import dataclasses
import json

import pytest

from goalbayes.workflow import (
    ConfigError,
    ExperimentConfig,
    RunDir,
    atomic_write_json,
    child_seed,
    config_from_mapping,
    execute,
    load_config,
    numpy_rng,
)


@dataclasses.dataclass(frozen=True)
class Cfg(ExperimentConfig):
    n: int = 3
    scale: float = 1.0
    name: str = "x"
    grid: tuple[float, ...] = (0.0, 0.5)
    flag: bool = False

    def validate(self):
        super().validate()
        if self.n < 1:
            raise ConfigError(f"n must be >= 1, got {self.n}")


def test_child_seeds_are_stable_and_distinct():
    assert child_seed(1, "a", 2) == child_seed(1, "a", 2)
    seeds = {child_seed(1, "a", i) for i in range(100)} | {child_seed(2, "a", 0)}
    assert len(seeds) == 101
    assert child_seed(0, "ab") != child_seed(0, "a", "b")
    assert numpy_rng(5, "x").normal() == numpy_rng(5, "x").normal()
    assert 0 <= child_seed(123, "z") < 2**63


def test_config_validation_names_the_key():
    assert config_from_mapping(Cfg, {"n": 2, "scale": 2}).scale == 2.0  # int -> float
    assert config_from_mapping(Cfg, {"grid": [0.1, 0.2]}).grid == (0.1, 0.2)
    with pytest.raises(ConfigError, match="nope"):
        config_from_mapping(Cfg, {"nope": 1})
    with pytest.raises(ConfigError, match="n must be of type int"):
        config_from_mapping(Cfg, {"n": "3"})
    with pytest.raises(ConfigError, match="flag"):
        config_from_mapping(Cfg, {"flag": 1})
    with pytest.raises(ConfigError, match="grid"):
        config_from_mapping(Cfg, {"grid": ["a"]})
    with pytest.raises(ConfigError, match="n must be >= 1"):
        config_from_mapping(Cfg, {"n": 0})
    with pytest.raises(ConfigError, match="seed"):
        Cfg(seed=-1)


def test_load_config_toml(tmp_path):
    path = tmp_path / "c.toml"
    path.write_text('n = 5\nname = "y"\ngrid = [0.0, 0.1]\n')
    cfg = load_config(Cfg, path)
    assert (cfg.n, cfg.name, cfg.grid) == (5, "y", (0.0, 0.1))
    path.write_text("n = [\n")
    with pytest.raises(ConfigError, match="not valid TOML"):
        load_config(Cfg, path)
    with pytest.raises(ConfigError, match="does not exist"):
        load_config(Cfg, tmp_path / "missing.toml")


def test_atomic_json_leaves_no_temporary_file(tmp_path):
    path = atomic_write_json(tmp_path / "a.json", {"x": float("nan"), "y": (1, 2)})
    assert json.loads(path.read_text()) == {"x": "nan", "y": [1, 2]}
    assert [p.name for p in tmp_path.iterdir()] == ["a.json"]

    with pytest.raises(TypeError):
        atomic_write_json(tmp_path / "b.json", {"bad": object()})
    assert [p.name for p in tmp_path.iterdir()] == ["a.json"]


def test_execute_writes_config_manifest_summary(tmp_path):
    def main(cfg, run: RunDir):
        run.write_text("table.md", "| a |\n")
        return {"value": cfg.n * 2}

    run, summary = execute("toy", main, Cfg(n=4, seed=9), tmp_path / "run")
    assert summary == {"value": 8}
    files = sorted(p.name for p in run.path.iterdir() if not p.name.startswith("."))
    assert files == ["config.json", "manifest.json", "summary.json", "table.md"]
    hidden = sorted(p.name for p in run.path.iterdir() if p.name.startswith("."))
    assert hidden == [".goalbayes-files", ".lock"]  # the ledger of the files it wrote
    cfg = json.loads((run / "config.json").read_text())
    assert cfg["experiment"] == "toy" and cfg["n"] == 4 and cfg["seed"] == 9
    man = json.loads((run / "manifest.json").read_text())
    assert man["seed"] == 9 and man["wall_time_s"] >= 0 and man["versions"]["torch"]
    assert "method" not in man  # the toy config declares no method()


@dataclasses.dataclass(frozen=True)
class MethodCfg(Cfg):
    k: int = 7

    def method(self):
        from goalbayes.symbols import DEFAULT

        return DEFAULT.replace(n_neighbors=self.k)


@dataclasses.dataclass(frozen=True)
class DictMethodCfg(Cfg):
    def method(self):  # a study's own settings dict is not a MethodConfig: not recorded
        return {"lags": 20}


def test_manifest_records_the_method_configuration(tmp_path):
    from goalbayes.symbols import DEFAULT, MethodConfig
    from goalbayes.workflow.rundir import method_record

    run, _ = execute("toy", lambda cfg, run: {}, MethodCfg(k=7), tmp_path / "run")
    man = json.loads((run / "manifest.json").read_text())
    assert man["method"] == DEFAULT.replace(n_neighbors=7).to_dict()
    assert MethodConfig.from_dict(man["method"]).n_neighbors == 7
    assert method_record(DictMethodCfg()) is None and method_record(Cfg()) is None
    run, _ = execute("toy", lambda cfg, run: {}, DictMethodCfg(), tmp_path / "other")
    assert "method" not in json.loads((run / "manifest.json").read_text())


def test_unwritable_run_directory(tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("")
    with pytest.raises(ConfigError, match="cannot create run directory"):
        RunDir(blocker / "sub")
