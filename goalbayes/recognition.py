"""Recognition of the controller behind an action by per-class feature densities (paper 3.2).

Simulation I of the paper: an observer sees actions of two demonstrators (goal-failed,
G = 0, and goal-achieved, G = theta_min) and has to tell which demonstrator produced a
*test* action it has not seen. For each feature a density is estimated per class from
that class's training action; a test point goes to the class of larger density, and the
score is the balanced accuracy (mean of the per-class accuracies; chance is 1 / C).

Features (:func:`action_features`, one array per feature, rows in time order):

* ``angle``: the wrapped angle in ``[-pi, pi)``; both demonstrators swing through
  ``+-[theta_min, pi]`` whatever side they started on, which the unwrapped angle does not
  show (it depends on the sign of the initial angle).
* ``velocity``, ``acceleration``, ``jerk``: first, second and third forward differences of
  the *unwrapped* angle divided by ``dt``, ``dt^2``, ``dt^3`` (no jumps at the bottom).
* ``power_spectrum``: the frequency (or ``num_peaks`` frequencies) of largest power of the
  unwrapped angle in a moving window (5 s), one row per window start.
* ``energy``: mechanical energy from the true state (needs m, l, g: the paper's
  "best possible but inaccessible" reference feature).
* ``pointwise_dimension``: the delay embedding ``(x_t, y_t, ..., x_{t+k-1}, y_{t+k-1})`` of
  the positions ``l (sin theta, cos theta)``, ``k = lags`` (paper: 20, i.e. 40-D).

Row ``t`` of every feature belongs to sample ``t`` of the action (the start of its
difference stencil, spectral window or embedding window). The features have different
lengths (``T``, ``T - 1``, ``T - 2``, ``T - 3``, ``T - w + 1``, ``T``, ``T - k + 1``); each is
classified on its own points.

Densities:

* :class:`GaussianMixtureAIC`: a scikit-learn ``GaussianMixture`` whose number of
  components (1..``max_components``, never more than the number of distinct rows) is the
  one of minimum AIC (paper 3.2).
* For the pointwise dimension, :class:`goalbayes.dimension.WeibullGammaMixture` fitted on
  the class's embedded training action; a test point's K nearest neighbours are searched
  in *that class's* training set (paper 3.2, last paragraph). Its ``score_samples`` is the
  log-density of the K-NN distances in units of the reference set's RMS radius. Two
  classes have different radii, so :class:`DensityClassifier` by default converts both to
  the common (data) unit, ``log p(r) = log p~(r / s) - K log s`` (the Jacobian of the
  rescaling, ``common_units=True``); with it the decision no longer depends on the scale
  convention (``scale="rms"`` and ``scale=None`` give the same classes up to EM tolerance).

Decisions and scores: :func:`decision_weights` splits ties evenly between the tied
classes (expected accuracy under a random tie-break; ties occur for discrete features
such as the spectral peak); :func:`per_class_accuracy` scores a set of test points per
true class (its mean is the balanced accuracy). *Window* (whole-action) classification,
beyond the paper: :func:`window_log_densities` sums the point log-densities of
consecutive points of a test action (naive Bayes over points; the sum is overconfident
because neighbouring points are correlated, but only its sign matters for the decision),
and :func:`window_accuracy` scores windows of a given length.

Shapes: a feature is ``(N, D)``; log-densities of ``N`` points under ``C`` classes are
``(N, C)``; per-class collections are sequences indexed by the true class.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Mapping, Sequence
from numbers import Integral, Real
from typing import Any

import numpy as np
from scipy.spatial import cKDTree
from sklearn.base import BaseEstimator, DensityMixin, clone
from sklearn.exceptions import ConvergenceWarning
from sklearn.mixture import GaussianMixture
from sklearn.utils import check_random_state
from sklearn.utils._param_validation import Interval, StrOptions
from sklearn.utils.validation import check_array, check_is_fitted

from goalbayes._validation import check_int, check_real
from goalbayes.dimension import WeibullGammaMixture, as_points
from goalbayes.features import (
    acceleration,
    delay_embed,
    jerk,
    mechanical_energy,
    spectral_peaks,
    velocity,
)
from goalbayes.sim import wrap_angle

__all__ = [
    "FEATURES",
    "DensityClassifier",
    "GaussianMixtureAIC",
    "action_features",
    "decision_weights",
    "dimension_classifier",
    "gmm_classifier",
    "neighbor_average",
    "per_class_accuracy",
    "summarize",
    "window_accuracy",
    "window_log_densities",
    "wrap_angle",
]

#: Feature names in the order of paper Fig. 6.
FEATURES: tuple[str, ...] = (
    "angle",
    "velocity",
    "acceleration",
    "jerk",
    "power_spectrum",
    "energy",
    "pointwise_dimension",
)


def _as_series(x: Any, name: str) -> np.ndarray:
    arr = as_points(x, name, min_ndim=1)
    if arr.ndim != 1:
        raise ValueError(f"{name} must be one series of shape (T,), got shape {arr.shape}")
    return arr


# =========================================================================== features
def action_features(
    theta: Any,
    omega: Any,
    *,
    dt: float,
    mass: float = 1.0,
    length: float = 1.0,
    gravity: float = 9.8,
    lags: int = 20,
    spectrum_window: float = 5.0,
    num_peaks: int = 1,
    features: Sequence[str] = FEATURES,
) -> dict[str, np.ndarray]:
    """The recognition features of one action (see the module docstring).

    Args:
        theta: ``(T,)`` unwrapped angle (rad), 0 at the top.
        omega: ``(T,)`` angular velocity (rad/s), used by ``energy`` only.
        dt: Sampling interval (s).
        mass, length, gravity: Body parameters (``energy``, and ``length`` for the
            positions of ``pointwise_dimension``).
        lags: Delay-embedding lags k (``pointwise_dimension`` is ``2 k``-dimensional).
        spectrum_window: Moving-window length (s) of ``power_spectrum``.
        num_peaks: Peak frequencies per window.
        features: Which features to compute (names from :data:`FEATURES`).

    Returns:
        ``{name: (N_f, D_f) float64}`` in the order of ``features``: ``N_f`` is ``T``
        (angle, energy), ``T - 1``, ``T - 2``, ``T - 3`` (differences),
        ``T - round(spectrum_window / dt) + 1`` (spectrum) or ``T - lags + 1``
        (pointwise dimension); ``D_f`` is 1 except ``num_peaks`` and ``2 lags``.

    Raises:
        ValueError: for an unknown feature name, series of different lengths or rank,
            NaN/inf, non-positive ``dt`` or parameters, or a series too short for a
            feature.
    """
    th = _as_series(theta, "theta")
    om = _as_series(omega, "omega")
    if th.shape != om.shape:
        raise ValueError(f"theta {th.shape} and omega {om.shape} must have the same shape")
    unknown = [f for f in features if f not in FEATURES]
    if unknown:
        raise ValueError(f"unknown feature(s) {unknown}; known: {', '.join(FEATURES)}")
    if not len(features):
        raise ValueError("features must name at least one feature")
    for name, v in (("dt", dt), ("mass", mass), ("length", length), ("gravity", gravity)):
        check_real(name, v, min=0.0, closed="right")
    lags = check_int("lags", lags, min=1)
    out: dict[str, np.ndarray] = {}
    for name in features:
        if name == "angle":
            out[name] = wrap_angle(th)[:, None]
        elif name == "velocity":
            out[name] = velocity(th, dt)[:, None]
        elif name == "acceleration":
            out[name] = acceleration(th, dt)[:, None]
        elif name == "jerk":
            out[name] = jerk(th, dt)[:, None]
        elif name == "power_spectrum":
            out[name] = spectral_peaks(th, dt, window=spectrum_window, num_peaks=num_peaks)
        elif name == "energy":
            out[name] = mechanical_energy(th, om, mass, length, gravity)[:, None]
        else:  # pointwise_dimension
            pos = length * np.stack([np.sin(th), np.cos(th)], axis=-1)
            out[name] = delay_embed(pos, lags)
    return out


# =========================================================================== densities
class GaussianMixtureAIC(DensityMixin, BaseEstimator):
    """Gaussian mixture whose number of components is chosen by minimum AIC.

    Fits ``GaussianMixture(m)`` for ``m = 1 .. min(max_components, distinct rows)`` and
    keeps the one of smallest AIC (ties: fewer components). Initialisation is
    k-means++ seeding (``init_params="k-means++"``; much faster than full k-means and as
    good here); each ``m`` gets its own seed drawn from ``random_state``.

    Args:
        max_components: Largest number of components tried.
        covariance_type: As in scikit-learn.
        reg_covar: Added to the covariance diagonals (data units squared).
        n_init: Restarts per ``m``.
        max_iter, tol: EM limits per fit.
        random_state: Seed (int) or RandomState.

    Attributes:
        best_: The selected fitted ``GaussianMixture``.
        n_components_: Its number of components.
        aic_: ``(len(n_components_tried_),)`` AIC of each ``m`` tried.
        n_components_tried_: The ``m`` tried.
        converged_: Whether the selected fit converged.
        n_features_in_: D.
    """

    _parameter_constraints: dict = {
        "max_components": [Interval(Integral, 1, None, closed="left")],
        "covariance_type": [StrOptions({"full", "tied", "diag", "spherical"})],
        "reg_covar": [Interval(Real, 0.0, None, closed="left")],
        "n_init": [Interval(Integral, 1, None, closed="left")],
        "max_iter": [Interval(Integral, 1, None, closed="left")],
        "tol": [Interval(Real, 0.0, None, closed="left")],
        "random_state": ["random_state"],
    }

    def __init__(
        self,
        max_components: int = 8,
        covariance_type: str = "full",
        reg_covar: float = 1e-6,
        n_init: int = 1,
        max_iter: int = 200,
        tol: float = 1e-3,
        random_state: int | np.random.RandomState | None = None,
    ) -> None:
        self.max_components = max_components
        self.covariance_type = covariance_type
        self.reg_covar = reg_covar
        self.n_init = n_init
        self.max_iter = max_iter
        self.tol = tol
        self.random_state = random_state

    def fit(self, X: Any, y: Any = None) -> GaussianMixtureAIC:
        """Fit every candidate on ``X`` ``(N, D)`` (``N >= 2``) and keep the min-AIC one."""
        self._validate_params()
        X = check_array(X, dtype=np.float64, ensure_min_samples=2)
        distinct = np.unique(X, axis=0).shape[0]
        tried = list(range(1, min(int(self.max_components), distinct) + 1))
        rng = check_random_state(self.random_state)
        seeds = rng.randint(np.iinfo(np.int32).max, size=len(tried))
        fits, aic = [], []
        for m, s in zip(tried, seeds, strict=True):
            gm = GaussianMixture(
                n_components=m,
                covariance_type=self.covariance_type,
                reg_covar=self.reg_covar,
                n_init=int(self.n_init),
                max_iter=int(self.max_iter),
                tol=self.tol,
                init_params="k-means++",
                random_state=int(s),
            )
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", ConvergenceWarning)
                gm.fit(X)
            fits.append(gm)
            aic.append(gm.aic(X))
        best = int(np.argmin(aic))  # first minimum = fewest components among ties
        self.best_ = fits[best]
        self.n_components_ = tried[best]
        self.aic_ = np.array(aic)
        self.n_components_tried_ = np.array(tried)
        self.converged_ = bool(self.best_.converged_)
        self.n_features_in_ = X.shape[1]
        return self

    def score_samples(self, X: Any) -> np.ndarray:
        """Per-point log-density ``(N,)`` of ``X`` ``(N, D)``."""
        check_is_fitted(self)
        X = check_array(X, dtype=np.float64)
        if X.shape[1] != self.n_features_in_:
            raise ValueError(f"X has {X.shape[1]} features, the model {self.n_features_in_}")
        return self.best_.score_samples(X)


class DensityClassifier:
    """One density per class; a point goes to the class of largest log-density.

    Args:
        estimator: An unfitted density estimator with ``fit(X)`` and ``score_samples``;
            cloned once per class. A :class:`WeibullGammaMixture` is scored with its
            class's training set as the neighbour reference set
            (``score_samples(X, reference=train_c)``).
        common_units: For a :class:`WeibullGammaMixture`, convert each class's
            log-density of *scaled* distances to one of distances in data units by
            subtracting ``K log scale_`` (module docstring). Ignored otherwise.

    Attributes (after :meth:`fit`):
        estimators_: The fitted per-class estimators.
        references_: The per-class training sets (kept for the neighbour search).
        n_classes_: C.
        n_features_in_: D.
    """

    def __init__(self, estimator: Any, *, common_units: bool = True) -> None:
        if not (hasattr(estimator, "fit") and hasattr(estimator, "score_samples")):
            raise ValueError("estimator must have fit and score_samples methods")
        self.estimator = estimator
        self.common_units = bool(common_units)

    @property
    def uses_reference(self) -> bool:
        """Whether test points are scored against the class's training set."""
        return isinstance(self.estimator, WeibullGammaMixture)

    def fit(self, train: Sequence[Any]) -> DensityClassifier:
        """Fit one density per class.

        Args:
            train: ``C >= 2`` arrays ``(N_c, D)``, class ``c``'s training points.

        Returns:
            self.
        """
        if isinstance(train, np.ndarray) or len(train) < 2:
            raise ValueError("train must be a sequence of at least two (N_c, D) arrays")
        arrays = [check_array(x, dtype=np.float64, ensure_min_samples=2) for x in train]
        dims = {a.shape[1] for a in arrays}
        if len(dims) != 1:
            raise ValueError(f"every class needs the same number of features, got {dims}")
        self.estimators_ = [clone(self.estimator).fit(a) for a in arrays]
        self.references_ = arrays if self.uses_reference else None
        self.n_classes_ = len(arrays)
        self.n_features_in_ = arrays[0].shape[1]
        return self

    def log_densities(self, X: Any) -> np.ndarray:
        """``(N, C)`` log-density of each point of ``X`` ``(N, D)`` under each class."""
        if not hasattr(self, "estimators_"):
            raise ValueError("this DensityClassifier is not fitted yet; call fit first")
        X = check_array(X, dtype=np.float64)
        if X.shape[1] != self.n_features_in_:
            raise ValueError(f"X has {X.shape[1]} features, the classifier {self.n_features_in_}")
        cols = []
        for c, est in enumerate(self.estimators_):
            if self.uses_reference:
                ld = est.score_samples(X, reference=self.references_[c])
                if self.common_units:
                    ld = ld - est.n_neighbors * math.log(est.scale_)
            else:
                ld = est.score_samples(X)
            cols.append(np.asarray(ld, dtype=np.float64))
        return np.stack(cols, axis=1)

    def predict(self, X: Any) -> np.ndarray:
        """``(N,)`` class of largest density (lowest index among exact ties)."""
        return self.log_densities(X).argmax(axis=1)


