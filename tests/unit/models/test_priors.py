"""Every torch/Pyro prior with a support inside the goal range works with every engine.

Before the fix a plain ``torch.distributions.Uniform(0., 0.9)`` failed three ways: the
default grid lost G = 0.9 to the float32 bound 0.89999998 ("support [0, 0.9] outside [0,
0.85]"), a given table's G = 0.9 was "outside the prior's support", and the sampling
engines called the torch distribution ("'Uniform' object is not callable"). Tiny table
(4 goals, 2 candidates of 20 s, seed 11); the assertions are structural (exact zero
masses, normalisation, support), not numbers of the posterior.
"""

from __future__ import annotations

import math

import numpy as np
import pyro.distributions as pdist
import pytest
import torch

from goalbayes.models.goal import build_likelihood_table, infer_goal
from goalbayes.models.goal_table import default_goal_grid
from goalbayes.models.inputs import goal_axes
from goalbayes.models.priors import ScaledBeta, as_pyro, check_prior, parse_prior
from goalbayes.sim import EnergyController, Pendulum, simulate

TM = math.pi / 8
GOALS = np.array([0.0, 0.3, 0.6, 0.9])
TINY = dict(num_trials=2, duration=20.0, transient=5.0)


@pytest.fixture(scope="module")
def tiny():
    demo = simulate(Pendulum(theta_min=TM), EnergyController(0.0), duration=25.0, seed=3)
    demo = demo.drop(5.0)
    table = build_likelihood_table(demo, axes={"G": GOALS}, seed=11, progress=False, **TINY)
    return demo, table


def test_float32_uniform_keeps_the_default_grid():
    # error 1: the default grid restricted to the float32 support dropped G = 0.9
    prior = torch.distributions.Uniform(0.0, 0.9)
    grid = goal_axes(None, prior)["G"]
    np.testing.assert_array_equal(grid, default_goal_grid())
    check_prior(prior, "G", grid)
    # a support between grid points keeps the points that bracket it
    grid = goal_axes(None, pdist.Uniform(0.12, 0.52))["G"]
    assert grid[0] == pytest.approx(0.1) and grid[-1] == pytest.approx(0.55)


@pytest.mark.parametrize(
    "engine", ["grid", pytest.param("svi", marks=pytest.mark.slow), "importance"]
)  # "'Uniform' object is not callable" came from both sampling engines: importance shows it
def test_plain_torch_uniform_works_with_every_engine(tiny, engine):
    demo, table = tiny
    post = infer_goal(
        demo, table=table, prior=torch.distributions.Uniform(0.0, 0.9), engine=engine,
        num_samples=20, svi_steps=3, progress=False,
    )  # fmt: skip
    g = post.values["G"]
    assert (g >= 0).all() and (g <= 0.9 + 1e-6).all()
    assert 0.0 <= post.prob_infeasible() <= 1.0
    if engine == "grid":  # error 2: G = 0.9 was "outside the prior's support"
        np.testing.assert_allclose(post.prior_weights, np.full(4, 0.25))


def test_narrow_prior_on_a_wider_table_gives_zero_mass_outside(tiny):
    demo, table = tiny
    post = infer_goal(demo, table=table, prior=torch.distributions.Uniform(0.0, 0.5))
    assert post.prior_weights[2] == 0.0 and post.prior_weights[3] == 0.0
    assert post.prob_below(0.5) == 1.0  # exactly: zero prior mass stays zero


def test_as_pyro_and_text_priors():
    p = as_pyro(torch.distributions.Beta(2.0, 3.0))
    assert callable(p) and isinstance(p, torch.distributions.Beta)
    assert p.expand([3]).batch_shape == (3,)
    same = pdist.Uniform(0.0, 1.0)
    assert as_pyro(same) is same
    assert parse_prior("uniform", (0.0, 0.9)) is None
    b = parse_prior("beta:1,3", (0.0, 0.9))
    assert isinstance(b, ScaledBeta) and (b.low, b.high) == (0.0, 0.9)
    u = parse_prior("uniform:0,0.6", (0.0, 0.9))
    assert float(u.high) == pytest.approx(0.6)
    for bad in ("beta:0,1", "uniform:0.5,0.2", "uniform:0,2", "normal:0,1", "beta:1"):
        with pytest.raises(ValueError, match="uniform:A,B"):
            parse_prior(bad, (0.0, 0.9))


def test_misspelled_keyword_is_blamed_on_infer_goal(tiny):
    demo, table = tiny
    with pytest.raises(TypeError, match=r"infer_goal\(\).*'num_trail'.*did you mean 'num_trials'"):
        infer_goal(demo, num_trail=3)


def test_probabilities_are_clipped(tiny):
    demo, table = tiny
    post = infer_goal(demo, table=table, progress=False)
    # normalised weights whose plain float sum is 1.0000000000000002
    w = np.array(
        [0.28519340013876326, 0.41544149201097713, 0.21284248132159728, 0.08652262652866242]
    )
    assert w.sum() > 1.0  # the precondition of the old print
    object.__setattr__(post, "weights", w)  # bypass the frozen posterior's normalisation
    object.__setattr__(post, "infeasible", lambda v: np.ones(len(v["G"]), dtype=bool))
    assert post.prob_infeasible() == 1.0 and post.cdf(10.0) == 1.0 and post.prob_below(10.0) == 1.0
    # 1999 of 2000 equal weights (an SVI posterior) printed 0.9994999999999996
    object.__setattr__(post, "weights", np.full(2000, 1 / 2000) / np.full(2000, 1 / 2000).sum())
    object.__setattr__(post, "values", {"G": np.arange(2000.0)})
    assert repr(post.prob_below(1999.0)) == "0.9995"


def test_svi_progress_on_request_only(tiny, capsys):
    demo, table = tiny
    kw = dict(table=table, engine="svi", svi_steps=2, num_samples=10)
    infer_goal(demo, progress=True, **kw)
    assert "SVI" in capsys.readouterr().err
    infer_goal(demo, progress=False, **kw)
    assert "SVI" not in capsys.readouterr().err
