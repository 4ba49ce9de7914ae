"""The sensor observation model (issue 23): observation, estimation, the recording check."""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest
import torch

from goalbayes.sim import EnergyController, Pendulum, simulate
from goalbayes.sim.sensor import (
    BODY_STEP,
    Sensor,
    SensorWarning,
    bits_to_step,
    estimate_sensor,
    quantisation_step,
    recording_check,
    resolve_sensor,
    warn_if_cannot_tell,
)

TM = math.pi / 8


@pytest.fixture(scope="module")
def movement():
    """60 s of the default body (G = 0) at the body's step, 10 s dropped (tuning seed 4001)."""
    return simulate(
        Pendulum(theta_min=TM), EnergyController(0.0), duration=70.0, dt=BODY_STEP,
        num_trials=1, seed=4001, backend="numba",
    ).drop(10.0)  # fmt: skip


# --------------------------------------------------------------------------- the Sensor
@pytest.mark.parametrize(
    "kwargs",
    [
        {"interval": 0.0},
        {"interval": -0.01},
        {"interval": float("nan")},
        {"noise_sd": -1e-3},
        {"noise_sd": float("inf")},
        {"quantisation": "12 bit"},
        {"noise_sd": True},
    ],
)
def test_sensor_refuses_bad_values(kwargs):
    with pytest.raises(ValueError, match="Sensor"):
        Sensor(**kwargs)


def test_bits_to_step_and_bad_bits():
    assert bits_to_step(12) == pytest.approx(2 * math.pi / 4096)
    with pytest.raises(ValueError, match="bits"):
        bits_to_step(0)


def test_identity_returns_the_trajectory_itself(movement):
    assert Sensor().is_identity
    assert Sensor().observe(movement, seed=0) is movement
    assert Sensor(BODY_STEP).observe(movement, seed=0) is movement


def test_a_sensor_at_another_interval_is_refused():
    with pytest.raises(ValueError, match="demonstration every 0.01 s"):
        Sensor(0.02).at(0.01)
    assert Sensor().at(0.02).interval == 0.02


def test_observing_is_point_sampling_then_noise_then_rounding(movement):
    clean = Sensor(0.02).observe(movement, seed=0)
    # decimation: every second simulated sample, exactly (no averaging, no interpolation)
    assert torch.equal(clean.theta, movement.theta[..., ::2])
    assert clean.dt == 0.02 and clean.num_steps == (movement.num_steps + 1) // 2
    noisy = Sensor(0.02, noise_sd=2e-3).observe(movement, seed=5)
    err = (noisy.theta - clean.theta).numpy().ravel()
    # 2500 draws: the sd is within 5 % (about 3.5 standard errors) of 2 mrad
    assert np.std(err) == pytest.approx(2e-3, rel=0.05)
    assert abs(np.mean(err)) < 4 * 2e-3 / math.sqrt(err.size)
    q = bits_to_step(12)
    rounded = Sensor(0.02, 2e-3, q).observe(movement, seed=5)
    k = rounded.theta.numpy() / q
    assert np.abs(k - np.round(k)).max() < 1e-9
    assert np.abs(rounded.theta - noisy.theta).max() <= q / 2 + 1e-12
    assert rounded.meta["sensor"] == {"interval": 0.02, "noise_sd": 2e-3, "quantisation": q}


def test_noise_is_reproducible_and_common_across_the_grid():
    body = Pendulum(theta_min=TM)
    grid = simulate(body, EnergyController(torch.tensor([0.0, 0.5])), duration=3.0,
                    num_trials=3, seed=2, backend="numba")  # fmt: skip
    s = Sensor(0.02, noise_sd=1e-3)
    a, b = s.observe(grid, seed=9), s.observe(grid, seed=9)
    assert torch.equal(a.theta, b.theta)
    noise = (a.theta - grid.theta[..., ::2]).numpy()
    np.testing.assert_allclose(noise[0], noise[1], atol=1e-12)  # common random numbers
    assert not np.allclose(noise[0, 0], noise[0, 1])  # trials differ
    # trial j's noise does not depend on how many trials the batch holds
    two = s.observe(simulate(body, EnergyController(torch.tensor([0.0, 0.5])), duration=3.0,
                             num_trials=2, seed=2, backend="numba"), seed=9)  # fmt: skip
    np.testing.assert_allclose(two.theta.numpy(), a.theta.numpy()[:, :2], atol=1e-12)
    assert not torch.equal(s.observe(grid, seed=10).theta, a.theta)