def gmm_classifier(
    max_components: int = 8,
    *,
    n_init: int = 1,
    random_state: int | None = None,
    **kwargs: Any,
) -> DensityClassifier:
    """A :class:`DensityClassifier` over :class:`GaussianMixtureAIC` densities."""
    return DensityClassifier(
        GaussianMixtureAIC(
            max_components=max_components, n_init=n_init, random_state=random_state, **kwargs
        )
    )


def dimension_classifier(
    n_neighbors: int = 10,
    *,
    max_components: int = 8,
    theiler: int = 0,
    scale: str | float | None = "rms",
    n_init: int = 1,
    common_units: bool = True,
    random_state: int | None = None,
    **kwargs: Any,
) -> DensityClassifier:
    """A :class:`DensityClassifier` over per-class Weibull-gamma mixtures (AIC over M)."""
    est = WeibullGammaMixture(
        n_neighbors=n_neighbors,
        n_components="aic",
        max_components=max_components,
        n_init=n_init,
        theiler=theiler,
        scale=scale,
        random_state=random_state,
        **kwargs,
    )
    return DensityClassifier(est, common_units=common_units)


# =========================================================================== scores
def decision_weights(log_densities: Any) -> np.ndarray:
    """Soft decisions ``(N, C)``: 1 on the class of largest density, ties shared evenly.

    Args:
        log_densities: ``(N, C)`` finite or ``-inf`` values (``nan`` is rejected).

    Returns:
        ``(N, C)`` rows summing to 1.
    """
    ld = np.asarray(log_densities, dtype=np.float64)
    if ld.ndim != 2 or ld.shape[1] < 2:
        raise ValueError(f"log_densities must be (N, C) with C >= 2, got shape {ld.shape}")
    if np.isnan(ld).any() or (ld == np.inf).any():
        raise ValueError("log_densities contains NaN or +inf")
    top = ld.max(axis=1, keepdims=True)
    hit = (ld == top).astype(np.float64)
    return hit / hit.sum(axis=1, keepdims=True)


