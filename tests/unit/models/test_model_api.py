"""infer_goal's models by name and as a user's callable; the IRL model through GoalPosterior;
comparison of models on the observed sites they share (issue 13)."""

from __future__ import annotations

import math

import numpy as np
import pyro
import pyro.distributions as dist
import pytest
import torch

from goalbayes.diagnostics import compare, exact_loo
from goalbayes.inference import OBS_PLATE, GoalPosterior
from goalbayes.models import irl as birl
from goalbayes.models.goal import build_likelihood_table, infer_goal
from goalbayes.models.kinematic import turning_points
from goalbayes.sim import EnergyController, Pendulum, simulate

TM = math.pi / 8
GOALS = np.round(np.arange(10) * 0.1, 10)
FAST = dict(num_trials=3, duration=30.0, transient=5.0)
IRL_FAST = dict(tiles=(16, 16), samples_per_tile=8)


@pytest.fixture(scope="module")
def achieved():
    body = Pendulum(theta_min=TM)
    demo = simulate(body, EnergyController(0.6), duration=40.0, seed=3, backend="numba")
    demo = demo.drop(5.0)
    return demo, build_likelihood_table(demo, axes={"G": GOALS}, seed=11, **FAST)


def apex_model(demonstration, grid=(0.3, 0.5, 0.6, 0.7), continuous=False):
    """A user's model: each swing's apex is Normal(G, 0.05) (the documented convention)."""
    apex, _ = turning_points(demonstration.theta.reshape(-1).numpy(), TM)
    if continuous:
        g = pyro.sample("G", dist.Uniform(0.0, 0.9))
    else:
        g_idx = pyro.sample(
            "G",
            dist.Categorical(torch.ones(len(grid)) / len(grid)),
            infer={"enumerate": "parallel", "values": torch.tensor(grid)},
        )
        g = torch.tensor(grid)[g_idx]
    with pyro.plate(OBS_PLATE, len(apex)):
        pyro.sample("apex", dist.Normal(g, 0.05), obs=torch.as_tensor(apex, dtype=torch.float32))


def test_user_model_with_every_engine(achieved):
    demo, _ = achieved
    grid = infer_goal(demo, model=apex_model)
    assert isinstance(grid, GoalPosterior) and grid.engine == "grid"
    assert grid.map() == pytest.approx(0.6)
    assert grid.prob_infeasible() == pytest.approx(grid.prob_below(TM))
    assert set(grid.site_log_lik) == {"apex"}
    np.testing.assert_allclose(grid.site_log_lik["apex"], grid.log_lik)
    for engine in ("importance", "svi"):
        post = infer_goal(
            demo, model=apex_model, engine=engine, continuous=True, num_samples=400, svi_steps=200
        )
        assert abs(post.mean() - 0.6) < 0.05, engine
    with pytest.raises(ValueError, match="does not take grid"):
        infer_goal(demo, model=apex_model, grid=GOALS)
    with pytest.raises(ValueError, match="not enumerable"):
        infer_goal(demo, model=apex_model, continuous=True)


def test_named_models_and_errors(achieved):
    demo, tab = achieved
    with pytest.raises(ValueError, match="model"):
        infer_goal(demo, table=tab, model="nonsense")
    with pytest.raises(ValueError, match="engine='grid'"):
        infer_goal(demo, model="irl", engine="svi", **IRL_FAST)
    with pytest.raises(ValueError, match="does not take table"):
        infer_goal(demo, model="irl", table=tab)
    for model in ("dof", "kinematic", "composite"):
        post = infer_goal(demo, table=tab, model=model)
        np.testing.assert_allclose(sum(post.site_log_lik.values()), post.log_lik)
    comp = infer_goal(demo, table=tab, model="composite")
    assert set(comp.site_log_lik) == {"transitions", "hit", "apex"}


def test_irl_model_through_goal_posterior(achieved):
    demo, _ = achieved
    grid = [0.0, 0.2, 0.4, 0.6, 0.8]
    post = infer_goal(demo, model="irl", grid=grid, **IRL_FAST)
    with pytest.warns(FutureWarning, match="deprecated"):  # the old route, kept as a check
        old = birl.irl_goal_posterior(demo, grid, **IRL_FAST)
    g, p = post.marginal("G")
    np.testing.assert_allclose(g, grid)
    np.testing.assert_allclose(p, old.probs, atol=1e-10)
    assert post.mean() == pytest.approx(old.mean)
    assert post.prob_infeasible() == pytest.approx(old.prob_below_theta_min)
    assert post.log_lik.shape[1] == old.evidence.num_pairs
    assert np.isfinite(exact_loo(post)["elpd_loo"])
    prior = infer_goal(demo, model="irl", prior=dist.Uniform(0.0, 0.5), **IRL_FAST)
    assert prior.values["G"].max() == pytest.approx(0.5)  # the default grid, restricted


def test_compare_on_shared_sites(achieved):
    demo, tab = achieved
    posts = {m: infer_goal(demo, table=tab, model=m) for m in ("dof", "kinematic", "composite")}
    on_transitions = compare({"dof": posts["dof"], "composite": posts["composite"]},
                             sites=["transitions"])  # fmt: skip
    assert set(on_transitions.index) == {"dof", "composite"}
    on_turns = compare(
        {"kinematic": posts["kinematic"], "composite": posts["composite"]}, sites=["hit", "apex"]
    )
    assert on_turns.loc["composite", "elpd_loo"] > on_turns.loc["kinematic", "elpd_loo"] - 50
    with pytest.raises(ValueError, match="no observed site 'transitions'"):
        compare({"dof": posts["dof"], "kinematic": posts["kinematic"]}, sites=["transitions"])
    # the dof part of the composite's LOO: exact LOO of that site alone
    elpd = exact_loo(posts["composite"], sites=["transitions"])
    assert np.isfinite(elpd["elpd_loo"])


def test_turning_point_models_refine_the_grid_without_crossing_the_barrier(achieved):
    demo, tab = achieved
    fine = tab.refine(5)
    g = fine.axes["G"]
    near = (g > 0.3) & (g < TM)
    assert near.any()
    np.testing.assert_allclose(fine.kinematic.hit_prob[near], tab.kinematic.hit_prob[3])
    above = (g >= TM) & (g < 0.4)
    np.testing.assert_allclose(fine.kinematic.hit_prob[above], tab.kinematic.hit_prob[4])
    post = infer_goal(demo, table=tab, model="composite")
    assert len(post.values["G"]) == (len(GOALS) - 1) * 10 + 1  # the default refine, 10
    assert len(infer_goal(demo, table=tab, model="composite", refine=1).values["G"]) == len(GOALS)
    assert len(infer_goal(demo, table=tab).values["G"]) == len(GOALS)  # dof: not refined
    with pytest.raises(ValueError, match="refine"):
        infer_goal(demo, table=tab, model="composite", refine=0)
