"""Tests of goalbayes.dimension.em and .mixture: the EM mixture and the estimator.

The law itself is tested in test_distribution.py.

Every statistical test states its seed and tolerance. Truth sets use N >= 2000 points.
Uniform sets are built *without boundary* (a boundary biases K-NN dimension estimates low):
the "segment", "square" and "cube" are flat tori T^1, T^2, T^3, embedded in R^2, R^4, R^6
as (cos, sin) per angle. The embedding is curved, chord < arc, which biases d *up* by about
``d c^2 / 12`` at K-NN chord radius c; that is why the cube uses N = 10000 (c ~ 0.4, bias
~ +1.3 %) rather than 2000 (c ~ 0.67, +3.7 %). A raw segment + square (with boundaries) is
used where the issue asks for the assignment accuracy.
"""

from __future__ import annotations

import copy
import math

import numpy as np
import pytest
from scipy.special import logsumexp
from sklearn.exceptions import NotFittedError
from sklearn.utils.estimator_checks import parametrize_with_checks

from goalbayes.dimension import (
    WeibullGammaMixture,
    fit_weibull_gamma_mixture,
)
from goalbayes.dimension.selection import select_fit


# =========================================================================== data sets
def torus(n: int, dim: int, rng: np.random.Generator) -> np.ndarray:
    """Uniform measure on the flat torus T^dim, embedded in R^(2 dim)."""
    a = rng.uniform(0.0, 2.0 * np.pi, size=(n, dim))
    return np.concatenate([np.cos(a), np.sin(a)], axis=1)


def cantor(n: int, rng: np.random.Generator, depth: int = 40) -> np.ndarray:
    """Middle-thirds Cantor measure (random ternary digits 0/2), (n, 1)."""
    digits = 2 * rng.integers(0, 2, size=(n, depth))
    return (digits * 3.0 ** -np.arange(1, depth + 1)).sum(axis=1)[:, None]


def sierpinski(n: int, rng: np.random.Generator, depth: int = 40) -> np.ndarray:
    """Uniform measure on the Sierpinski triangle (random vertex digits), (n, 2)."""
    vertices = np.array([[0.0, 0.0], [1.0, 0.0], [0.5, math.sqrt(3) / 2]])
    picks = rng.integers(0, 3, size=(n, depth))
    return (vertices[picks] * (0.5 ** np.arange(1, depth + 1))[None, :, None]).sum(axis=1)


def henon(n: int, rng: np.random.Generator, burn: int = 1000) -> np.ndarray:
    """Henon map a = 1.4, b = 0.3 (information dimension about 1.26), (n, 2)."""
    x, y = rng.uniform(-0.1, 0.1, size=2)
    out = np.empty((n, 2))
    for i in range(burn + n):
        x, y = 1.0 - 1.4 * x * x + y, 0.3 * x
        if i >= burn:
            out[i - burn] = x, y
    return out