def per_class_accuracy(log_densities_by_class: Sequence[Any]) -> np.ndarray:
    """Accuracy per true class.

    Args:
        log_densities_by_class: ``C`` arrays; entry ``c`` is ``(N_c, C)``, the
            log-densities of the test points whose true class is ``c``.

    Returns:
        ``(C,)``: entry ``c`` is the mean decision weight on class ``c`` of class
        ``c``'s points (ties count as ``1 / #tied``).
    """
    if isinstance(log_densities_by_class, np.ndarray) and log_densities_by_class.ndim == 2:
        raise ValueError("pass one (N_c, C) array per true class, not a single array")
    c = len(log_densities_by_class)
    if c < 2:
        raise ValueError("need the test points of at least two classes")
    acc = np.empty(c)
    for k, ld in enumerate(log_densities_by_class):
        w = decision_weights(ld)
        if w.shape[1] != c:
            raise ValueError(f"class {k}: {w.shape[1]} density columns for {c} classes")
        if w.shape[0] == 0:
            raise ValueError(f"class {k} has no test points")
        acc[k] = w[:, k].mean()
    return acc


def window_log_densities(log_densities: Any, window: int, *, step: int | None = None) -> np.ndarray:
    """Sums of point log-densities over windows of consecutive points.

    Args:
        log_densities: ``(N, C)`` log-densities of the points of one test action, in
            time order.
        window: Points per window, ``1 <= window <= N``.
        step: Hop between window starts (default ``window``: non-overlapping windows,
            the tail that does not fill a window is dropped).

    Returns:
        ``(W, C)`` with ``W = (N - window) // step + 1``; row ``i`` sums points
        ``i step .. i step + window - 1``.
    """
    ld = np.asarray(log_densities, dtype=np.float64)
    if ld.ndim != 2:
        raise ValueError(f"log_densities must be (N, C), got shape {ld.shape}")
    if not np.isfinite(ld).all():
        raise ValueError("log_densities must be finite to be summed")
    n = ld.shape[0]
    window = check_int("window", window, min=1)
    step = window if step is None else check_int("step", step, min=1)
    if window > n:
        raise ValueError(f"window={window} is longer than the action ({n} points)")
    cum = np.concatenate([np.zeros((1, ld.shape[1])), np.cumsum(ld, axis=0)], axis=0)
    starts = np.arange(0, n - window + 1, step)
    return cum[starts + window] - cum[starts]


