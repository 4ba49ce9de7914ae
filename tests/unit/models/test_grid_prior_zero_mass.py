"""A grid point with zero prior mass keeps zero posterior mass, however strong the likelihood.

``Categorical(probs)`` floors a zero probability at float eps (about 2e-16), so an enumerated
site built from probabilities gave a zero-prior atom posterior mass once its likelihood
ratio passed 1e16: the two hypotheses of the goal-posterior job (prior on G < theta_min vs
on G >= theta_min) then had the same posterior and the same elpd.
"""

from types import SimpleNamespace

import numpy as np
import pyro
import torch
from pyro.ops.indexing import Vindex

from goalbayes.inference import enumerate_posterior
from goalbayes.models.goal_table import grid_sites


def _model(table, priors, loglik):
    (idx,) = grid_sites(table, priors)
    n = loglik.shape[-1]
    with pyro.plate("observations", n):
        pyro.factor("obs", Vindex(loglik)[idx, torch.arange(n)])


def test_zero_prior_mass_survives_a_likelihood_ratio_of_1e40():
    grid = np.linspace(0.0, 0.9, 19)
    table = SimpleNamespace(axes={"G": grid})
    below = torch.as_tensor((grid < 0.39).astype(float))
    prior = (1.0 - below) / (1.0 - below).sum()  # mass only on G >= 0.39
    # three observations, each favouring G < 0.39 by 31 nats (a ratio of e^93 ~ 1e40 in all)
    loglik = torch.where(below.bool(), 0.0, -31.0).to(torch.float64)[:, None].expand(19, 3)
    post = enumerate_posterior(_model, table, {"G": prior}, loglik)
    goals, probs = post.marginal("G")
    assert probs[goals < 0.39].sum() == 0.0
    np.testing.assert_allclose(probs[goals >= 0.39], 1.0 / 11, rtol=1e-12)
