"""Recognition engine (goalbayes.recognition); the Simulation I experiment is tested in
tests/integration/test_recognition_experiment.py.

Statistical tests state their seed and tolerance next to the assertion. Tolerances for
accuracies of a *fixed* decision rule on ``n`` independent test points per class use the
binomial sd ``sqrt(p (1 - p) / n)`` (at most ``0.5 / sqrt(n)``) and allow 4 sd.
"""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest
from scipy.stats import norm
from sklearn.metrics import balanced_accuracy_score

from goalbayes.dimension import WeibullGammaMixture
from goalbayes.recognition import (
    FEATURES,
    DensityClassifier,
    GaussianMixtureAIC,
    action_features,
    decision_weights,
    dimension_classifier,
    gmm_classifier,
    neighbor_average,
    per_class_accuracy,
    summarize,
    window_accuracy,
    window_log_densities,
    wrap_angle,
)
from goalbayes.sim import EnergyController, Pendulum, simulate


def binomial_tol(n: int, p: float = 0.5, k: float = 4.0) -> float:
    return k * math.sqrt(p * (1 - p) / n)


def square(rng: np.random.Generator, n: int) -> np.ndarray:
    """``(n, 3)`` points uniform on the unit square in the plane z = 0 (2-D)."""
    return np.column_stack([rng.uniform(size=(n, 2)), np.zeros(n)])


def segment(rng: np.random.Generator, n: int) -> np.ndarray:
    """``(n, 3)`` points uniform on the square's diagonal (1-D), same bounding box."""
    t = rng.uniform(size=n)
    return np.column_stack([t, t, np.zeros(n)])


# =========================================================================== features
def test_action_features_shapes_and_values():
    rng = np.random.default_rng(0)
    t, dt, lags = 700, 0.01, 7
    theta = np.cumsum(rng.normal(0, 0.05, t)) + 3.0
    omega = rng.normal(size=t)
    f = action_features(theta, omega, dt=dt, lags=lags, spectrum_window=1.0, length=2.0)
    assert list(f) == list(FEATURES)
    w = int(round(1.0 / dt))
    expected = {
        "angle": (t, 1),
        "velocity": (t - 1, 1),
        "acceleration": (t - 2, 1),
        "jerk": (t - 3, 1),
        "power_spectrum": (t - w + 1, 1),
        "energy": (t, 1),
        "pointwise_dimension": (t - lags + 1, 2 * lags),
    }
    assert {k: v.shape for k, v in f.items()} == expected
    a = f["angle"][:, 0]
    assert a.min() >= -math.pi and a.max() < math.pi
    np.testing.assert_allclose(np.cos(a), np.cos(theta), atol=1e-12)
    np.testing.assert_allclose(f["velocity"][:, 0], np.diff(theta) / dt)
    np.testing.assert_allclose(f["jerk"][:, 0], np.diff(theta, 3) / dt**3)
    np.testing.assert_allclose(
        f["energy"][:, 0], 0.5 * 4.0 * omega**2 + 9.8 * 2.0 * (np.cos(theta) - 1.0)
    )
    # row t of the embedding = positions t .. t+lags-1 = l (sin, cos)
    emb = f["pointwise_dimension"]
    np.testing.assert_allclose(emb[5, :2], 2.0 * np.array([np.sin(theta[5]), np.cos(theta[5])]))
    np.testing.assert_allclose(emb[5, -2:], 2.0 * np.array([np.sin(theta[11]), np.cos(theta[11])]))
    sub = action_features(theta, omega, dt=dt, features=("energy", "angle"))
    assert list(sub) == ["energy", "angle"]


def test_wrap_angle():
    x = np.array([0.0, math.pi, -math.pi, 3 * math.pi / 2, -7.0, 2 * math.pi])
    w = wrap_angle(x)
    assert np.all((w >= -math.pi) & (w < math.pi))
    np.testing.assert_allclose(np.exp(1j * w), np.exp(1j * x), atol=1e-12)


