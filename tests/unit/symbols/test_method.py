"""The one frozen method configuration (goalbayes.symbols.method)."""

from __future__ import annotations

import dataclasses
import json
import math

import numpy as np
import pytest

from goalbayes.sim import EnergyController, Pendulum, simulate
from goalbayes.symbols import DEFAULT, TASK_SETTINGS, DoFLikelihood, MethodConfig
from goalbayes.symbols.method import EXCEPTIONS


def test_default_and_task_settings():
    # The shared configuration is the completion setting (held out: seeds 10000-10019).
    assert (DEFAULT.embedding_lags, DEFAULT.n_neighbors, DEFAULT.n_components) == (5, 20, "aic")
    assert (DEFAULT.max_components, DEFAULT.num_actions, DEFAULT.theiler) == (8, 20, 0)
    assert DEFAULT.autocorrelation_time is None and DEFAULT.pseudocount == 0.5
    assert DEFAULT.scale == "rms" and DEFAULT == TASK_SETTINGS["completion"]
    got = {k: (v.n_neighbors, v.embedding_lags) for k, v in TASK_SETTINGS.items()}
    assert got == {"recognition": (3, 20), "completion": (20, 5), "inference": (10, 5)}


def test_exceptions_name_their_differences_and_reasons():
    assert EXCEPTIONS["recognition"].differences() == {
        "embedding_lags": (5, 20),
        "n_neighbors": (20, 3),
    }
    assert "sbc_goal" not in EXCEPTIONS  # SBC runs infer_goal's default (issue 22)
    from goalbayes.studies.recognition import METHOD  # the record is what recognition runs

    assert EXCEPTIONS["recognition"].method == METHOD
    assert all(len(e.reason) > 40 and e.differences() for e in EXCEPTIONS.values())


def test_frozen_round_trip_and_replace():
    cfg = DEFAULT.replace(n_components="bic", autocorrelation_time="auto")
    assert cfg != DEFAULT and DEFAULT.n_components == "aic"
    with pytest.raises(dataclasses.FrozenInstanceError):
        cfg.n_neighbors = 3  # type: ignore[misc]
    d = cfg.to_dict()
    assert json.loads(json.dumps(d)) == d
    assert MethodConfig.from_dict(d) == cfg
    with pytest.raises(ValueError, match="unknown setting.*lag"):
        MethodConfig.from_dict({"lag": 5})
    est = cfg.mixture(random_state=3)
    assert est.get_params()["n_components"] == "bic"
    assert est.autocorrelation_time == "auto" and est.random_state == 3


@pytest.mark.parametrize(
    "change",
    [
        {"embedding_lags": 0},
        {"n_neighbors": True},
        {"n_components": "hqc"},
        {"n_components": 0},
        {"max_components": 0},
        {"autocorrelation_time": 0.5},
        {"n_init": 0},
        {"theiler": -1},
        {"scale": "mad"},
        {"pseudocount": 0.0},
        {"pseudocount": math.nan},
        {"num_actions": 0},
    ],
)
def test_invalid_settings_are_one_line_errors(change):
    name = next(iter(change))
    with pytest.raises(ValueError, match=f"MethodConfig: {name} must be") as info:
        MethodConfig(**change)
    assert "\n" not in str(info.value)


def test_likelihood_from_a_method_config():
    # The same demonstration (seed 7, 25 s) fitted from a MethodConfig and from the
    # equivalent arguments gives the same symbols and transition probabilities.
    demo = simulate(
        Pendulum(theta_min=math.pi / 8), EnergyController(0.0), duration=25.0, seed=7
    ).drop(5)
    cfg = MethodConfig(embedding_lags=5, n_neighbors=10, max_components=4, pseudocount=1.0)
    a = DoFLikelihood.fit(demo, method=cfg, random_state=0)
    b = DoFLikelihood.fit(demo, embedding_lags=5, n_neighbors=10, max_components=4, pseudocount=1.0)
    np.testing.assert_array_equal(a.joint, b.joint)
    assert a.embedding_lags == 5 and a.pseudocount == 1.0
    assert a.info["method"] == cfg.to_dict() and "method" not in b.info