def test_a_non_multiple_interval_reads_a_spline(movement):
    obs = Sensor(0.025).observe(movement, seed=0)
    # every 0.05 s the instant is a simulated sample: the spline passes through it
    np.testing.assert_allclose(obs.theta[0, ::2].numpy(), movement.theta[0, ::5].numpy(),
                               atol=1e-12)  # fmt: skip
    with pytest.raises(ValueError, match="cannot observe"):
        Sensor(0.005).observe(movement, seed=0)


def test_integration_step_is_the_bodys():
    assert Sensor(0.05).integration_step() == BODY_STEP
    assert Sensor(0.005).integration_step() == 0.005


# --------------------------------------------------------------------------- estimation
def test_quantisation_step_is_read_from_the_value_grid(movement):
    th = movement.theta.numpy().ravel()
    for bits in (10, 12, 16):
        q = bits_to_step(bits)
        assert quantisation_step(q * np.round(th / q)) == pytest.approx(q, rel=1e-6)
    assert quantisation_step(th) == 0.0  # floats lie on no grid


@pytest.mark.parametrize("interval", [0.01, 0.02, 0.05])
@pytest.mark.parametrize("noise", [0.5e-3, 2e-3, 5e-3])
def test_noise_estimate_within_20_percent(movement, interval, noise):
    """Known truth: seed 4001 (tuning, a goal-failed movement: it meets the barrier every
    swing), 12-bit, 100, 50 and 20 Hz; tolerance the issue's 20 %. At 20 Hz the estimate
    erred upward (1.1-1.35 times the truth on goal-failed tuning movements) until the
    windows at the barrier were left out."""
    demo = Sensor(interval, noise, bits_to_step(12)).observe(movement, seed=7)
    est = estimate_sensor(demo)
    assert est.sensor.noise_sd == pytest.approx(noise, rel=0.2)
    assert est.sensor.quantisation == pytest.approx(bits_to_step(12), rel=1e-6)
    assert est.sensor.interval == pytest.approx(interval)


def test_windows_at_the_barrier_are_left_out():
    """Every 4th-difference window with a sample within the margin of +-theta_min goes."""
    from goalbayes.sim.sensor import BARRIER_MARGIN, _away_from_barrier

    x = np.full(40, np.pi)  # at the bottom, far from the barrier
    x[20] = TM + 0.5 * BARRIER_MARGIN  # one sample at the barrier: 5 windows touch it
    x[30] = -TM - 2 * BARRIER_MARGIN  # beyond the margin: kept
    assert _away_from_barrier(x, TM, 4).size == 36 - 5
    assert _away_from_barrier(x, 0.0, 4).size == 36  # no barrier: all kept
    x[5] = 2 * np.pi + 0.1  # wrapped angles count: 0.1 rad from the top is inside
    assert _away_from_barrier(x, TM, 4).size == 36 - 10