def window_accuracy(
    log_densities_by_class: Sequence[Any], window: int, *, step: int | None = None
) -> np.ndarray:
    """Per-class accuracy of classifying windows of ``window`` points (whole actions).

    Args:
        log_densities_by_class: As in :func:`per_class_accuracy`, each ``(N_c, C)`` in
            time order (one test action per class).
        window: Points per window (``1 <= window <= min N_c``).
        step: Hop between windows (default: non-overlapping).

    Returns:
        ``(C,)`` per-class accuracy over the windows; its mean is the balanced accuracy.
    """
    return per_class_accuracy(
        [window_log_densities(ld, window, step=step) for ld in log_densities_by_class]
    )


def neighbor_average(points: Any, values: Any, k: int) -> np.ndarray:
    """Mean of ``values`` over each point's ``k`` nearest neighbours (itself included).

    Smooths a per-point quantity over the geometry (e.g. the pointwise dimension along a
    trajectory, for a figure).

    Args:
        points: ``(N, D)`` points.
        values: ``(N,)`` one value per point.
        k: Neighbours averaged (``min(k, N)``; 1 returns ``values``).

    Returns:
        ``(N,)`` float64 averages.
    """
    points = np.asarray(points, dtype=np.float64)
    values = np.asarray(values)
    k = min(check_int("k", k, min=1), points.shape[0])
    _, idx = cKDTree(points).query(points, k=k)
    idx = idx.reshape(points.shape[0], k)
    return values[idx].mean(axis=1)


def summarize(values: Mapping[str, Sequence[float]]) -> dict[str, dict[str, float]]:
    """``{name: {"mean", "sd"}}`` of replicate values (sd with ``ddof=1``; 0 for one value)."""
    out = {}
    for k, v in values.items():
        a = np.asarray(v, dtype=np.float64)
        out[k] = {
            "mean": float(a.mean()),
            "sd": float(a.std(ddof=1)) if a.size > 1 else 0.0,
        }
    return out
