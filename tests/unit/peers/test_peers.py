"""The simulation-based-inference peers (goalbayes.peers): summaries against known
values, same seed same numbers, the cache round trip, one-line errors, and (slow) the side
answer of a trained NPE and ABC against the truth."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
import torch

pytest.importorskip("sbi")

from goalbayes import peers  # noqa: E402
from goalbayes.peers import PeerSettings  # noqa: E402
from goalbayes.peers.summaries import SUMMARY_NAMES, fixed_summary  # noqa: E402
from goalbayes.sim import EnergyController, Pendulum, simulate  # noqa: E402

TINY = PeerSettings(transient=2.0, max_num_epochs=2, hidden_features=8, training_batch_size=16)


@pytest.fixture(scope="module")
def demo():
    body = Pendulum(theta_min=math.pi / 8, noise_std=1.0)
    return simulate(body, EnergyController(0.0), duration=14.0, dt=0.01, seed=1, num_trials=1).drop(
        2.0
    )


def test_fixed_summary_of_a_known_swing():
    # a swing about the bottom (pi) of amplitude 0.5 rad at 0.5 Hz: turning points at depth
    # pi - 0.5, two per period (1 per second, 60 per minute), no barrier hit at pi/8
    dt, t = 0.01, np.arange(0, 60, 0.01)
    theta = np.pi + 0.5 * np.sin(2 * np.pi * 0.5 * t)
    s = dict(zip(SUMMARY_NAMES, fixed_summary(theta, dt, math.pi / 8)[0], strict=True))
    assert s["hits_per_minute"] == 0
    assert abs(s["turns_per_minute"] - 60) <= 2
    assert abs(s["turn_depth_mean"] - (np.pi - 0.5)) < 0.01
    assert abs(s["peak_frequency"] - 0.5) < 0.05
    assert s["near_barrier_fraction"] == 0


def test_fixed_summary_counts_barrier_hits():
    # the same swing about the top: turning points at depth 0.1 < pi/8: every one a hit
    t = np.arange(0, 60, 0.01)
    theta = 0.4 + 0.3 * np.sin(2 * np.pi * 0.5 * t)  # turning points at 0.1 and 0.7
    s = dict(zip(SUMMARY_NAMES, fixed_summary(theta, 0.01, math.pi / 8)[0], strict=True))
    assert abs(s["hits_per_minute"] - 30) <= 2 and abs(s["turns_per_minute"] - 60) <= 2


@pytest.mark.parametrize("method", ["npe", "abc"])
def test_same_seed_same_numbers(demo, method, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)  # sbi's default tracker would write ./sbi-logs
    state = torch.random.get_rng_state()
    kw = dict(num_simulations=40, seed=3, settings=TINY)
    a = peers.infer(demo, method, **kw)
    peers._MEMO.clear()  # retrain, not the memoised network
    b = peers.infer(demo, method, **kw)
    assert np.array_equal(a.weights, b.weights)
    assert torch.equal(torch.random.get_rng_state(), state)  # caller's generator untouched
    assert -1e-12 <= a.prob_infeasible() <= 1 + 1e-12 and a.settings["model"] == method
    assert a.summary().shape[0] == 1
    assert not list(tmp_path.iterdir())  # training wrote no file


def test_training_runs_on_one_thread_and_restores_the_callers_count():
    """The peers' sums run in one order whatever the process (a pool worker has one
    intra-op thread, the main process one per core): NPE's posterior otherwise moved in its
    7th digit between a serial and a pooled reproduce. The caller's count comes back, also
    after an error."""
    from goalbayes.peers._core import seeded

    before = torch.get_num_threads()
    torch.set_num_threads(2)
    try:
        with seeded(0):
            assert torch.get_num_threads() == 1
        assert torch.get_num_threads() == 2
        with pytest.raises(RuntimeError, match="inside"), seeded(0):
            raise RuntimeError("inside")
        assert torch.get_num_threads() == 2
    finally:
        torch.set_num_threads(before)


def test_trained_weights_round_trip_through_the_cache(demo, tmp_path: Path):
    from goalbayes.workflow.cache import Cache

    cache = Cache(tmp_path)
    kw = dict(num_simulations=40, seed=4, settings=TINY, cache=cache)
    peers._MEMO.clear()
    a = peers.infer(demo, "npe", **kw)
    peers._MEMO.clear()
    b = peers.infer(demo, "npe", **kw)
    assert cache.misses == {"peers": 1} and cache.hits == {"peers": 1}
    assert b.settings["cache_hit"] and list((tmp_path / "peers").glob("*.npz"))
    # a trained network vs one rebuilt from stored float32 arrays: equal to float32 precision
    np.testing.assert_allclose(a.weights, b.weights, rtol=1e-5, atol=1e-9)


def test_to_inference_data_and_grid(demo):
    post = peers.infer(demo, "abc", num_simulations=40, seed=5, settings=TINY)
    g = post.values["G"]
    assert g[0] == 0 and np.isclose(g, math.pi / 8).any()  # the barrier is on the grid
    idata = post.to_inference_data(num_draws=10, num_chains=2, predictive=False)
    assert "G" in idata.posterior


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"method": "snpe"}, "method"),
        ({"num_simulations": 5}, "num_simulations"),
        ({"prior": torch.distributions.Normal(0.0, 1.0)}, "uniform prior"),
        ({"prior": (0.5, 0.2)}, "low < high"),
        ({"grid": [0.1, 0.05]}, "increasing"),
        ({"grid": [0.0, 2.0]}, "support"),
        ({"body": "pendulum"}, "Pendulum"),
        ({"settings": {"max_num_epochs": 2}}, "PeerSettings"),
    ],
)
def test_bad_configuration_is_a_one_line_error(demo, kwargs, match):
    kw = {"method": "npe", "num_simulations": 40, "settings": TINY} | kwargs
    method = kw.pop("method")
    with pytest.raises(ValueError, match=match) as err:
        peers.infer(demo, method, **kw)
    assert "\n" not in str(err.value)


def test_bad_settings_are_one_line_errors():
    for kw in ({"max_num_epochs": 0}, {"abc_quantile": 1.5}, {"hidden_features": 2.5}):
        with pytest.raises(ValueError, match="PeerSettings") as err:
            PeerSettings(**kw)
        assert "\n" not in str(err.value)


def test_the_peers_do_not_import_the_models():
    root = Path(peers.__file__).parent
    for path in root.glob("*.py"):
        assert "goalbayes.models" not in path.read_text(), path.name


@pytest.mark.slow
@pytest.mark.parametrize("method", ["npe", "abc"])
def test_side_answer_against_the_truth(method):
    """Seeds 5000-5003 (tuning block): at 400 simulations a goal-failed demonstration
    (G = 0, pi/8) has P(G < theta_min) > 0.8 and a goal-achieved one (G = pi/8) < 0.5."""
    body = Pendulum(theta_min=math.pi / 8, noise_std=1.0)
    settings = PeerSettings(max_num_epochs=30)
    for goal, seed in ((0.0, 5000), (math.pi / 8, 5001)):
        demo = simulate(body, EnergyController(goal), duration=60.0, seed=seed).drop(10.0)
        p = peers.infer(demo, method, num_simulations=400, seed=5002, settings=settings)
        if goal == 0:
            assert p.prob_infeasible() > 0.8
        else:
            assert p.prob_infeasible() < 0.5