def test_action_features_of_a_simulated_trial_match_the_pendulum():
    # The energy feature equals the simulator's energy, the embedding its positions.
    body = Pendulum(theta_min=math.pi / 8, noise_std=1.0, length=1.5)
    traj = simulate(body, EnergyController(0.0), duration=3.0, num_trials=2, seed=3)
    feats = action_features(
        traj.theta[0].numpy(),
        traj.omega[0].numpy(),
        dt=0.01,
        length=1.5,
        lags=4,
        spectrum_window=1.0,
    )
    np.testing.assert_allclose(feats["energy"][:, 0], traj.energy()[0].numpy(), atol=1e-12)
    np.testing.assert_allclose(
        feats["pointwise_dimension"][:, :2], traj.positions()[0, :-3].numpy(), atol=1e-12
    )


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"features": ("speed",)}, "unknown feature"),
        ({"features": ()}, "at least one"),
        ({"dt": 0.0}, "dt must be"),
        ({"lags": 0}, "lags must be"),
        ({"mass": -1.0}, "mass must be"),
        ({"lags": 2000}, "exceeds"),
    ],
)
def test_action_features_bad_input(kwargs, match):
    theta = np.linspace(0, 1, 1000)
    args = {"dt": 0.01, **kwargs}
    with pytest.raises(ValueError, match=match):
        action_features(theta, theta, **args)


def test_action_features_bad_series():
    with pytest.raises(ValueError, match="same shape"):
        action_features(np.zeros(10), np.zeros(11), dt=0.1)
    with pytest.raises(ValueError, match=r"shape \(T,\)"):
        action_features(np.zeros((2, 10)), np.zeros((2, 10)), dt=0.1)
    with pytest.raises(ValueError, match="NaN"):
        action_features(np.array([0.0, np.nan, 1.0]), np.zeros(3), dt=0.1)


# =========================================================================== GMM + AIC
def test_gmm_aic_picks_the_number_of_components():
    rng = np.random.default_rng(1)  # seed 1; 1500 points per mode: AIC is decisive here
    one = rng.normal(size=(1500, 1))
    two = np.concatenate([rng.normal(-6, 1, (1500, 1)), rng.normal(6, 1, (1500, 1))])
    assert GaussianMixtureAIC(max_components=5, random_state=0).fit(one).n_components_ == 1
    g = GaussianMixtureAIC(max_components=5, random_state=0).fit(two)
    assert g.n_components_ == 2
    assert g.aic_.shape == (5,) and g.aic_.argmin() == 1
    np.testing.assert_allclose(g.score_samples(two), g.best_.score_samples(two))


def test_gmm_aic_discrete_data_caps_components_without_warnings():
    x = np.repeat([[0.2], [0.4]], 50, axis=0)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        g = GaussianMixtureAIC(max_components=8, random_state=0).fit(x)
    assert list(g.n_components_tried_) == [1, 2]
    assert g.n_components_ == 2


def test_gmm_aic_is_deterministic():
    x = np.random.default_rng(2).normal(size=(400, 2))
    a = GaussianMixtureAIC(max_components=4, random_state=7).fit(x).score_samples(x)
    b = GaussianMixtureAIC(max_components=4, random_state=7).fit(x).score_samples(x)
    np.testing.assert_array_equal(a, b)


# =========================================================================== classifiers
def test_gmm_classifier_separated_classes():
    rng = np.random.default_rng(3)  # seed 3; means 10 sd apart: Bayes error ~3e-7
    train = [rng.normal(0, 1, (500, 1)), rng.normal(10, 1, (500, 1))]
    test = [rng.normal(0, 1, (500, 1)), rng.normal(10, 1, (500, 1))]
    clf = gmm_classifier(4, random_state=0).fit(train)
    acc = per_class_accuracy([clf.log_densities(x) for x in test])
    assert acc.min() >= 0.995
    assert balanced_accuracy_score(
        np.repeat([0, 1], 500), np.concatenate([clf.predict(x) for x in test])
    ) == pytest.approx(acc.mean())