def test_quantisation_grid_survives_a_few_interpolated_values(movement):
    """1 % of values off the grid (the reader's spline through dropped samples) split grid
    gaps into tiny ones; the step is still read from the rest."""
    q = bits_to_step(12)
    th = q * np.round(movement.theta.numpy().ravel()[::2] / q)
    rng = np.random.default_rng(0)
    off = rng.choice(th.size, th.size // 100, replace=False)
    th[off] += rng.uniform(0.05, 0.45, off.size) * q
    assert quantisation_step(th) == pytest.approx(q, rel=1e-6)


def test_clean_data_estimate_no_noise(movement):
    """At 0 noise the estimate is the identity (the residual is the body's own)."""
    for interval in (0.01, 0.02, 0.05):
        est = estimate_sensor(Sensor(interval).observe(movement, seed=0))
        assert est.sensor.is_identity, est
        assert 0.5 < est.body_share < 2.0


def test_resolve_sensor(movement):
    s, rec = resolve_sensor(None, movement)
    assert s == Sensor(BODY_STEP) and rec["estimated"] is False
    s, rec = resolve_sensor({"noise_sd": 1e-3}, movement)
    assert s.noise_sd == 1e-3 and s.interval == BODY_STEP
    s, rec = resolve_sensor("estimate", movement)
    assert rec["estimated"] is True and s.interval == BODY_STEP
    with pytest.raises(ValueError, match="'estimate', None"):
        resolve_sensor("guess", movement)
    with pytest.raises(ValueError, match="'estimate', None"):
        resolve_sensor(3, movement)


# --------------------------------------------------------------------------- the check
def _conc(separated: bool) -> np.ndarray:
    """(4 goals, 3 symbols) chains: two per side, the sides' chains distinct or not."""
    a = np.array([[80.0, 15, 5], [10, 80, 10], [5, 15, 80]])
    b = np.array([[40.0, 40, 20], [30, 40, 30], [20, 40, 40]])
    other = b if separated else a
    return np.stack([a, a, other, other])


GOALS = np.array([0.0, 0.2, 0.4, 0.6])
OBS = np.full((10, 3, 3), 4)


def test_the_check_tells_separated_sides_apart():
    check = recording_check(_conc(True), GOALS, TM, OBS, seed=0)
    assert check["power_failed"] > 0.9 and check["power_achieved"] > 0.9


def test_the_check_fails_when_the_sides_are_the_same():
    check = recording_check(_conc(False), GOALS, TM, OBS, seed=0)
    assert check["power"] == 0.0
    with pytest.warns(SensorWarning, match="longer recording"):
        msg = warn_if_cannot_tell(0.5, check, {"noise_sd": 5e-3, "quantisation": 0.0})
    assert "5 mrad" in msg
    assert issubclass(SensorWarning, UserWarning)


def test_no_warning_for_a_confident_answer_the_data_support():
    check = recording_check(_conc(True), GOALS, TM, OBS, seed=0)
    with warnings.catch_warnings():
        warnings.simplefilter("error", SensorWarning)
        assert warn_if_cannot_tell(0.999, check, {"noise_sd": 0.0}) is None
        assert warn_if_cannot_tell(0.5, check, {"noise_sd": 0.0}, prior_below=1.0) is None
    with pytest.warns(SensorWarning, match="the sensor is not the reason"):
        warn_if_cannot_tell(0.5, check, {"noise_sd": 0.0})  # vague, but not the sensor's doing
    assert recording_check(_conc(True), GOALS, 0.0, OBS, seed=0) == {}  # one side only


def _trial_table(trials: int, seed: int, *, separated: bool, dispersion: str = "inflation"):
    """A table of ``trials`` candidate trials per goal whose chains vary between trials.

    Seven goals, 4 symbols, 400 transitions per row and trial. Row 0 of each trial's chain
    is drawn around the truth (Dirichlet, concentration 5: between-trial spread the one
    variance inflation of the table, pooled over the rows, understates), shared by the
    goals of one side (as common random numbers make it); the other rows are the truth.
    ``separated``: the sides' truths differ; otherwise they are one chain, and nothing
    can tell the sides apart. The demonstration (10 swings of 40 per row) is a fresh trial.
    ``dispersion``: the table's dispersion model (:func:`chain_concentration`).
    """
    from models.goal_table import LikelihoodTable, chain_concentration

    goals = np.array([0.0, 0.1, 0.2, 0.3, 0.4, 0.5, 0.6])
    below = goals < TM
    rng = np.random.default_rng(seed)
    truth = {True: rng.dirichlet(np.full(4, 2.0), size=4)}
    truth[False] = rng.dirichlet(np.full(4, 2.0), size=4) if separated else truth[True]

    def chain(side: bool) -> np.ndarray:
        a = truth[side]
        return np.stack([rng.dirichlet(5.0 * a[0]), *a[1:]])

    counts = np.zeros((goals.size, trials, 4, 4))
    for t in range(trials):
        per_side = {True: chain(True), False: chain(False)}
        for k in range(goals.size):
            p = per_side[bool(below[k])]
            counts[k, t] = [rng.multinomial(400, row) for row in p]
    demo = chain(True)
    obs = np.stack([[rng.multinomial(40, row) for row in demo] for _ in range(10)]).astype(float)
    h = 0.2 if dispersion == "inflation" else None
    conc, _, _, h = chain_concentration(
        counts, goals, below, 0.5, goal_bandwidth=h, dispersion=dispersion
    )
    info = {
        "body": {"theta_min": TM},
        "pseudocount": 0.5,
        "goal_bandwidth": h,
        "dispersion_model": dispersion,
    }
    zeros = np.zeros((goals.size, obs.shape[0]))
    return LikelihoodTable({"G": goals}, conc, zeros, obs, 1.0, info, None, counts)


def test_the_check_sees_the_tables_own_sampling_error():
    """Three candidates per goal and one chain on both sides: the synthetic check, which
    takes the table's chains for the truth, finds the sides apart (a 5-mrad smoke run with
    3 candidates gave a confident wrong side and no warning); held-out candidate trials
    show that they are not, and a confident answer warns. Synthetic seeds 0-9; at least
    8 of 10 both ways (the held-out power moves in steps of 1/3)."""
    from models.goal import holdout_check, table_check

    fooled = warned = 0
    for seed in range(10):
        table = _trial_table(3, seed, separated=False)
        check = table_check(table, seed=0)
        if seed == 0:
            assert check == table_check(table, seed=0)  # seeded
        assert check["holdout_trials"] == 3 and check["power"] <= check["holdout_power"]
        assert holdout_check(table, TM)["holdout_power"] == check["holdout_power"]
        fooled += min(check["power_failed"], check["power_achieved"]) >= 0.5  # synthetic
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always", SensorWarning)
            msg = warn_if_cannot_tell(0.999, check, {"noise_sd": 5e-3})
        warned += bool(caught)
        assert msg is None or "held-out candidate trials" in msg
    assert fooled >= 8 and warned >= 8, (fooled, warned)


def test_the_holdout_check_passes_sides_that_differ():
    """The same three candidates per goal, the sides' chains distinct: no warning for a
    confident answer (synthetic seeds 0-9, every one; a held-out trial may still be
    misread, since row 0 varies much between trials: at most one of six)."""
    from models.goal import table_check

    for seed in range(10):
        check = table_check(_trial_table(3, seed, separated=True), seed=0)
        assert check["holdout_power"] >= 2 / 3 and check["holdout_wrong"] <= 1 / 6
        with warnings.catch_warnings():
            warnings.simplefilter("error", SensorWarning)
            assert warn_if_cannot_tell(0.999, check, {"noise_sd": 5e-3}) is None


@pytest.mark.parametrize("dispersion", ["inflation", "estimated"])
def test_the_holdout_check_rebuilds_the_tables_concentrations(dispersion):
    """Held out nothing, the rebuild is the table itself (the same pipeline), under either
    dispersion model (the estimated one chooses its bandwidth per side, so its table records
    none); and the check tells the sides apart under either model."""
    from models.goal import holdout_check
    from models.goal_table import chain_concentration, effective_counts, smooth_over_goals

    table = _trial_table(3, 0, separated=True, dispersion=dispersion)
    g = table.axes["G"]
    again = chain_concentration(
        table.trial_counts, g, g < TM, 0.5,
        goal_bandwidth=table.info["goal_bandwidth"], dispersion=dispersion,
    )[0]  # fmt: skip
    np.testing.assert_array_equal(again, table.concentration)
    if dispersion == "inflation":  # the former pipeline, spelled out
        eff, _ = effective_counts(table.trial_counts, 0.5)
        np.testing.assert_array_equal(
            0.5 + smooth_over_goals(eff, g, None, 0.2, side=g < TM), table.concentration
        )
    else:
        assert table.info["goal_bandwidth"] is None
    # the check tells the sides apart under either model: separated sides pass on every
    # synthetic seed 0-9, one chain for both sides fails on at least 8 of 10 (measured:
    # 10/10 and 9/10 under both models)
    power = {
        sep: [
            holdout_check(_trial_table(3, s, separated=sep, dispersion=dispersion), TM)[
                "holdout_power"
            ]
            for s in range(10)
        ]
        for sep in (True, False)
    }
    assert min(power[True]) >= 2 / 3
    assert sum(p < 2 / 3 for p in power[False]) >= 8, power[False]


# --------------------------------------------------------------------------- CLI / config
def test_infer_takes_the_sensor_and_the_config_records_it(movement):
    from goalbayes import experiments
    from goalbayes.cli import INFER_OPTIONS, build_parser

    args = build_parser().parse_args(
        ["infer", "x.csv", "--sensor-noise", "0.002", "--quantisation", "0"]
    )
    assert (args.sensor_noise, args.quantisation) == (0.002, 0.0)
    module = experiments.load("goal_posterior")
    fields = {f.name for f in __import__("dataclasses").fields(module.Config)}
    assert {INFER_OPTIONS[k] for k in ("sensor_noise", "quantisation")} <= fields
    demo = Sensor(0.02, 1e-3).observe(movement, seed=3)
    given = module.Config(sensor_noise=0.002, quantisation=0.0)
    sensor, record = module.demonstration_sensor(given, demo)
    assert sensor == Sensor(0.02, 0.002, 0.0) and record["estimated"] is False
    half = module.Config(quantisation=0.0)
    sensor, record = module.demonstration_sensor(half, demo)
    assert record["estimated"] == ["noise_sd"] and sensor.noise_sd == pytest.approx(1e-3, rel=0.2)
    with pytest.raises(ValueError, match="sensor_noise"):
        module.Config(sensor_noise=-1.0)


@pytest.mark.slow  # three likelihood tables: ~5 s alone, far more on a loaded machine
def test_infer_goal_observes_the_candidates_through_the_sensor(movement):
    """A 50-Hz, 2-mrad, 12-bit recording (tuning seed 4001), tiny candidate settings."""
    from goalbayes.models.goal import build_likelihood_table, infer_goal

    demo = Sensor(0.02, 2e-3, bits_to_step(12)).observe(movement, seed=11)
    fast = dict(num_trials=2, duration=20.0, transient=5.0, seed=4002)
    grid = {"G": [0.0, 0.3, 0.6]}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", SensorWarning)
        post = infer_goal(demo, grid=grid, **fast)
    rec = post.settings["sensor"]
    assert rec["estimated"] is True and rec["interval"] == pytest.approx(0.02)
    assert rec["noise_sd"] == pytest.approx(2e-3, rel=0.2)
    assert {"power", "power_failed", "power_achieved", "holdout_power"} <= set(
        post.settings["recording_check"]
    )
    with pytest.raises(ValueError, match="'estimate', None"):
        infer_goal(demo, grid=grid, sensor="none", **fast)
    # the candidates are recorded as the demonstration was: on its value grid, at 50 Hz
    seen = Sensor(0.02, 2e-3, bits_to_step(12))
    tab = build_likelihood_table(demo, axes=grid, sensor=seen, **fast)
    clean = build_likelihood_table(demo, axes=grid, sensor=Sensor(0.02), **fast)
    assert tab.info["sensor"] == seen.to_dict() and clean.info["sensor"]["noise_sd"] == 0.0
    assert not np.array_equal(tab.concentration, clean.concentration)
