"""The causal mode and the online goal posterior (issue 25).

One tiny preparation (3 goals, 1 reference and 2 candidate actions of 8 s per goal, K 10,
at most 3 symbols; about a second) is shared by the module; the statistical check of the
side answer on full-size settings is marked ``slow``.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.stats import dirichlet, multinomial

from goalbayes.models.online import (
    OnlineGoalPosterior,
    decision,
    infer_goal_online,
    learning_rate,
    prepare_causal,
    swing_dispersion,
    swing_terms,
)
from goalbayes.sim import EnergyController, Pendulum, simulate
from goalbayes.symbols import DEFAULT
from goalbayes.workflow.cache import Cache

TM = math.pi / 8
SMALL = DEFAULT.replace(n_neighbors=10, max_components=3, num_actions=2)
PREP = {
    "goals": (0.0, 0.3, 0.6),
    "seed": 3,
    "method": SMALL,
    "reference_trials": 1,
    "candidate_seconds": 8.0,
    "transient": 4.0,
    "fit_rows": 400,
    "calibration_trials": 1,
}


@pytest.fixture(scope="module")
def body() -> Pendulum:
    return Pendulum(theta_min=TM)


@pytest.fixture(scope="module")
def alphabet(body):
    return prepare_causal(body, **PREP)


@pytest.fixture(scope="module")
def demo(body):
    """A 12-s goal-failed demonstration (development seed 11)."""
    return simulate(body, EnergyController(0.0), duration=16.0, num_trials=1, seed=11).drop(4.0)


def _feed(alphabet, theta, sizes):
    online = OnlineGoalPosterior(alphabet)
    i = 0
    for n in sizes:
        online.update(theta[i : i + n])
        i += n
    assert i >= len(theta)
    return online


def test_same_sequence_whatever_the_chunking(alphabet, demo):
    """Same seed, same sequence: one sample at a time, a swing at a time, all at once, and
    random chunks give bit-identical swings, times and posterior weights."""
    theta = demo.theta.reshape(-1).numpy()
    whole = _feed(alphabet, theta, [len(theta)])
    assert whole.num_swings >= 3
    rng = np.random.default_rng(0)
    swing = int(np.median(np.diff([r.sample for r in whole.records])))
    chunkings = {
        "one": [1] * len(theta),
        "swing": [swing] * (len(theta) // swing + 1),
        "random": list(rng.integers(1, 400, size=len(theta))),
    }
    for name, sizes in chunkings.items():
        other = _feed(alphabet, theta, sizes)
        assert [r.sample for r in other.records] == [r.sample for r in whole.records], name
        for a, b in zip(other.posteriors, whole.posteriors, strict=True):
            np.testing.assert_array_equal(a.weights, b.weights, err_msg=name)


def test_nothing_after_t_is_used(alphabet, demo):
    """The posterior after swing n is the same when the series stops right after it, and
    samples appended later (here: nonsense) do not change it."""
    theta = demo.theta.reshape(-1).numpy()
    whole = _feed(alphabet, theta, [len(theta)])
    r = whole.records[1]
    cut = _feed(alphabet, theta[: r.sample + 1], [r.sample + 1])
    assert cut.num_swings == 2
    np.testing.assert_array_equal(cut.posteriors[1].weights, whole.posteriors[1].weights)
    noisy = _feed(alphabet, np.concatenate([theta[: r.sample + 1], np.full(300, 2.0)]), [2000])
    np.testing.assert_array_equal(noisy.posteriors[1].weights, whole.posteriors[1].weights)


def test_wrapped_angles_give_the_same_sequence(alphabet, demo):
    """Angles wrapped to (-pi, pi] are unwrapped against the previous sample."""
    theta = demo.theta.reshape(-1).numpy()
    wrapped = np.angle(np.exp(1j * theta))
    a = _feed(alphabet, theta, [len(theta)])
    b = _feed(alphabet, wrapped, [7] * (len(theta) // 7 + 1))
    assert [r.sample for r in a.records] == [r.sample for r in b.records]
    for x, y in zip(a.posteriors, b.posteriors, strict=True):
        np.testing.assert_allclose(x.weights, y.weights, rtol=1e-9, atol=1e-12)


def test_state_is_a_goal_posterior(alphabet, demo, body):
    """The current state is a grid GoalPosterior over the grid with the barrier added; the
    prior before the first swing."""
    online = OnlineGoalPosterior(alphabet)
    prior = online.posterior
    np.testing.assert_allclose(prior.weights, 1 / len(alphabet.goals))
    assert np.isclose(alphabet.goals, TM).any()  # the barrier is a grid goal
    online.update(demo)
    post = online.posterior
    assert post.engine == "grid"
    assert post.log_lik.shape == (len(alphabet.goals), online.num_swings)
    assert 0.0 <= post.prob_infeasible() <= 1.0
    lo, hi = post.hdi(0.9)
    assert lo <= post.mean() + 1e-12 and post.mean() <= hi + 1e-12


def test_sequence_and_inference_data(alphabet, demo, body):
    """infer_goal_online returns the sequence; its InferenceData has a swing dimension."""
    seen = []
    kwargs = {k: v for k, v in PREP.items() if k != "goals"}
    seq = infer_goal_online(demo, grid=PREP["goals"], chunk=50, on_swing=seen.append, **kwargs)
    assert len(seq) == len(seen) >= 3
    # the record's P against the final posterior's weights below the barrier, summed here
    g, w = seq.final.values["G"], seq.final.weights
    below = float(w[g < body.theta_min - 1e-12].sum())
    assert abs(seq.records[-1].p_infeasible - below) <= 1e-12
    idata = seq.to_inference_data(num_draws=50)
    assert idata.posterior["G"].dims == ("chain", "draw", "swing")
    assert idata.posterior["G"].shape == (1, 50, len(seq))
    np.testing.assert_allclose(idata.constant_data["p_infeasible"], seq.p_infeasible())
    assert idata.constant_data["grid_posterior"].shape == (len(seq), len(alphabet.goals))


def test_preparation_is_cached_as_raw_arrays(tmp_path, body):
    """A second preparation with the same key is a cache hit with the same arrays; another
    seed is a miss. Entries are npz files read without pickle."""
    import goalbayes.models.online as online

    online._MEMO.clear()
    cache = Cache(tmp_path)
    a = prepare_causal(body, cache=cache, **PREP)
    online._MEMO.clear()
    b = prepare_causal(body, cache=cache, **PREP)
    assert cache.hits == {"causal": 1} and cache.misses == {"causal": 1}
    for key in a.concentration:
        np.testing.assert_array_equal(a.concentration[key], b.concentration[key])
    assert a.learning_rate == b.learning_rate
    files = sorted(p.suffix for p in (tmp_path / "causal").iterdir())
    assert files == [".json", ".npz"]
    np.load(next((tmp_path / "causal").glob("*.npz")), allow_pickle=False)
    prepare_causal(body, cache=cache, **(PREP | {"seed": 4}))
    assert cache.misses == {"causal": 2}


def test_decision_rule():
    """First crossing decides; the wrong threshold crossed later is still reported."""
    d = decision([1, 2, 3, 4], [0.5, 0.96, 0.01, 0.0])
    assert d == {"decided": "infeasible", "time": 2.0, "swing": 1, "ever_infeasible": True,
                 "ever_feasible": True}  # fmt: skip
    assert decision([1, 2], [0.5, 0.6])["decided"] is None
    assert decision([1], [0.05])["decided"] == "feasible"
    with pytest.raises(ValueError, match="thresholds"):
        decision([1], [0.5], (0.05, 0.95))


def _dm_swings(rng, p, total_a, n_swings, n_per_row):
    """Swings whose rows are Dirichlet(total_a * p_i), then multinomial."""
    m = p.shape[0]
    out = np.zeros((n_swings, m, m))
    for s in range(n_swings):
        for i in range(m):
            q = dirichlet.rvs(total_a * p[i], random_state=rng)[0]
            out[s, i] = multinomial.rvs(n_per_row, q, random_state=rng)
    return out


def test_swing_dispersion_recovers_a_known_total():
    """Swings drawn with row totals A = 20 (seed 0, 400 swings): the estimate is within
    25 %; multinomial swings (A = inf) give A above 500."""
    rng = np.random.default_rng(0)
    p = np.array([[0.7, 0.2, 0.1], [0.1, 0.8, 0.1], [0.3, 0.3, 0.4]])
    sw = _dm_swings(rng, p, 20.0, 400, 60)
    a = swing_dispersion(sw[None], p[None])
    np.testing.assert_allclose(a[0], 20.0, rtol=0.25)
    flat = rng.multinomial(60, p[None].repeat(400, 0).reshape(-1, 3)).reshape(400, 3, 3)
    assert (swing_dispersion(flat[None], p[None]) > 500).all()


def test_learning_rate_is_one_for_a_correct_model_and_below_for_a_wrong_one():
    """Two goals on either side (seed 1): swings drawn from the model itself keep eta near 1
    (>= 0.6: at eta = 1 the mean ratio has expectation exactly 1, so the sample rule is a
    little conservative); swings far more dispersed than the model says get eta <= 0.3."""
    rng = np.random.default_rng(1)
    p0 = np.array([[0.8, 0.2], [0.3, 0.7]])
    p1 = np.array([[0.6, 0.4], [0.4, 0.6]])
    model_a = 50.0
    conc = np.stack([model_a * p0, model_a * p1])[:, None]  # (2 goals, 1 component, M, M)
    log_mix = np.zeros((2, 1))
    side = np.array([True, False])
    right = [(g, list(_dm_swings(rng, p, model_a, 150, 40))) for g, p in ((0, p0), (1, p1))]
    eta, worst = learning_rate(conc, log_mix, right, side, urn=False)
    assert eta >= 0.6 and worst <= 0
    wild = [(g, list(_dm_swings(rng, p, 2.0, 150, 40))) for g, p in ((0, p0), (1, p1))]
    eta_wild, _ = learning_rate(conc, log_mix, wild, side, urn=False)
    assert eta_wild <= 0.3
    terms = swing_terms(conc, log_mix, right[0][1][:3], urn=False)
    assert terms.shape == (2, 3) and np.isfinite(terms).all()


@pytest.mark.slow
def test_side_of_full_recordings_on_development_seeds():
    """Full-size causal mode, pi/8, development seeds 1-3: the full-recording side is right
    for both demonstrators (P >= 0.95 goal-failed, <= 0.2 goal-achieved)."""
    body = Pendulum(theta_min=TM)
    for seed in (1, 2, 3):
        for goal, failed in ((0.0, True), (TM, False)):
            demo = simulate(body, EnergyController(goal), duration=60.0, seed=seed).drop(10.0)
            p = infer_goal_online(demo, seed=7).final.prob_infeasible()
            assert (p >= 0.95) if failed else (p <= 0.2), (seed, goal, p)


def test_bad_arguments_are_refused(alphabet):
    """An unknown swing model, a prior of the wrong size and NaN samples are refused; an
    empty sequence has no InferenceData."""
    from goalbayes.diagnostics import online_inference_data
    from goalbayes.models.online import OnlineSequence

    with pytest.raises(ValueError, match="dispersion"):
        OnlineGoalPosterior(alphabet, dispersion="bogus")
    with pytest.raises(ValueError, match="prior"):
        OnlineGoalPosterior(alphabet, prior=[1.0, 2.0])
    with pytest.raises(ValueError, match="NaN"):
        OnlineGoalPosterior(alphabet).update([0.1, float("nan")])
    with pytest.raises(ValueError, match="no complete swing"):
        online_inference_data(OnlineSequence((), (), TM, 0.0))