def lorenz(n: int, rng: np.random.Generator, dt=0.01, every=10, burn=2000) -> np.ndarray:
    """Lorenz attractor (10, 28, 8/3; dimension about 2.06), RK4, sampled every 0.1, (n, 3)."""

    def f(s):
        return np.array(
            [10.0 * (s[1] - s[0]), s[0] * (28.0 - s[2]) - s[1], s[0] * s[1] - 8 / 3 * s[2]]
        )

    s = np.ones(3) + rng.normal(0.0, 0.1, size=3)
    out = np.empty((n, 3))
    for i in range(burn + n * every):
        k1 = f(s)
        k2 = f(s + 0.5 * dt * k1)
        k3 = f(s + 0.5 * dt * k2)
        k4 = f(s + dt * k3)
        s = s + dt / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
        j = i - burn
        if j >= 0 and j % every == 0:
            out[j // every] = s
    return out


def segment_square(n: int, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """n points on the segment [0,1] x {2} and n in the unit square; labels 0 / 1."""
    seg = np.column_stack([rng.uniform(0, 1, n), np.full(n, 2.0)])
    sq = rng.uniform(0, 1, size=(n, 2))
    return np.vstack([seg, sq]), np.repeat([0, 1], n)


def circle_and_torus(n: int, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """Boundary-free segment + square: a circle and a flat 2-torus, disjoint in R^4."""
    circle = np.column_stack([torus(n, 1, rng), np.zeros((n, 2))]) + [5.0, 0.0, 0.0, 0.0]
    return np.vstack([circle, torus(n, 2, rng)]), np.repeat([0, 1], n)


def two_densities(n: int, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """Two disjoint flat 2-tori of radii 1 and 3 (same d = 2, densities differ 9x)."""
    dense = torus(n, 2, rng)
    sparse = 3.0 * torus(n, 2, rng) + [20.0, 0.0, 0.0, 0.0]
    return np.vstack([dense, sparse]), np.repeat([0, 1], n)


def fit(X, **kw) -> WeibullGammaMixture:
    kw.setdefault("max_components", 4)
    return WeibullGammaMixture(**kw).fit(X)


# =========================================================================== EM
@pytest.mark.parametrize("accelerate", [True, False])
def test_em_log_likelihood_never_decreases(accelerate):
    # Seeds 10/11; every accepted EM state's mean log-likelihood >= the previous one
    # (up to 1e-12 rounding), M = 1..4, on two data sets without pruning.
    rng = np.random.default_rng(10)
    sets = [circle_and_torus(500, rng)[0], henon(2000, np.random.default_rng(11))]
    for X in sets:
        dist, _ = WeibullGammaMixture().neighbor_distances(X)
        for m in range(1, 5):
            f = fit_weibull_gamma_mixture(dist, m, accelerate=accelerate, random_state=0)
            assert f.n_pruned == 0
            assert np.diff(f.history).min() >= -1e-12, (m, np.diff(f.history).min())
            assert f.converged


def test_vanishing_components_are_pruned():
    # Seed 0: 40 Gaussian points cannot support 8 components of >= 4 points each.
    X = np.random.default_rng(0).normal(size=(40, 2))
    est = WeibullGammaMixture(n_components=8).fit(X)
    assert est.n_components_ < 8 and est.fits_[0].n_pruned == 8 - est.n_components_
    assert est.weights_.sum() == pytest.approx(1.0) and np.isfinite(est.dimensions_).all()
    assert np.isfinite(est.predict_proba(X)).all()


def test_restarts_and_theiler_window():
    # Seed 12: n_init = 3 with a fixed random_state is reproducible and no worse than the
    # single start by more than 1e-3 nats per point; a Theiler window of 3 samples sets
    # the effective reference size to N - 1 - 6 and barely moves d on the Lorenz flow
    # (samples 0.1 apart; |change| < 0.05).
    X = lorenz(2000, np.random.default_rng(12))
    one = fit(X, n_components=3)
    three = [fit(X, n_components=3, n_init=3, random_state=7) for _ in range(2)]
    np.testing.assert_array_equal(three[0].dimensions_, three[1].dimensions_)
    assert three[0].lower_bound_ >= one.lower_bound_ - 1e-3
    w = fit(X, n_components=1, theiler=3)
    assert w.n_reference_ == len(X) - 7
    assert w.dimensions_[0] == pytest.approx(fit(X, n_components=1).dimensions_[0], abs=0.05)


# =========================================================================== truth
@pytest.mark.parametrize(
    ("dim", "n", "seed", "tol"),
    [(1, 2000, 20, 0.05), (2, 2000, 21, 0.06), (3, 10000, 22, 0.06)],
)
def test_uniform_torus(dim, n, seed, tol):
    # Periodic segment / square / cube (see module docstring); K = 10, AIC over M <= 4.
    # Mean pointwise dimension within tol (5 % / 3 % / 2 %; seed-to-seed sd ~1 %).
    X = torus(n, dim, np.random.default_rng(seed))
    est = fit(X)
    assert est.pointwise_dimension(X).mean() == pytest.approx(dim, abs=tol)


def test_cantor_measure():
    # Seed 23, N = 2000, K = 10. d = log 2 / log 3 = 0.631. The single-component (pooled)
    # fit within 0.03; the AIC mixture's mean pointwise dimension within 0.06: the finite-
    # scale K-NN statistics of a self-similar measure oscillate (lacunarity), the mixture
    # resolves that spread, and the arithmetic mean of dispersed local estimates exceeds
    # the pooled (harmonic-type) one (observed +0.02..+0.04 over seeds 100-104).
    X = cantor(2000, np.random.default_rng(23))
    truth = math.log(2) / math.log(3)
    assert fit(X, n_components=1).dimensions_[0] == pytest.approx(truth, abs=0.03)
    assert fit(X).pointwise_dimension(X).mean() == pytest.approx(truth, abs=0.06)


def test_sierpinski_triangle():
    # Seed 24, N = 2000, K = 10: log 3 / log 2 = 1.585 within 0.05 (M = 1) and 0.06 (AIC).
    X = sierpinski(2000, np.random.default_rng(24))
    truth = math.log(3) / math.log(2)
    assert fit(X, n_components=1).dimensions_[0] == pytest.approx(truth, abs=0.05)
    assert fit(X).pointwise_dimension(X).mean() == pytest.approx(truth, abs=0.06)


def test_segment_plus_square_assignment():
    # Seed 25, raw segment + square (boundaries included), 1000 + 1000 points, M = 2:
    # argmax accuracy >= 95 %, weights 0.5 +- 0.03, d = 1 +- 0.1 and 2 +- 0.1 (the square's
    # boundary biases its d low by ~0.05); label 0 is the segment (order = dimension).
    X, y = segment_square(1000, np.random.default_rng(25))
    est = fit(X, n_components=2)
    assert (est.predict(X) == y).mean() >= 0.95
    np.testing.assert_allclose(est.weights_, [0.5, 0.5], atol=0.03)
    np.testing.assert_allclose(est.dimensions_, [1.0, 2.0], atol=0.1)
    # Boundary-free version (circle + 2-torus), seed 26. M = 2: accuracy >= 95 %, d within
    # 0.08 (1000 points per component; seeds 100-104 gave d_2 = 1.97-2.04, sd ~0.03). The
    # AIC fit (M <= 4) picks M = 2 for 8 of seeds 200-209 and splits the circle in two
    # otherwise; in every case its components do not mix the two sets (purity >= 95 %).
    X, y = circle_and_torus(1000, np.random.default_rng(26))
    est = fit(X, n_components=2)
    assert (est.predict(X) == y).mean() >= 0.95
    np.testing.assert_allclose(est.dimensions_, [1.0, 2.0], atol=0.08)
    symbols = fit(X).predict(X)
    majority = np.array([np.bincount(y[symbols == s], minlength=2).argmax() for s in symbols])
    assert (majority == y).mean() >= 0.95


def test_henon_map():
    # Seed 27, N = 5000, K = 10: mean pointwise dimension 1.26 +- 0.08 (information
    # dimension ~1.26; the Henon measure is strongly non-uniform, seeds 100-103 gave
    # 1.26-1.31).
    X = henon(5000, np.random.default_rng(27))
    assert fit(X).pointwise_dimension(X).mean() == pytest.approx(1.26, abs=0.08)


def test_lorenz_attractor():
    # Seed 28, N = 5000 samples 0.1 apart, K = 10: 2.06 +- 0.1 (seeds 100-103: 2.06-2.12).
    X = lorenz(5000, np.random.default_rng(28))
    assert fit(X).pointwise_dimension(X).mean() == pytest.approx(2.06, abs=0.1)


# =========================================================================== labels, scale, size
def test_label_order_is_dimension_order():
    # Seed 30: components sorted by d; fitting permuted rows gives the same model (to
    # 1e-6: summation order changes rounding, EM runs to tol = 1e-12).
    X, y = circle_and_torus(600, np.random.default_rng(30))
    est = fit(X, n_components=2, tol=1e-12)
    assert np.all(np.diff(est.dimensions_) > 0)
    proba = est.predict_proba(X)
    np.testing.assert_array_equal(proba.argmax(1), est.predict(X))
    assert est.predict(X)[y == 0].mean() < 0.05  # the circle (d = 1) is symbol 0
    perm = np.random.default_rng(31).permutation(len(X))
    est_p = fit(X[perm], n_components=2, tol=1e-12)
    np.testing.assert_allclose(est_p.dimensions_, est.dimensions_, rtol=1e-6)
    np.testing.assert_array_equal(est_p.predict(X[perm]), est.predict(X)[perm])


@pytest.mark.parametrize("factor", [2.0, 0.25, 1e-3, 37.5])
def test_rescaling_changes_nothing(factor):
    # Seed 32, M = 2: with scale="rms" the model of c X equals that of X and every symbol
    # is the same; scores are densities of scaled distances, equal too. Bitwise for powers
    # of two (r / s is then exact); otherwise r / s differs in the last bit, which EM (run
    # to tol = 1e-12) carries to ~1e-8 in the parameters: rtol 1e-6.
    X, _ = circle_and_torus(500, np.random.default_rng(32))
    a = fit(X, n_components=2, tol=1e-12)
    b = fit(factor * X, n_components=2, tol=1e-12)
    exact = math.log2(factor).is_integer()
    rtol = 0.0 if exact else 1e-6
    for attr in ("dimensions_", "weights_", "shapes_", "rates_"):
        np.testing.assert_allclose(getattr(b, attr), getattr(a, attr), rtol=rtol)
    assert b.scale_ == pytest.approx(factor * a.scale_, rel=1e-12)
    np.testing.assert_array_equal(a.predict(factor * X), a.predict(X))
    np.testing.assert_array_equal(b.predict(factor * X), a.predict(X))
    np.testing.assert_allclose(a.score_samples(factor * X), a.score_samples(X), rtol=1e-9)


def test_raw_distances_rate_carries_the_unit():
    # Seed 33, scale=None: r -> c r leaves d and a unchanged and maps b -> b c^d
    # (r^d ~ Exp(lambda), lambda -> lambda / c^d). rtol 1e-4 (the EM paths differ).
    X, _ = circle_and_torus(500, np.random.default_rng(33))
    c = 3.0
    a = fit(X, n_components=2, scale=None, tol=1e-10)
    b = fit(c * X, n_components=2, scale=None, tol=1e-10)
    np.testing.assert_allclose(b.dimensions_, a.dimensions_, rtol=1e-4)
    np.testing.assert_allclose(b.weights_, a.weights_, atol=1e-4)
    np.testing.assert_allclose(b.rates_, a.rates_ * c**a.dimensions_, rtol=1e-3)


def test_reference_size_convention():
    # Seed 34. Two 2-tori of equal d and 9x different density, fitted with M = 2 on
    # 1000 + 1000 points. A fresh sample scored against reference sets of 0.5x and 4x
    # the size keeps >= 95 % of its labels with b' = b N / N'; without the correction
    # (rate not rescaled) the 4x reference makes sparse points look dense (<= 80 %).
    rng = np.random.default_rng(34)
    X, _ = two_densities(1000, rng)
    est = fit(X, n_components=2)
    dense = int(np.bincount(est.predict(X)[:1000], minlength=2).argmax())
    Y, y = two_densities(1000, rng)
    truth = np.where(y == 0, dense, 1 - dense)
    assert (est.predict(Y) == truth).mean() >= 0.95
    for size in (500, 4000):
        R, _ = two_densities(size, rng)
        assert (est.predict(Y, reference=R) == truth).mean() >= 0.95, size
    uncorrected = copy.copy(est)
    uncorrected.n_reference_ = len(R)  # pretend the fit had the reference's size
    assert (uncorrected.predict(Y, reference=R) == truth).mean() <= 0.80


def test_reference_is_not_searched_for_self():
    # Seed 35: scoring X against itself passed explicitly equals reference=None.
    X, _ = circle_and_torus(300, np.random.default_rng(35))
    est = fit(X, n_components=2)
    np.testing.assert_array_equal(est.predict_proba(X, reference=X), est.predict_proba(X))


def test_predict_with_reference_is_subset_invariant():
    # What sklearn's subset-invariance check means here (seed 36): with an explicit
    # reference set, each point's result does not depend on the other query points.
    X, _ = circle_and_torus(300, np.random.default_rng(36))
    Y, _ = circle_and_torus(50, np.random.default_rng(37))
    est = fit(X, n_components=2)
    full = est.predict_proba(Y, reference=X)
    np.testing.assert_allclose(est.predict_proba(Y[:7], reference=X), full[:7], rtol=1e-12)


# =========================================================================== pendulum
@pytest.fixture(scope="module")
def pendulum():
    """Goal-failed demonstrations (noise 1, 20 lags): A, B (60 s runs) and a 110-s run."""
    from goalbayes.features import delay_embed
    from goalbayes.sim import EnergyController, Pendulum, simulate

    def run(seed, duration):
        tr = simulate(
            Pendulum(theta_min=math.pi / 8, noise_std=1.0),
            EnergyController(0.0),
            duration=duration,
            dt=0.01,
            num_trials=1,
            seed=seed,
            backend="eager",  # the reference backend these tolerances were measured on
        ).drop(10)
        return delay_embed(tr.positions()[0].numpy(), 20), tr

    (a, tr_a), (b, _), (long, _) = run(1, 60), run(2, 60), run(3, 110)
    return {"A": a, "B": b, "long": long, "traj_A": tr_a}


@pytest.fixture(scope="module")
def pendulum_fit(pendulum):
    """The AIC mixture (M <= 6) of demonstration A, shared by the tests that only read it."""
    return fit(pendulum["A"], max_components=6)


def test_pendulum_twice_as_large_same_symbols(pendulum, pendulum_fit):
    # Positions x 2 (a pendulum of length 2 tracing the same angles): identical fit and
    # identical symbols, exactly.
    A, B = pendulum["A"], pendulum["B"]
    est, est2 = pendulum_fit, fit(2.0 * A, max_components=6)
    np.testing.assert_allclose(est2.dimensions_, est.dimensions_, rtol=1e-9)
    np.testing.assert_array_equal(est.predict(2.0 * B), est.predict(B))
    np.testing.assert_array_equal(est2.predict(B), est.predict(B))


def test_pendulum_longer_reference_run(pendulum, pendulum_fit):
    # Seeds 1-3. B scored against a 2x longer run of the same process rather than against
    # itself: with the rate correction the symbols agree far better than without
    # (measured ~0.65 vs ~0.25), and the pointwise dimensions correlate (> 0.8). They
    # cannot agree exactly: a denser reference probes smaller scales, where the noisy
    # attractor is genuinely higher-dimensional (mean pointwise dimension rises ~0.08).
    est = pendulum_fit
    B, R = pendulum["B"], pendulum["long"]
    s_self = est.predict(B)
    corrected = (est.predict(B, reference=R) == s_self).mean()
    raw = copy.copy(est)
    raw.n_reference_ = len(R)
    uncorrected = (raw.predict(B, reference=R) == s_self).mean()
    assert corrected >= uncorrected + 0.2, (corrected, uncorrected)
    pd_self, pd_ref = est.pointwise_dimension(B), est.pointwise_dimension(B, reference=R)
    assert np.corrcoef(pd_self, pd_ref)[0, 1] > 0.8
    assert abs(pd_ref.mean() - pd_self.mean()) < 0.15


def test_pendulum_positions_with_exact_repeats(pendulum):
    # The 2-D positions repeat exactly while clamped. Default duplicates="exclude": finite
    # outputs, no spurious atom component (clamped states get d < 10); "floor" keeps the
    # ties, which the model reads as d -> inf, so the repeated states form a spurious
    # very-high-dimensional component, limited only by the parameter bounds (documented).
    tr = pendulum["traj_A"]
    P = tr.positions()[0].numpy()
    assert int(tr.clamped.sum()) > 10
    clamped = tr.clamped[0].numpy()
    est = fit(P, max_components=4)
    pw = est.pointwise_dimension(P)
    assert np.isfinite(pw).all() and pw[clamped].max() < 10
    floored = fit(P, max_components=4, duplicates="floor")
    pw_floor = floored.pointwise_dimension(P)
    assert np.isfinite(pw_floor).all() and pw_floor[clamped].mean() > 10


# =========================================================================== sklearn conformance
_EXPECTED_FAILURES = {
    "check_methods_subset_invariance": (
        "with reference=None (the issue's definition) the neighbours of each point are "
        "searched within the X passed to the method, so a subset of X legitimately gets "
        "other neighbours; with an explicit reference the methods are subset-invariant, "
        "see test_predict_with_reference_is_subset_invariant"
    ),
}


# n_neighbors=3: several checks fit on 10-20 samples, and K + 1 points are needed.
@parametrize_with_checks(
    [
        WeibullGammaMixture(n_neighbors=3, max_components=2, random_state=0),
        # Scored against the fitted points: every check passes, subset invariance included.
        WeibullGammaMixture(
            n_neighbors=3, max_components=2, random_state=0, default_reference="fit"
        ),
    ],
    expected_failed_checks=lambda est: {} if est.default_reference == "fit" else _EXPECTED_FAILURES,
)
def test_sklearn_conformance(estimator, check):
    check(estimator)


# =========================================================================== bad input
@pytest.mark.parametrize(
    ("X", "message"),
    [
        (np.full((30, 2), np.nan), "NaN"),
        (np.vstack([np.zeros((29, 2)), [[np.inf, 0]]]), "infinity"),
        (np.random.default_rng(0).normal(size=(8, 2)), "too few"),
        (np.arange(30.0), "2D array"),
        (np.zeros((3, 10, 2)), "dim 3"),
        (np.ones((30, 3)), "identical"),
    ],
)
def test_fit_rejects_bad_input(X, message):
    with pytest.raises(ValueError, match=message):
        WeibullGammaMixture(n_neighbors=10).fit(X)


def test_methods_reject_bad_input():
    X = np.random.default_rng(0).normal(size=(60, 3))
    est = WeibullGammaMixture(n_neighbors=5, max_components=2)
    with pytest.raises(NotFittedError):
        est.predict(X)
    est.fit(X)
    with pytest.raises(ValueError, match="features"):
        est.predict(X, reference=np.zeros((50, 2)))  # reference of another dimension
    with pytest.raises(ValueError, match="features"):
        est.predict(X[:, :2])
    with pytest.raises(ValueError, match="fewer than"):
        est.predict(X, reference=X[:3] + 1.0)
    with pytest.raises(ValueError, match="too few"):
        est.predict(X[:4])
    with pytest.raises(ValueError, match="NaN"):
        est.predict_proba(np.full((10, 3), np.nan), reference=X)
    with pytest.raises(ValueError, match="identical"):
        est.predict(X, reference=np.ones((20, 3)))


@pytest.mark.parametrize(
    "params",
    [
        {"n_neighbors": 0},
        {"n_components": 0},
        {"n_components": "hqc"},
        {"n_components": True},
        {"autocorrelation_time": 0.5},
        {"autocorrelation_time": "guess"},
        {"default_reference": "train"},
        {"max_components": 0},
        {"n_init": 0},
        {"tol": -1.0},
        {"scale": -2.0},
        {"scale": "std"},
        {"duplicates": "keep"},
        {"distance_floor": 0.0},
        {"theiler": -1},
        {"dimension_bounds": (2.0, 1.0)},
    ],
)
def test_invalid_parameters(params):
    with pytest.raises(ValueError):
        WeibullGammaMixture(**params).fit(np.random.default_rng(0).normal(size=(40, 2)))


def test_no_nan_on_degenerate_data():
    # Integer grid data (many exact repeats and tied distances), both duplicate policies,
    # and a heavy-tailed cloud: every output finite.
    rng = np.random.default_rng(40)
    grid = rng.integers(0, 4, size=(300, 3)).astype(float)
    heavy = rng.standard_cauchy(size=(500, 2))
    for X, kw in [
        (grid, {"duplicates": "floor"}),
        (grid + rng.normal(0, 1e-3, grid.shape), {}),
        (heavy, {}),
    ]:
        est = fit(X, n_neighbors=5, **kw)
        for out in (est.predict_proba(X), est.pointwise_dimension(X), est.score_samples(X)):
            assert np.isfinite(out).all()


# =========================================================================== model selection
def test_default_rule_is_plain_aic():
    # Seed 41: the default selection is AIC of every point (tau = 1), as before.
    X, _ = circle_and_torus(400, np.random.default_rng(41))
    est = fit(X)
    assert est.autocorrelation_time_ == 1.0 and est.n_effective_ == len(X)
    np.testing.assert_array_equal(est.criterion_, est.aic_)
    assert est.n_components_ == est.fits_[int(np.argmin(est.aic_))].n_components
    bic = fit(X, n_components="bic")
    assert bic.n_components_ <= est.n_components_
    np.testing.assert_array_equal(bic.criterion_, bic.bic_)


def test_effective_sample_size_on_a_trajectory(pendulum, pendulum_fit):
    # Demonstration A (seed 1, 20 lags, points in time order): the rows are strongly
    # autocorrelated (tau > 10 samples); the corrected rule selects no more components
    # than plain AIC, from the same sweep (same fits, bit for bit).
    A = pendulum["A"]
    auto = fit(A, max_components=6, autocorrelation_time="auto")
    assert auto.autocorrelation_time_ > 10
    assert auto.n_effective_ == pytest.approx(len(A) / auto.autocorrelation_time_)
    np.testing.assert_array_equal(auto.aic_, pendulum_fit.aic_)
    assert auto.n_components_ <= pendulum_fit.n_components_
    tau = auto.autocorrelation_time_
    np.testing.assert_array_equal(auto.criterion_, select_fit(auto.fits_, len(A), "aic", tau)[1])


def test_scoring_precomputed_distances_is_bit_identical():
    # Seed 47: one neighbour search serves two mixtures with the same neighbour settings
    # (self-reference and an explicit reference); wrong K is refused.
    X, _ = circle_and_torus(300, np.random.default_rng(47))
    Y, _ = circle_and_torus(80, np.random.default_rng(48))
    a, b = fit(X, n_components=2), fit(2.0 * X[::-1], n_components=3)
    for ref in (None, X):
        dist, n_ref = a.neighbor_distances(Y, reference=ref)
        for est in (a, b):
            np.testing.assert_array_equal(
                est.predict_from_distances(dist, n_ref), est.predict(Y, reference=ref)
            )
            lp = est.log_prob_from_distances(dist, n_ref)
            np.testing.assert_array_equal(
                logsumexp(lp, axis=1), est.score_samples(Y, reference=ref)
            )
    with pytest.raises(ValueError, match="n_neighbors"):
        a.predict_from_distances(dist[:, :5], n_ref)


# =========================================================================== size limits
def test_huge_sweeps_are_refused_before_allocating():
    # 1000 components on 5000 points: ~220 GB and hundreds of hours by the estimate;
    # refused at once with what would fit (issue 15).
    X = np.random.default_rng(42).normal(size=(5000, 3))
    with pytest.raises(ValueError, match=r"max_components=\d+ fits.*at most \d+ points"):
        WeibullGammaMixture(max_components=1000).fit(X)


def test_limits_and_progress(monkeypatch):
    from goalbayes.dimension import resources

    X = np.random.default_rng(43).normal(size=(300, 2))
    ref = fit(X, n_neighbors=5, max_components=3, random_state=0)
    monkeypatch.setitem(resources.FIT_LIMITS, "max_seconds", 1e-3)
    with pytest.raises(ValueError, match="max_components|n_components"):
        fit(X, n_neighbors=5, max_components=3)
    monkeypatch.setitem(resources.FIT_LIMITS, "max_seconds", 3600.0)
    monkeypatch.setitem(resources.FIT_LIMITS, "progress_seconds", 0.0)
    bar = WeibullGammaMixture._progress([1, 2, 3], 1.0)
    assert list(bar) == [1, 2, 3] and hasattr(bar, "close")
    same = fit(X, n_neighbors=5, max_components=3, random_state=0)  # through the bar
    np.testing.assert_array_equal(same.dimensions_, ref.dimensions_)


# =========================================================================== sklearn traps
def test_default_reference_fit_scores_against_the_training_set():
    # Seed 44 (issue 16): with default_reference="fit" a held-out row is scored against
    # the fitted points, whatever else is in the batch; the default ("self") scores a
    # batch against itself, so one row's score changes with its companions.
    X, _ = circle_and_torus(300, np.random.default_rng(44))
    Y, _ = circle_and_torus(60, np.random.default_rng(45))
    own = fit(X, n_components=2, random_state=0)
    kept = fit(X, n_components=2, random_state=0, default_reference="fit")
    np.testing.assert_array_equal(kept.dimensions_, own.dimensions_)
    np.testing.assert_allclose(kept.score_samples(Y), own.score_samples(Y, reference=X))
    np.testing.assert_allclose(kept.score_samples(Y[:20]), kept.score_samples(Y)[:20])
    assert not np.allclose(own.score_samples(Y[:20]), own.score_samples(Y)[:20])
    # the fitted points themselves are scored as against an explicit copy of them
    np.testing.assert_array_equal(kept.predict(X), own.predict(X, reference=X.copy()))
    assert kept.score(Y) == pytest.approx(float(own.score_samples(Y, reference=X).mean()))


def test_score_grows_with_the_number_of_neighbours():
    # The documented trap (seed 46): score is a density on R^K, so it rises with K and a
    # grid search over n_neighbors would always pick the largest K.
    X, _ = circle_and_torus(400, np.random.default_rng(46))
    scores = [fit(X, n_neighbors=k, max_components=2).score(X) for k in (3, 10, 30)]
    assert scores == sorted(scores), scores


# =========================================================================== cross-check
@pytest.mark.crosscheck
def test_crosscheck_scikit_dimension():
    # Against scikit-dimension on sets of known dimension (seeds 50-55):
    # * MLE (Levina-Bickel) with the same K = 10, pooled by its default comb="mle"
    #   (harmonic mean of the pointwise estimates, the MacKay-Ghahramani correction) is
    #   the single-component version of our model: agreement within 0.03.
    #   (The arithmetic mean of skdim's pointwise MLE is biased up by ~(K-1)/(K-2).)
    # * lPCA (20 neighbours, integer-valued) against our AIC mixture's mean pointwise
    #   dimension on the integer-dimensional tori: within 0.05.
    skdim = pytest.importorskip("skdim")
    cases = [
        ("circle", torus(2000, 1, np.random.default_rng(50)), True),
        ("2-torus", torus(2000, 2, np.random.default_rng(51)), True),
        ("sierpinski", sierpinski(2000, np.random.default_rng(52)), False),
        ("henon", henon(5000, np.random.default_rng(55)), False),
        ("lorenz", lorenz(3000, np.random.default_rng(53)), False),
    ]
    for name, X, integer in cases:
        ours_1 = fit(X, n_components=1).dimensions_[0]
        mle = skdim.id.MLE().fit(X, n_neighbors=10).dimension_
        assert ours_1 == pytest.approx(mle, abs=0.03), (name, ours_1, mle)
        if integer:
            ours = fit(X).pointwise_dimension(X).mean()
            lpca = np.mean(skdim.id.lPCA().fit_pw(X, n_neighbors=20).dimension_pw_)
            assert ours == pytest.approx(lpca, abs=0.05), (name, ours, lpca)


def test_predict_many_in_threads_is_the_loop_bit_for_bit():
    # Seeds 49-53: five point sets of different sizes, each its own reference set, scored
    # in 1, 2 and 3 threads: the symbols of the plain loop, in order.
    X, _ = circle_and_torus(300, np.random.default_rng(49))
    est = fit(X, n_components=3)
    sets = [
        circle_and_torus(n, np.random.default_rng(s))[0]
        for s, n in zip(range(50, 54), (90, 120, 150, 200), strict=True)
    ]
    expected = [est.predict(Y) for Y in sets]
    for threads in (1, 2, 3):
        got = est.predict_many(sets, threads=threads)
        assert len(got) == len(expected)
        for g, e in zip(got, expected, strict=True):
            np.testing.assert_array_equal(g, e)
