"""The pointwise-dimension estimator :class:`WeibullGammaMixture` (docs/science.md §4.1).

A scikit-learn density estimator over K-NN distance vectors: the neighbours of each point
are searched (:mod:`goalbayes.dimension.neighbors`), their distances normalised (below),
and a mixture of Weibull-gamma laws (:mod:`goalbayes.dimension.distribution`) fitted by EM
(:mod:`goalbayes.dimension.em`) for every M in ``1..max_components``; M is chosen by an
information criterion (AIC by default, ``4 M - 1`` free parameters; BIC and an effective
sample size for time series in :mod:`goalbayes.dimension.selection`). Components are
sorted by ``d`` (label order is the dimension order). A point's *symbol* is
``argmax_m P_m(x)`` and its *pointwise dimension* ``sum_m P_m(x) d_m`` (paper 4.2, eq. 4.1).

Scale and reference-size convention
-----------------------------------
Distances enter the likelihood *in units of the length scale of their reference set*:
``r~ = r / s(R)``, with ``s(R)`` the RMS distance of the reference points to their
centroid (``scale="rms"``; stored as ``scale_`` for the fit set, recomputed for every new
reference set). Rescaling the data by ``c`` rescales every distance and ``s`` by ``c``, so
``r~`` and with it every fitted parameter, symbol and score is unchanged (exactly, up to
rounding; bitwise for powers of two). Without this normalisation (``scale=None``) the
fitted ``d`` and ``a`` are still unchanged but, since ``r^d ~ Exp(lambda)`` locally,
rescaling by ``c`` maps ``lambda -> lambda / c^d`` and hence the gamma rate
``b -> b c^d``: the rate is the only parameter that carries the length unit, and it carries
it to the power ``d``, different per component, so no single distance unit can be fixed
after the fact. Normalising by the
reference set's own scale is what makes positions twice as large (a pendulum of length 2
tracing the same angles) give the same symbols, which the completion task needs (paper
4.2, first remark: the candidate is scored against its own trajectory).

The rate ``lambda = N rho`` is proportional to the number of reference points ``N``. The
fit stores its effective reference size ``n_reference_`` (``N - 1 - 2 w`` under
self-reference with Theiler window ``w``); a reference set of ``N'`` effective points is
scored with ``b' = b n_reference_ / N'`` (the gamma law of ``lambda N' / N``). Together:
a trajectory scored against a subsample, a longer run of the same process, or the same
data times 2 gets the same symbols as far as its geometry is the same (tests in
``tests/unit/dimension/test_mixture.py``; the scale ``s`` of a subsample or longer run of a
stationary process is the same up to sampling noise). "As far as": another reference sample moves
the K-NN distances of every point at random, and a denser reference probes smaller
scales, where a noisy attractor is genuinely higher-dimensional; the correction removes
the systematic shift of the rate, not these (numbers in ``notes/dimension_report.md``).

Zero distances
--------------
Exact repeats give zero distances, whose log is -inf: a clamped pendulum sits on the
barrier with velocity 0, so its 2-D positions (and low-lag embeddings) repeat exactly;
integer data repeat too. In the 40-D delay embedding of the paper (20 lags) a repeat needs
20 identical consecutive samples and none occurs in the demonstrations. Two documented
treatments (``duplicates``):

* ``"exclude"`` (default): neighbours at distance exactly 0 are skipped, so the K
  distances are to the nearest points at *other* locations (the repeated state is
  described by the geometry of the trajectory around it). The effective reference size is
  not reduced for the (few) skipped repeats.
* ``"floor"``: repeats are kept as neighbours at the floor distance.

In both cases scaled distances are floored at ``distance_floor`` (default ``1e-8`` of the
reference set's RMS radius), far below any K-NN distance of a few thousand points. The
floor alone is *not* the default because a point with K or more exact copies then has K
tied distances, which the model reads as the limit ``d -> inf`` (all neighbours at the
same radius): such points form a spurious very-high-dimensional component, limited only
by the parameter bounds (d ~ 38 for the clamped 2-D pendulum positions). A data
set whose points are all identical has ``s = 0`` and is rejected; under ``"exclude"`` a
point without K neighbours at a positive distance is rejected.

Shapes
------
``X`` is ``(N, D)`` (one trajectory or point set, e.g. a delay embedding), ``reference``
``(N', D)``; K-NN distances are ``(N, K)``; per-point outputs are ``(N,)`` or ``(N, M)``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from concurrent.futures import ThreadPoolExecutor
from numbers import Integral, Real
from typing import Any

import numpy as np
from scipy.special import logsumexp
from sklearn.base import BaseEstimator, DensityMixin
from sklearn.utils import check_random_state
from sklearn.utils._param_validation import Interval, InvalidParameterError, StrOptions
from sklearn.utils.validation import check_array, check_is_fitted, validate_data

from goalbayes._validation import check_int
from goalbayes.dimension.distribution import (
    check_distances,
    component_log_pdf,
    sufficient_statistics,
)
from goalbayes.dimension.em import MixtureFit, fit_weibull_gamma_mixture
from goalbayes.dimension.neighbors import knn_distances, usable_threads
from goalbayes.dimension.resources import FIT_LIMITS, check_fit_resources
from goalbayes.dimension.selection import CRITERIA, autocorrelation_time, select_fit

__all__ = ["WeibullGammaMixture", "reference_scale"]

#: ``False`` makes :meth:`WeibullGammaMixture.predict_many` the plain loop (each tree query
#: then threaded by scipy itself), the code path before it existed; for the benchmarks that
#: time the two side by side (benchmarks/speed_ratios.py).
_THREADED_SETS = True

_INTEGER_PARAMETERS = (
    "n_neighbors",
    "n_components",
    "max_components",
    "n_init",
    "max_iter",
    "theiler",
)


def reference_scale(reference: np.ndarray) -> float:
    """RMS distance of the ``(N, D)`` points to their centroid (the length unit)."""
    centred = reference - reference.mean(axis=0)
    return float(np.sqrt(np.einsum("ij,ij->", centred, centred) / reference.shape[0]))


class WeibullGammaMixture(DensityMixin, BaseEstimator):
    """Pointwise-dimension estimator: a Weibull-gamma mixture over K-NN distance vectors.

    Follows the :mod:`sklearn.mixture` API. ``fit(X)`` searches the neighbours of each
    point of ``X`` within ``X`` (self excluded). Every method that takes ``X`` also takes a
    ``reference`` set: ``None`` (default) searches the neighbours of each point of ``X``
    within ``X`` itself (completion, paper 4.2); an ``(N', D)`` array searches them there
    (recognition, paper 3.2; passing ``X`` itself as the reference object means
    self-reference, and with ``duplicates="exclude"`` a query point that also lies in the
    reference set skips its own copy at distance 0). See the module docstring for the
    scale / reference-size convention.

    With ``n_neighbors=1`` only ``log r_1`` is seen and ``d`` is not identified apart from
    the gamma shape (a component is then just a bump in the distribution of ``log r_1``
    of width ~1/d): use K >= 5 (the paper's setting is 10).

    Traps for scikit-learn users (model selection, cross-validation):

    * With ``reference=None`` and ``default_reference="self"`` (the default, the paper's
      completion semantics) ``predict``, ``score_samples`` and ``score`` search each
      row's neighbours *within the X passed*: a row's result depends on the rest of the
      batch, and a held-out fold scored this way is scored against itself, not against
      the training data (``cross_val_score`` then measures how well the fold describes
      itself). Pass ``reference=X_train``, or set ``default_reference="fit"``, which
      keeps the fitted points as ``reference_`` and scores every other X against them
      (subset-invariant; scikit-learn's ``check_methods_subset_invariance`` passes).
    * ``score`` is a log-density of the K-vector of scaled distances, so values for
      different ``n_neighbors`` live on different sample spaces (``R^K``) and are not
      comparable: it grows with K (each extra distance adds a density term), and a
      ``GridSearchCV`` over ``n_neighbors`` picks the largest K offered. Choose K by
      the task's own score (recognition accuracy, completion t) on held-out seeds
      (``notes/dimension_report.md``), and compare ``score`` only at equal K.
    * Rows are taken as a time series by ``theiler`` and ``autocorrelation_time="auto"``:
      shuffling the rows (``KFold(shuffle=True)``) changes both.

    Args:
        n_neighbors: K, the number of neighbour distances per point.
        n_components: A selection rule for M in ``1..max_components``, ``"aic"``
            (default) or ``"bic"`` (:mod:`goalbayes.dimension.selection`), or an int M.
        max_components: Largest M tried by a selection rule.
        n_init: Quantile / k-means++ starts per M (:mod:`goalbayes.dimension.em`).
        max_iter: EM steps of the selected start.
        tol: Convergence threshold on the change of the mean per-point log-likelihood.
        theiler: Theiler window (self-reference only): neighbours with ``|i - j| <= w``
            in row index are excluded. 0 (default) excludes only the point itself.
        scale: ``"rms"`` (default: distances divided by the RMS radius of the reference
            set), a positive float (a fixed length unit), or ``None`` (raw distances).
        duplicates: ``"exclude"`` (skip neighbours at distance 0) or ``"floor"`` (keep
            them at the floor); see "Zero distances" in the module docstring.
        distance_floor: Floor of the scaled distances.
        dimension_bounds: ``(d_min, d_max)`` for every component.
        random_state: Seed for the k-means++ restarts.
        autocorrelation_time: ``tau`` of the selection rule's effective sample size
            ``N / tau``: ``None`` (default: every point independent, the plain
            criterion), ``"auto"`` (estimated from the rows in time order), or a number
            ``>= 1`` (samples).
        default_reference: The neighbour reference of the methods when they get
            ``reference=None``: ``"self"`` (default: within the X passed) or ``"fit"``
            (the fitted points, kept as ``reference_``, as an explicit reference set: the
            fitted points themselves then skip their own copy at distance 0 under
            ``duplicates="exclude"``).

    Attributes:
        dimensions_: ``(M,)`` component dimensions, ascending (symbol m has ``d_m``).
        weights_: ``(M,)`` mixture weights.
        shapes_: ``(M,)`` gamma shapes ``a``.
        rates_: ``(M,)`` gamma rates ``b``, for distances in units of ``scale_`` and a
            reference set of ``n_reference_`` points.
        n_components_: M of the selected model (after pruning).
        aic_, bic_: ``(len(n_components_tried_),)`` plain AIC and BIC of each M tried.
        criterion_: ``(len(n_components_tried_),)`` the selection rule's values (with the
            effective sample size); equal to ``aic_`` by default.
        autocorrelation_time_: ``tau`` used (1.0 with ``autocorrelation_time=None``).
        n_effective_: ``N / tau``.
        n_components_tried_: ``(T,)`` the M tried (requested; a fit may prune below).
        converged_, n_iter_: Of the selected model's best run.
        lower_bound_: Mean per-point log-likelihood of the selected model.
        log_likelihood_history_: Mean per-point log-likelihood of every accepted EM state
            of the selected model (non-decreasing, except at a pruning).
        scale_: Length unit of the fit reference set (1.0 when ``scale=None``).
        n_reference_: Effective size of the fit reference set (``N - 1 - 2 theiler``).
        reference_: ``(N, D)`` the fitted points (``default_reference="fit"`` only).
        n_features_in_: D.
        fits_: The :class:`MixtureFit` of every M tried.

    Raises (``fit``): ValueError before any allocation when the estimated memory or time
    exceeds :data:`FIT_LIMITS` (the message says what would fit); a sweep expected to take
    longer than ``FIT_LIMITS["progress_seconds"]`` shows a progress bar on a terminal.
    """

    _parameter_constraints: dict = {
        "n_neighbors": [Interval(Integral, 1, None, closed="left")],
        "n_components": [Interval(Integral, 1, None, closed="left"), StrOptions(set(CRITERIA))],
        "max_components": [Interval(Integral, 1, None, closed="left")],
        "n_init": [Interval(Integral, 1, None, closed="left")],
        "max_iter": [Interval(Integral, 1, None, closed="left")],
        "tol": [Interval(Real, 0, None, closed="left")],
        "theiler": [Interval(Integral, 0, None, closed="left")],
        "scale": [None, StrOptions({"rms"}), Interval(Real, 0, math.inf, closed="neither")],
        "duplicates": [StrOptions({"exclude", "floor"})],
        "distance_floor": [Interval(Real, 0, 1, closed="neither")],
        "dimension_bounds": [tuple, list],
        "random_state": ["random_state"],
        "autocorrelation_time": [
            None,
            StrOptions({"auto"}),
            Interval(Real, 1, None, closed="left"),
        ],
        "default_reference": [StrOptions({"self", "fit"})],
    }

    def __init__(
        self,
        n_neighbors: int = 10,
        n_components: int | str = "aic",
        max_components: int = 8,
        n_init: int = 1,
        max_iter: int = 500,
        tol: float = 1e-6,
        theiler: int = 0,
        scale: str | float | None = "rms",
        duplicates: str = "exclude",
        distance_floor: float = 1e-8,
        dimension_bounds: tuple[float, float] = (0.01, 100.0),
        random_state: int | np.random.RandomState | None = None,
        autocorrelation_time: str | float | None = None,
        default_reference: str = "self",
    ) -> None:
        self.n_neighbors = n_neighbors
        self.n_components = n_components
        self.max_components = max_components
        self.n_init = n_init
        self.max_iter = max_iter
        self.tol = tol
        self.theiler = theiler
        self.scale = scale
        self.duplicates = duplicates
        self.distance_floor = distance_floor
        self.dimension_bounds = dimension_bounds
        self.random_state = random_state
        self.autocorrelation_time = autocorrelation_time
        self.default_reference = default_reference

    # ------------------------------------------------------------------ helpers
    def _check_params(self) -> None:
        """Declared constraints (scikit-learn's machinery), then what they cannot say."""
        self._validate_params()
        for name in _INTEGER_PARAMETERS:  # sklearn's Interval(Integral) admits bools
            if isinstance(getattr(self, name), bool):
                raise InvalidParameterError(
                    f"The {name!r} parameter of {type(self).__name__} must be an int, "
                    f"not a bool. Got {getattr(self, name)!r} instead."
                )
        d_lo, d_hi = (float(v) for v in self.dimension_bounds)
        if not 0 < d_lo < d_hi < math.inf:
            raise InvalidParameterError(
                "dimension_bounds must satisfy 0 < low < high < inf, got "
                f"{tuple(self.dimension_bounds)}"
            )

    def _scale_of(self, reference: np.ndarray) -> float:
        if self.scale is None:
            return 1.0
        if self.scale != "rms":
            return float(self.scale)
        s = reference_scale(reference)
        if not s > 0:
            raise ValueError(
                "all points of the reference set are identical: no length scale, no "
                "neighbour distances and no dimension can be estimated"
            )
        return s

    def _distances(
        self, X: np.ndarray, reference: np.ndarray | None, workers: int | None = None
    ) -> tuple[np.ndarray, int]:
        """Scaled, floored ``(N, K)`` distances and the effective reference size
        (``workers``: the tree query's threads, see :func:`knn_distances`)."""
        k = int(self.n_neighbors)
        if reference is None:
            ref, theiler, n_ref = X, int(self.theiler), X.shape[0] - 1 - 2 * int(self.theiler)
            if n_ref < k:
                raise ValueError(
                    f"X has {X.shape[0]} points, too few for n_neighbors={k} with "
                    f"self-exclusion and theiler={self.theiler}: need at least "
                    f"{k + 2 * int(self.theiler) + 1}"
                )
        else:
            ref, theiler, n_ref = reference, 0, reference.shape[0]
            if n_ref < k:
                raise ValueError(
                    f"the reference set has {n_ref} points, fewer than n_neighbors={k}"
                )
        s = self._scale_of(ref)
        dist = knn_distances(
            X,
            reference,
            k,
            theiler=theiler,
            exclude_zero=self.duplicates == "exclude",
            workers=workers,
        )
        dist /= s
        np.maximum(dist, float(self.distance_floor), out=dist)
        return dist, n_ref

    def _check_resources(self, X: np.ndarray, tried: list[int]) -> float:
        """Estimated seconds of the fit; ValueError before allocating if it cannot fit."""
        return check_fit_resources(
            n_points=X.shape[0],
            n_features=X.shape[1],
            n_neighbors=int(self.n_neighbors),
            theiler=int(self.theiler),
            components=tried,
            n_init=int(self.n_init),
            max_iter=int(self.max_iter),
        )

    @staticmethod
    def _progress(tried: list[int], seconds: float):
        """``tried`` itself, or a progress bar over it for a sweep expected to be long."""
        if len(tried) < 2 or seconds < FIT_LIMITS["progress_seconds"]:
            return tried
        from tqdm.auto import tqdm

        return tqdm(tried, desc="mixture components", unit="M", disable=None, leave=False)

    def neighbor_distances(self, X: Any, reference: Any = None) -> tuple[np.ndarray, int]:
        """The scaled, floored K-NN distances the likelihood sees.

        Args:
            X: ``(N, D)`` points.
            reference: ``None`` (self-reference) or ``(N', D)``.

        Returns:
            ``(N, K)`` distances in units of the reference set's scale, and its effective
            size (``N - 1 - 2 theiler`` or ``N'``).
        """
        self._check_params()
        X = check_array(X, dtype=np.float64, ensure_min_samples=2)
        ref = self._check_reference(X, reference, X.shape[1])
        return self._distances(X, ref)

    @staticmethod
    def _check_reference(X: Any, reference: Any, n_features: int) -> np.ndarray | None:
        if reference is None:
            return None
        ref = check_array(reference, dtype=np.float64, ensure_min_samples=1)
        if ref.shape[1] != n_features:
            raise ValueError(
                f"the reference set has {ref.shape[1]} features but X has {n_features}"
            )
        return ref

    def _validated(self, X: Any, reference: Any) -> tuple[np.ndarray, np.ndarray | None]:
        check_is_fitted(self)
        fitted_reference = reference is None and self.default_reference == "fit"
        if fitted_reference:
            reference = self.reference_
        self_ref = reference is None or (reference is X and not fitted_reference)
        X = validate_data(self, X, reset=False, dtype=np.float64)
        ref = None if self_ref else self._check_reference(X, reference, self.n_features_in_)
        return X, ref

    def _weighted_log_prob(self, X: np.ndarray, reference: np.ndarray | None) -> np.ndarray:
        """``(N, M)`` ``log pi_m + log p(r(x) | component m)`` with the rate adjusted."""
        return self._log_prob_of_distances(*self._distances(X, reference))

    def _log_prob_of_distances(self, dist: np.ndarray, n_ref: int) -> np.ndarray:
        sum_log_r, log_r_max = sufficient_statistics(dist)
        theta = np.log(np.stack([self.dimensions_, self.shapes_, self.rates_], axis=1))
        theta[:, 2] += math.log(self.n_reference_ / n_ref)  # b' = b N / N'
        out = component_log_pdf(sum_log_r, log_r_max, int(self.n_neighbors), theta).T
        out += np.log(self.weights_)
        if not np.isfinite(out).all():
            raise FloatingPointError("non-finite log-probabilities; this is a bug, please report")
        return out

    def log_prob_from_distances(self, distances: Any, n_reference: int) -> np.ndarray:
        """``(N, M)`` ``log pi_m + log p(r | m)`` of precomputed K-NN distances.

        For scoring one point set under several fitted mixtures with the same neighbour
        settings (``n_neighbors``, ``theiler``, ``scale``, ``duplicates``,
        ``distance_floor``): search the neighbours once with :meth:`neighbor_distances`
        and pass its output here; bit-identical to the methods that take ``X``.

        Args:
            distances: ``(N, K)`` scaled, floored distances from :meth:`neighbor_distances`.
            n_reference: The effective reference size it returned.

        Returns:
            ``(N, M)`` float64.
        """
        check_is_fitted(self)
        dist = check_distances(distances)
        if dist.shape[1] != int(self.n_neighbors):
            raise ValueError(
                f"distances have {dist.shape[1]} neighbours per row, the mixture "
                f"n_neighbors={self.n_neighbors}"
            )
        return self._log_prob_of_distances(dist, check_int("n_reference", n_reference, min=1))

    def predict_from_distances(self, distances: Any, n_reference: int) -> np.ndarray:
        """Symbols ``(N,)`` of precomputed distances (see :meth:`log_prob_from_distances`)."""
        return self.log_prob_from_distances(distances, n_reference).argmax(axis=1)

    # ------------------------------------------------------------------ API
    def fit(self, X: Any, y: Any = None) -> WeibullGammaMixture:
        """Fit the mixture to the K-NN distances of ``X`` within itself.

        Args:
            X: ``(N, D)`` points, ``N >= n_neighbors + 1 + 2 theiler``.
            y: Ignored.

        Returns:
            self.
        """
        self._check_params()
        X = validate_data(self, X, dtype=np.float64, ensure_min_samples=2)
        tried = self._tried(X.shape[0])
        seconds = self._check_resources(X, tried)
        self.scale_ = self._scale_of(X)
        dist, n_ref = self._distances(X, None)
        self._fit_rows(dist, n_ref, tried, seconds)
        if self.default_reference == "fit":
            self.reference_ = X
        return self

    def fit_distances(
        self, distances: Any, n_reference: int, *, n_features: int, scale: float = 1.0
    ) -> WeibullGammaMixture:
        """Fit the mixture to precomputed K-NN distance rows, exactly as :meth:`fit` would.

        For rows that no single point set yields, e.g. an alphabet fitted on the pooled
        rows of several movements, each searched within itself. ``fit(X)`` equals
        ``fit_distances(*neighbor_distances(X), n_features=D, scale=scale_)`` bit for bit
        (after ``fit`` has set the scale). No fitted points are kept: ``predict(X)`` then
        searches within ``X`` unless a reference set is given.

        Args:
            distances: ``(N, K)`` scaled, floored distances (``K = n_neighbors``), every
                row with reference size ``n_reference``.
            n_reference: The effective reference size of every row.
            n_features: D of the points the mixture will symbolise.
            scale: The length unit the distances were divided by (recorded as ``scale_``).

        Returns:
            self.
        """
        self._check_params()
        dist = check_array(distances, dtype=np.float64, ensure_min_samples=2)
        if dist.shape[1] != int(self.n_neighbors):
            raise ValueError(
                f"distances have {dist.shape[1]} neighbours per row, n_neighbors={self.n_neighbors}"
            )
        n_features = check_int("n_features", n_features, min=1)
        n_reference = check_int("n_reference", n_reference, min=int(self.n_neighbors))
        tried = self._tried(dist.shape[0])
        seconds = check_fit_resources(
            n_points=dist.shape[0],
            n_features=n_features,
            n_neighbors=int(self.n_neighbors),
            theiler=int(self.theiler),
            components=tried,
            n_init=int(self.n_init),
            max_iter=int(self.max_iter),
        )
        self.n_features_in_ = n_features
        self.scale_ = float(scale)
        self._fit_rows(dist, n_reference, tried, seconds)
        self.reference_ = None
        return self

    def _tried(self, n: int) -> list[int]:
        """The component counts the sweep fits on ``n`` rows."""
        if isinstance(self.n_components, str):
            return list(range(1, min(int(self.max_components), n) + 1))
        return [int(self.n_components)]

    def _fit_rows(self, dist: np.ndarray, n_ref: int, tried: list[int], seconds: float) -> None:
        """The sweep over ``tried`` on ``(N, K)`` distances, the selection and the attributes."""
        n = dist.shape[0]
        self.n_reference_ = int(n_ref)
        if self.autocorrelation_time is None:
            tau = 1.0
        elif self.autocorrelation_time == "auto":
            tau = autocorrelation_time(dist)
        else:
            tau = float(self.autocorrelation_time)
        rng = check_random_state(self.random_state)
        fits: list[MixtureFit] = []
        for m in self._progress(tried, seconds):
            prev = fits[-1] if fits and fits[-1].n_components == m - 1 else None
            fits.append(
                fit_weibull_gamma_mixture(
                    dist,
                    m,
                    n_init=int(self.n_init),
                    max_iter=int(self.max_iter),
                    tol=float(self.tol),
                    dimension_bounds=tuple(self.dimension_bounds),
                    random_state=rng,
                    previous=prev,
                )
            )
        criterion = self.n_components if isinstance(self.n_components, str) else "aic"
        # Smallest criterion; among equal values (pruned duplicates), the fewest components.
        best, values = select_fit(fits, n, criterion, tau)
        fit = fits[best]
        self.fits_ = fits
        self.aic_ = np.array([f.aic for f in fits])
        self.bic_ = select_fit(fits, n, "bic")[1]
        self.criterion_ = values
        self.autocorrelation_time_ = tau
        self.n_effective_ = n / tau
        self.n_components_tried_ = np.array(tried)
        self.n_components_ = fit.n_components
        self.dimensions_ = fit.dimensions
        self.weights_ = fit.weights
        self.shapes_ = fit.shapes
        self.rates_ = fit.rates
        self.converged_ = fit.converged
        self.n_iter_ = fit.n_iter
        self.lower_bound_ = fit.log_likelihood / n
        self.log_likelihood_history_ = np.array(fit.history)

    def predict_proba(self, X: Any, reference: Any = None) -> np.ndarray:
        """Posterior component probabilities ``P_m(x)``.

        Args:
            X: ``(N, D)`` points.
            reference: ``None`` (neighbours within ``X``) or an ``(N', D)`` reference set.

        Returns:
            ``(N, M)``, rows sum to 1, columns in ascending-dimension order.
        """
        X, ref = self._validated(X, reference)
        wlp = self._weighted_log_prob(X, ref)
        return np.exp(wlp - logsumexp(wlp, axis=1, keepdims=True))

    def predict(self, X: Any, reference: Any = None) -> np.ndarray:
        """Symbols ``s = argmax_m P_m(x)`` (paper eq. 4.1), ``(N,)`` int64 in ``0..M-1``."""
        X, ref = self._validated(X, reference)
        return self._weighted_log_prob(X, ref).argmax(axis=1)

    def predict_many(self, Xs: Sequence[Any], *, threads: int | None = None) -> list[np.ndarray]:
        """``[predict(X) for X in Xs]``, each point set its own reference set, in threads.

        The point sets (e.g. the candidates of a goal table, each searched within itself)
        are independent, so they are spread over a thread pool, one whole set per task (its
        tree built and queried on one thread: the KD-tree query and numpy's kernels release
        the GIL). Bit-identical to the loop, in the same order, for any thread count.

        Args:
            Xs: ``(N_i, D)`` point sets.
            threads: Threads; ``None``: :func:`~goalbayes.dimension.neighbors.default_workers`
                (``OMP_NUM_THREADS`` when set, else the usable cores); 1 runs the plain loop.

        Returns:
            One ``(N_i,)`` int64 symbol array per set.
        """
        check_is_fitted(self)
        if self.default_reference == "fit":  # every set against the fitted one
            return [self.predict(X) for X in Xs]
        n = usable_threads(threads, len(Xs))
        if n == 1 or not _THREADED_SETS:
            return [self.predict(X) for X in Xs]

        def one(X: Any) -> np.ndarray:
            X, _ = self._validated(X, None)
            return self._log_prob_of_distances(*self._distances(X, None, workers=1)).argmax(axis=1)

        with ThreadPoolExecutor(max_workers=n) as pool:
            return list(pool.map(one, Xs))

    def fit_predict(self, X: Any, y: Any = None) -> np.ndarray:
        """``fit(X)`` then ``predict(X)``; ``(N,)`` symbols."""
        return self.fit(X).predict(X)

    def pointwise_dimension(self, X: Any, reference: Any = None) -> np.ndarray:
        """Posterior-mean pointwise dimension ``sum_m P_m(x) d_m``, ``(N,)``."""
        return self.predict_proba(X, reference) @ self.dimensions_

    def score_samples(self, X: Any, reference: Any = None) -> np.ndarray:
        """Log-density of each point's scaled K-NN distance vector, ``(N,)``.

        This is a density of the *distances* (in units of the reference scale), not of
        ``X`` itself; it is invariant to rescaling the data.
        """
        X, ref = self._validated(X, reference)
        return logsumexp(self._weighted_log_prob(X, ref), axis=1)

    def score(self, X: Any, y: Any = None, reference: Any = None) -> float:
        """Mean of :meth:`score_samples`."""
        return float(self.score_samples(X, reference).mean())
