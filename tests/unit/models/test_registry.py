"""One path through goal inference: the model registry, the frozen posterior built in one
step, the one infeasible predicate, and the deprecated routes' warnings (issue 21).

Everything here is instant: no table is built (the infer_goal calls fail or warn before
any simulation); the numbers of each model through the path are tested in test_goal.py,
test_model_api.py and test_body_table.py.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

import goalbayes
from goalbayes.inference import EngineResult, GoalPosterior, InfeasibleGoals, run_engine
from goalbayes.models import irl as birl
from goalbayes.models.goal import infer_goal
from goalbayes.models.registry import BODY_KINDS, GOAL_MODELS, MODELS, GoalModel, user_model
from goalbayes.names import BACKENDS, ENGINES
from goalbayes.sim import Pendulum, TwoLinkArm


def _result(**fields) -> EngineResult:
    base = dict(
        values={"G": np.array([0.0, 0.5])},
        weights=np.array([0.25, 0.75]),
        log_lik=np.zeros((2, 3)),
        site_log_lik={"y": np.zeros((2, 3))},
        prior_values={"G": np.array([0.0, 0.5])},
        prior_weights=np.array([0.5, 0.5]),
        engine="grid",
        settings={"axes": ["G"]},
        constant_data={"grid_shape": np.array([2])},
    )
    return EngineResult(**(base | fields))


def test_every_model_is_one_declaration():
    assert MODELS == tuple(GOAL_MODELS) == ("dof", "kinematic", "composite", "irl")
    for name, spec in GOAL_MODELS.items():
        assert isinstance(spec, GoalModel) and spec.name == name
        assert set(spec.bodies) <= set(BODY_KINDS) and "pendulum" in spec.bodies
        assert spec.observation_sites and spec.observation
        assert spec.program("grid") is spec.grid_program
    assert GOAL_MODELS["irl"].engines == ("grid",)
    assert GOAL_MODELS["dof"].engines == ENGINES
    assert [m for m, s in GOAL_MODELS.items() if "body" in s.bodies] == ["dof"]
    assert GOAL_MODELS["composite"].observation_sites == ("transitions", "hit", "apex")
    with pytest.raises(ValueError, match="engine='grid'"):
        GOAL_MODELS["irl"].program("svi")
    with pytest.raises(ValueError, match="bodies"):
        GoalModel("x", print, None, ("y",), "y", bodies={"robot": print})


def test_a_user_program_is_a_declaration_too():
    def my_model(demonstration):
        pass

    spec = user_model(my_model)
    assert spec.name == "my_model" and spec.engines == ENGINES
    assert spec.program("svi") is my_model and list(spec.bodies) == ["pendulum"]


def test_model_and_body_support_come_from_the_registry():
    arm = TwoLinkArm(goal_grid=(0.34, 0.46, 4))
    for model in ("kinematic", "composite", "irl"):
        with pytest.raises(ValueError, match="a TwoLinkArm takes model='dof'"):
            infer_goal(object(), body=arm, model=model)
    with pytest.raises(ValueError, match="model must be one of 'dof', 'kinematic'"):
        infer_goal(object(), model="nonsense")
    with pytest.raises(ValueError, match="engine"):
        infer_goal(object(), engine="nuts")
    with pytest.raises(ValueError, match="follow goalbayes.sim.Body"):
        infer_goal(object(), body=object())


def test_the_posterior_is_built_complete_and_frozen():
    sites = {"a": np.full((2, 3), -1.0), "b": np.full((2, 3), -0.5)}
    post = GoalPosterior.from_engine(
        _result(),
        site_log_lik=sites,
        observed={"y": np.ones(3)},
        infeasible=InfeasibleGoals(Pendulum(theta_min=0.2)),
        settings={"model": "m"},
        constant_data={"grid_G": np.array([0.0, 0.5])},
    )
    np.testing.assert_array_equal(post.log_lik, np.full((2, 3), -1.5))  # the sites' sum
    assert list(post.site_log_lik) == ["a", "b"]
    assert post.settings == {"axes": ["G"], "model": "m"}
    assert list(post.constant_data) == ["grid_shape", "grid_G"]
    assert post.prob_infeasible() == 0.25
    with pytest.raises(dataclasses.FrozenInstanceError):
        post.infeasible = None
    plain = GoalPosterior.from_engine(_result())  # the engine's own terms
    assert list(plain.site_log_lik) == ["y"] and plain.infeasible is None
    with pytest.raises(ValueError, match="declares no infeasible region"):
        plain.prob_infeasible()


def test_one_infeasible_predicate_for_every_body():
    pend = InfeasibleGoals(Pendulum(theta_min=0.3))
    g = np.array([0.0, 0.3 - 1e-6, 0.3, 0.6])
    np.testing.assert_array_equal(pend({"G": g}), [True, True, False, False])
    # a latent barrier: each atom's own theta_min
    tm = np.array([0.5, 0.1, 0.5, 0.7])
    np.testing.assert_array_equal(pend({"G": g, "theta_min": tm}), [True, False, True, True])
    arm = TwoLinkArm(goal_grid=(0.34, 0.46, 4))
    goals = arm.default_goals().numpy()
    np.testing.assert_array_equal(InfeasibleGoals(arm)({"G": goals}), goals > arm.wall_x)


def test_run_engine_is_the_one_dispatch():
    with pytest.raises(ValueError, match="engine must be one of 'grid', 'svi', 'importance'"):
        run_engine("nuts", print)
    assert BACKENDS == ("eager", "compiled", "numba")


def test_deprecated_routes_warn_and_name_the_replacement():
    import goalbayes.inference as inference
    import goalbayes.inference.posterior as posterior

    for module in (inference, posterior):
        with pytest.warns(FutureWarning, match="use goalbayes.GoalPosterior"):
            assert module.Posterior is GoalPosterior
    with pytest.warns(FutureWarning, match="use model='dof'"):
        with pytest.raises(ValueError, match="Trajectory"):
            infer_goal(np.zeros(10), model="default")
    with pytest.warns(FutureWarning, match=r"infer_goal\(demo, model='irl'\)"):
        with pytest.raises(ValueError, match="give a trajectory"):
            birl.irl_goal_posterior(None)
    evidence = birl.IRLEvidence(
        grid=np.array([0.0, 0.5]),
        rationality=np.array([1.0]),
        action_prior=np.array([0.0]),
        log_likelihood=np.array([[[-2.0]], [[-1.0]]]),
        num_pairs=1,
        theta_min=math.pi / 8,
        mdp=None,
        sweeps=0,
    )
    with pytest.warns(FutureWarning, match=r"infer_goal\(demo, model='irl'\)"):
        probs = birl.enumerated_goal_posterior(evidence)
    np.testing.assert_allclose(probs, [1 / (1 + math.e), math.e / (1 + math.e)], rtol=1e-12)


def test_goal_posterior_and_load_series_are_top_level():
    assert {"GoalPosterior", "load_series", "infer_goal"} <= set(goalbayes.__all__)
    assert goalbayes.GoalPosterior is GoalPosterior
    from goalbayes.sim.io import load_series

    assert goalbayes.load_series is load_series
