"""Pointwise dimension: K-NN distances, the Weibull-gamma law, its EM mixture and estimator.

docs/science.md §4.1. Layout (one-way imports, top to bottom):

* :mod:`~goalbayes.dimension.neighbors`: K-NN distances within a reference set;
* :mod:`~goalbayes.dimension.distribution`: the Weibull-gamma law (Pyro distribution and
  numpy twin), parameter guards, the local (Hill) dimension;
* :mod:`~goalbayes.dimension.em`: EM for the mixture (``fit_weibull_gamma_mixture``);
* :mod:`~goalbayes.dimension.selection`: choosing M (AIC, BIC, effective sample size);
* :mod:`~goalbayes.dimension.resources`: work and memory of a fit, checked up front;
* :mod:`~goalbayes.dimension.mixture`: the scikit-learn estimator ``WeibullGammaMixture``
  (scale and reference-size normalisation, model selection over M).
"""

from goalbayes.dimension.distribution import (
    LOG_RATE_BOUNDS,
    SHAPE_BOUNDS,
    WeibullGamma,
    inverse_trigamma,
    local_dimension,
    weibull_gamma_log_prob,
)
from goalbayes.dimension.em import MixtureFit, fit_weibull_gamma_mixture
from goalbayes.dimension.mixture import WeibullGammaMixture, reference_scale
from goalbayes.dimension.neighbors import as_points, default_workers, knn_distances
from goalbayes.dimension.resources import FIT_LIMITS
from goalbayes.dimension.selection import (
    CRITERIA,
    autocorrelation_time,
    information_criterion,
    select_fit,
)

__all__ = [
    "CRITERIA",
    "FIT_LIMITS",
    "LOG_RATE_BOUNDS",
    "SHAPE_BOUNDS",
    "MixtureFit",
    "WeibullGamma",
    "WeibullGammaMixture",
    "as_points",
    "autocorrelation_time",
    "default_workers",
    "fit_weibull_gamma_mixture",
    "information_criterion",
    "inverse_trigamma",
    "knn_distances",
    "local_dimension",
    "reference_scale",
    "select_fit",
    "weibull_gamma_log_prob",
]
