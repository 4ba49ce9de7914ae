"""``WeibullGammaMixture.fit_distances`` is ``fit`` on precomputed rows (bit for bit)."""

from __future__ import annotations

import numpy as np
import pytest

from goalbayes.dimension import WeibullGammaMixture

FITTED = ("dimensions_", "weights_", "shapes_", "rates_", "aic_", "bic_", "criterion_")


@pytest.mark.parametrize(
    "settings", [{}, {"autocorrelation_time": "auto"}, {"n_components": 3}, {"theiler": 2}]
)
def test_fit_distances_equals_fit(settings):
    # seed 3: 300 points on a plane in R^3 (dimension 2), K = 5, M <= 4; exact equality
    rng = np.random.default_rng(3)
    X = np.c_[rng.normal(size=(300, 2)), np.zeros((300, 1))]
    a = WeibullGammaMixture(n_neighbors=5, max_components=4, random_state=0, **settings).fit(X)
    dist, n_ref = a._distances(X, None)
    b = WeibullGammaMixture(n_neighbors=5, max_components=4, random_state=0, **settings)
    b.fit_distances(dist, n_ref, n_features=3, scale=a.scale_)
    assert (b.n_components_, b.n_reference_, b.scale_) == (
        a.n_components_,
        a.n_reference_,
        a.scale_,
    )
    for name in FITTED:
        np.testing.assert_array_equal(getattr(b, name), getattr(a, name), err_msg=name)
    np.testing.assert_array_equal(b.predict(X, reference=X), a.predict(X, reference=X))
    assert b.reference_ is None


def test_fit_distances_refuses_rows_of_another_k():
    rows = np.ones((50, 4))
    with pytest.raises(ValueError, match="4 neighbours per row, n_neighbors=5"):
        WeibullGammaMixture(n_neighbors=5).fit_distances(rows, 49, n_features=2)
    with pytest.raises(ValueError, match="n_reference"):
        WeibullGammaMixture(n_neighbors=5).fit_distances(np.ones((50, 5)), 3, n_features=2)