def test_gmm_classifier_identical_classes_is_at_chance():
    rng = np.random.default_rng(4)  # seed 4; n = 2000 per class -> tol = 4 * 0.5 / sqrt(2 n)
    n = 2000
    train = [rng.normal(size=(n, 1)), rng.normal(size=(n, 1))]
    test = [rng.normal(size=(n, 1)), rng.normal(size=(n, 1))]
    clf = gmm_classifier(4, random_state=0).fit(train)
    acc = per_class_accuracy([clf.log_densities(x) for x in test]).mean()
    assert abs(acc - 0.5) <= binomial_tol(2 * n)


def test_dimension_classifier_line_vs_plane():
    rng = np.random.default_rng(5)  # seed 5; a 1-D and a 2-D set in the same box
    train = [segment(rng, 600), square(rng, 600)]
    test = [segment(rng, 300), square(rng, 300)]
    clf = dimension_classifier(5, max_components=3, random_state=0).fit(train)
    acc = per_class_accuracy([clf.log_densities(x) for x in test])
    # measured (0.99, 0.947): plane points within a few K-NN radii of the diagonal look
    # like the line; the bound leaves room for that, not for a chance-level classifier.
    assert acc.min() >= 0.90 and acc.mean() >= 0.95
    dims = [
        est.pointwise_dimension(x).mean() for est, x in zip(clf.estimators_, train, strict=True)
    ]
    assert dims[0] < 1.4 < 1.6 < dims[1]


def test_dimension_classifier_identical_classes_is_at_chance():
    rng = np.random.default_rng(6)  # seed 6; n = 800 test points per class, 4 sd
    n = 800
    train = [square(rng, 800), square(rng, 800)]
    test = [square(rng, n), square(rng, n)]
    clf = dimension_classifier(5, max_components=3, random_state=0).fit(train)
    acc = per_class_accuracy([clf.log_densities(x) for x in test]).mean()
    assert abs(acc - 0.5) <= binomial_tol(2 * n)


def test_dimension_classifier_common_units():
    rng = np.random.default_rng(7)
    train = [segment(rng, 300), 2.0 * square(rng, 300)]
    test = square(rng, 50)
    clf = dimension_classifier(4, max_components=2, random_state=0).fit(train)
    ld = clf.log_densities(test)
    for c, est in enumerate(clf.estimators_):
        raw = est.score_samples(test, reference=train[c])
        np.testing.assert_allclose(ld[:, c], raw - 4 * math.log(est.scale_))
    own = dimension_classifier(4, max_components=2, common_units=False, random_state=0)
    np.testing.assert_allclose(
        own.fit(train).log_densities(test)[:, 1],
        clf.estimators_[1].score_samples(test, reference=train[1]),
    )
    # In common units the decision does not depend on the length unit of the data
    # (exactly, with scale="rms") nor, up to EM tolerance, on the scale convention.
    scaled = dimension_classifier(4, max_components=2, random_state=0)
    pred = scaled.fit([10.0 * x for x in train]).predict(10.0 * test)
    np.testing.assert_array_equal(pred, clf.predict(test))
    raw_units = dimension_classifier(4, max_components=2, scale=None, random_state=0)
    agree = np.mean(raw_units.fit(train).predict(test) == clf.predict(test))
    assert agree >= 0.98


def test_classifier_bad_input():
    x = np.random.default_rng(8).normal(size=(20, 2))
    with pytest.raises(ValueError, match="at least two"):
        gmm_classifier(2).fit([x])
    with pytest.raises(ValueError, match="at least two"):
        gmm_classifier(2).fit(x)
    with pytest.raises(ValueError, match="same number of features"):
        gmm_classifier(2).fit([x, x[:, :1]])
    with pytest.raises(ValueError, match="not fitted"):
        gmm_classifier(2).log_densities(x)
    clf = gmm_classifier(2, random_state=0).fit([x, x + 1])
    with pytest.raises(ValueError, match="features"):
        clf.log_densities(x[:, :1])
    with pytest.raises(ValueError, match="fit and score_samples"):
        DensityClassifier(object())
    with pytest.raises(ValueError, match="NaN"):
        gmm_classifier(2).fit([x, np.full_like(x, np.nan)])
    with pytest.raises(ValueError, match="max_components"):
        GaussianMixtureAIC(max_components=0).fit(x)
    assert isinstance(dimension_classifier(3).estimator, WeibullGammaMixture)


