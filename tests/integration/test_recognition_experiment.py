"""The Simulation I experiments: fig06_recognition and recognition_sensitivity.

The engine (goalbayes.recognition) is tested in tests/unit/test_recognition.py; these tests
check the studies built on it: determinism, seed dependence, the common random numbers
shared by the two experiments, and their configs.
"""

from __future__ import annotations

import dataclasses
import importlib
import tomllib

import numpy as np
import pytest

from goalbayes.experiments import fig06_recognition as fig06
from goalbayes.experiments import recognition_sensitivity as sens
from goalbayes.recognition import FEATURES
from goalbayes.workflow import ConfigError, config_from_mapping

TINY = dict(
    duration=8.0,
    transient=2.0,
    replicates=2,
    lags=5,
    max_components=2,
    spectrum_window=1.0,
)


def test_experiment_is_deterministic_and_seed_dependent():
    cfg = fig06.Config(**TINY, windows=(0.1, 1.0), neighborhood=10)
    a = fig06.run_replicates(cfg)
    b = fig06.run_replicates(cfg)
    c = fig06.run_replicates(cfg.replace(seed=cfg.seed + 1))
    for f in FEATURES:
        np.testing.assert_array_equal(a["per_class"][f], b["per_class"][f])
        np.testing.assert_array_equal(a["windows"][f], b["windows"][f])
    assert any(
        not np.array_equal(a["per_class"][f], c["per_class"][f]) for f in ("energy", "angle")
    )
    assert a["per_class"]["energy"].shape == (2, 2)
    # the sensitivity cell at the default setting is the main run's first replicate
    scfg = sens.Config(
        **{**TINY, "replicates": 1},
        seed=cfg.seed,
        noise_values=(cfg.noise_std,),
        neighbors_values=(cfg.n_neighbors,),
        variants=(),
    )
    res = sens.run_sensitivity(scfg)
    (cell,) = res["grid"]
    assert cell["mean"] == pytest.approx(a["per_class"]["pointwise_dimension"][0].mean())
    assert res["variants"][0]["variant"] == "default"
    assert res["variants"][0]["mean"] == pytest.approx(cell["mean"])


def test_neighbor_average_by_hand():
    pts = np.array([[0.0], [1.0], [10.0], [11.5]])
    vals = np.array([1.0, 3.0, 5.0, 9.0])
    np.testing.assert_allclose(fig06.neighbor_average(pts, vals, 2), [2.0, 2.0, 7.0, 7.0])
    np.testing.assert_allclose(fig06.neighbor_average(pts, vals, 10), [4.5] * 4)


def test_variants_are_toml_tables():
    text = """
    [[variants]]
    lags = 10
    common_units = false
    noise_std = 1

    [[variants]]
    scale = "none"
    """
    cfg = config_from_mapping(sens.Config, tomllib.loads(text))
    assert cfg.variants == (
        sens.Variant(lags=10, common_units=False, noise_std=1.0),
        sens.Variant(scale="none"),
    )
    assert cfg.variants[0].label == "noise_std=1.0,lags=10,common_units=false"
    assert cfg.settings(cfg.variants[1])["scale"] == "none"
    for bad in ({"K": 3}, {"lags": 0}, {"lags": "x"}, {"common_units": "maybe"}):
        with pytest.raises(ConfigError, match="variants|lags|common_units"):
            config_from_mapping(sens.Config, {"variants": [bad]})


@pytest.mark.parametrize(
    "change, match",
    [
        ({"scale": "mad"}, "scale"),
        ({"n_neighbors": 0}, "n_neighbors"),
        ({"noise_std": -1.0}, "noise_std"),
        ({"replicates": 0}, "replicates"),
        ({"windows": ()}, "windows"),
        ({"windows": (0.001,)}, "at least one step"),
        ({"backend": "gpu"}, "backend"),
        ({"transient": 60.0}, "transient"),
        ({"spectrum_window": 0.01}, "spectrum_window"),
    ],
)
def test_config_rejects_bad_values(change, match):
    with pytest.raises(ConfigError, match=match):
        fig06.Config(**change)


@pytest.mark.parametrize(
    "change, match",
    [
        ({"replicates": 0}, "replicates"),
        ({"neighbors_values": ()}, "sensitivity"),
        ({"noise_values": (-1.0,)}, "noise_values"),
        ({"variants": (sens.Variant(lags=0),)}, "variants"),
    ],
)
def test_sensitivity_config_rejects_bad_values(change, match):
    with pytest.raises(ConfigError, match=match):
        sens.Config(**change)


def test_config_defaults_and_smoke():
    cfg = fig06.Config()
    assert cfg.replicates >= 20 and cfg.duration == 60.0 and cfg.transient == 10.0
    smoke = cfg.smoke()
    assert dataclasses.replace(smoke) == smoke and smoke.replicates < cfg.replicates
    s = sens.Config()
    assert {0.3, 1.0, 3.0} <= set(s.noise_values) and {5, 10, 20} <= set(s.neighbors_values)
    assert s.smoke().replicates < s.replicates


@pytest.mark.slow
def test_default_setting_meets_the_paper_bar_on_two_replicates():
    # Full-length actions, the default method, 2 replicates (the default seed): the bar of the
    # issue with a margin of 2 points for the small number of replicates.
    cfg = fig06.Config(replicates=2, windows=(1.0,))
    res = fig06.run_replicates(cfg)
    acc = {f: a.mean() for f, a in res["per_class"].items()}
    assert acc["energy"] >= 0.90
    assert acc["pointwise_dimension"] >= 0.88
    assert abs(acc["pointwise_dimension"] - acc["energy"]) <= 0.07
    assert max(acc[f] for f in FEATURES[:5]) <= 0.67


def test_method_is_the_shared_configuration_with_k_and_lags_overridden():
    from goalbayes.studies.recognition import METHOD, RecognitionConfig
    from goalbayes.symbols import DEFAULT, MethodConfig
    from goalbayes.workflow.rundir import method_record

    cfg = fig06.Config()
    method = cfg.method()
    assert isinstance(method, MethodConfig) and method == METHOD
    assert method == DEFAULT.replace(n_neighbors=3, embedding_lags=20)
    changed = {k for k, v in method.to_dict().items() if DEFAULT.to_dict()[k] != v}
    assert changed <= {"n_neighbors", "embedding_lags"}
    assert method_record(cfg) == method.to_dict()
    # the shared package's record of the exception says the same
    exceptions = getattr(importlib.import_module("goalbayes.symbols.method"), "EXCEPTIONS", {})
    if "recognition" in exceptions:
        assert exceptions["recognition"].method == METHOD
    # the config's own values flow into the record; the sensitivity study's dict is unchanged
    other = RecognitionConfig(n_neighbors=5, lags=10, scale="none").method()
    assert (other.n_neighbors, other.embedding_lags, other.scale) == (5, 10, None)
    assert sens.Config().method_settings() == {
        "noise_std": 0.3,
        "n_neighbors": 3,
        "lags": 20,
        "theiler": 0,
        "scale": "rms",
        "common_units": True,
    }