# =========================================================================== scores
def test_per_class_accuracy_and_ties_by_hand():
    # class 0: right, wrong, tie -> (1 + 0 + 0.5) / 3; class 1: right, right -> 1
    c0 = np.array([[0.0, -1.0], [-2.0, 1.0], [3.0, 3.0]])
    c1 = np.array([[-1.0, 0.0], [-np.inf, 5.0]])
    np.testing.assert_allclose(per_class_accuracy([c0, c1]), [0.5, 1.0])
    np.testing.assert_allclose(decision_weights(c0), [[1, 0], [0, 1], [0.5, 0.5]])
    with pytest.raises(ValueError, match="NaN"):
        decision_weights(np.array([[np.nan, 0.0]]))
    with pytest.raises(ValueError, match="C >= 2"):
        decision_weights(np.zeros((3, 1)))
    with pytest.raises(ValueError, match="one \\(N_c, C\\) array per true class"):
        per_class_accuracy(np.zeros((3, 2)))
    with pytest.raises(ValueError, match="columns"):
        per_class_accuracy([np.zeros((2, 3)), np.zeros((2, 3))])


def test_window_log_densities_by_hand():
    ld = np.arange(14, dtype=float).reshape(7, 2)  # rows (0,1), (2,3), ..., (12,13)
    np.testing.assert_array_equal(window_log_densities(ld, 3), [[6, 9], [24, 27]])
    np.testing.assert_array_equal(window_log_densities(ld, 6, step=1), [[30, 36], [42, 48]])
    np.testing.assert_array_equal(window_log_densities(ld, 1), ld)
    with pytest.raises(ValueError, match="longer than the action"):
        window_log_densities(ld, 8)
    with pytest.raises(ValueError, match="window must be"):
        window_log_densities(ld, 0)
    with pytest.raises(ValueError, match="finite"):
        window_log_densities(np.array([[0.0, -np.inf]]), 1)


def test_window_accuracy_grows_with_the_window_as_predicted():
    # Per-point log-density difference (true class minus other) ~ N(0.2, 1), i.i.d.:
    # a window of w points is right with probability Phi(0.2 sqrt(w)).
    rng = np.random.default_rng(9)  # seed 9; n = 20000 points per class
    n, delta = 20000, 0.2
    lds = []
    for c in (0, 1):
        ld = np.zeros((n, 2))
        ld[:, c] = rng.normal(delta, 1.0, n)
        lds.append(ld)
    accs = []
    for w in (1, 10, 100, 1000):
        acc = window_accuracy(lds, w).mean()
        p = norm.cdf(delta * math.sqrt(w))
        assert abs(acc - p) <= binomial_tol(2 * (n // w), p) + 1e-3, (w, acc, p)
        accs.append(acc)
    assert accs == sorted(accs) and accs[-1] == 1.0


def test_neighbor_average_by_hand():
    pts = np.array([[0.0], [1.0], [10.0], [11.5]])
    vals = np.array([1.0, 3.0, 5.0, 9.0])
    np.testing.assert_allclose(neighbor_average(pts, vals, 2), [2.0, 2.0, 7.0, 7.0])
    np.testing.assert_allclose(neighbor_average(pts, vals, 10), [4.5] * 4)
    np.testing.assert_array_equal(neighbor_average(pts, vals, 1), vals)


def test_summarize():
    s = summarize({"a": [1.0, 2.0, 3.0], "b": [0.5]})
    assert s["a"] == {"mean": 2.0, "sd": 1.0} and s["b"] == {"mean": 0.5, "sd": 0.0}
