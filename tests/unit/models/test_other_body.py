"""Goal inference by an imitator with another body (models/other_body.py, issue 29).

Small runs: goal-failed pendulum demonstrations of 20 s (theta_min = pi/8, 5 s dropped,
seed 5), goals 0, 0.3, 0.6 with 2 candidate actions of 20 s each (seed 7), K 10, at most 3
symbols. The slow tests use 40-s demonstrations and 4 candidates.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from goalbayes.diagnostics import compare
from goalbayes.models.goal import infer_goal
from goalbayes.models.goal_table import build_likelihood_table
from goalbayes.models.other_body import (
    body_measures,
    check_invariance,
    infer_bodies,
    pool_alphabet,
)
from goalbayes.sim import Pendulum, ReachController, TwoLinkArm, simulate
from goalbayes.symbols.likelihood import DoFLikelihood
from goalbayes.symbols.method import DEFAULT
from goalbayes.workflow import DemonstrationConfig

TM = math.pi / 8
GOALS = [0.0, 0.3, 0.6]
METHOD = DEFAULT.replace(n_neighbors=10, max_components=3, num_actions=2)
SMALL = {"method": METHOD, "duration": 20.0, "transient": 5.0, "seed": 7}
MASS4 = Pendulum(mass=4.0, theta_min=TM)


@pytest.fixture(scope="module")
def demo():
    cfg = DemonstrationConfig(theta_min=TM, duration=20.0, transient=5.0)
    return cfg.demonstration(0.0, 5)


@pytest.fixture(scope="module")
def mass4_post(demo):
    return infer_goal(demo, body=MASS4, grid=GOALS, **SMALL)


def test_same_body_is_the_plain_method_bit_for_bit(demo):
    """The default leaves the same body exactly as body_invariance='none' (the method
    before issue 29): same concentrations, log-likelihoods and kinematic table."""
    same = Pendulum(theta_min=TM)
    default = build_likelihood_table(demo, body=same, axes={"G": GOALS}, **SMALL)
    plain = build_likelihood_table(
        demo, body=same, axes={"G": GOALS}, body_invariance="none", **SMALL
    )
    assert default.info["body_invariance"]["measures"] == []
    assert default.info["body_invariance"]["reason"] == "same body as the demonstrator"
    np.testing.assert_array_equal(default.concentration, plain.concentration)
    np.testing.assert_array_equal(default.log_lik, plain.log_lik)
    np.testing.assert_array_equal(default.kinematic.mu, plain.kinematic.mu)


def test_different_body_uses_the_measures_by_default(mass4_post):
    """A mass-4 imitator estimates its torque noise (truth m l^2 = 4 makes its angles as
    noisy as the demonstrator's; seed 5, 15 s of demonstration: within 15 %) and pools the
    alphabet; the record is in the posterior's settings."""
    rec = mass4_post.settings["body_invariance"]
    assert rec["setting"] == "different"
    assert rec["measures"] == ["alphabet", "noise", "time"]
    assert rec["alphabet"] == "pooled" and rec["alphabet_share"] == 1.0
    assert rec["sample_step"] is None  # same length: same natural time
    assert 4.0 * 0.85 < rec["noise_factor"] < 4.0 * 1.15
    assert 0.0 <= mass4_post.prob_infeasible() <= 1.0


def test_plain_method_is_one_argument_away(demo):
    post = infer_goal(demo, body=MASS4, grid=GOALS, body_invariance="none", **SMALL)
    rec = post.settings["body_invariance"]
    assert rec["measures"] == [] and rec["alphabet"] == "demonstration"
    assert rec["noise_factor"] is None


def test_compare_refuses_imitators_with_their_own_alphabets(demo, mass4_post):
    """Each pooled alphabet counts the demonstration's swings in other symbols: compare
    must refuse, naming the reason and what would work."""
    plain = infer_goal(demo, body=Pendulum(theta_min=TM), grid=GOALS, **SMALL)
    with pytest.raises(ValueError, match="alphabet pooled") as err:
        compare({"same": plain, "mass4": mass4_post})
    assert "infer_bodies" in str(err.value) and "\n" not in str(err.value)


def test_bad_settings_are_refused():
    with pytest.raises(ValueError, match="body_invariance must be one of"):
        check_invariance("yes", None, 1.0)
    with pytest.raises(ValueError, match="invariance_measures"):
        check_invariance("different", ("speed",), 1.0)
    with pytest.raises(ValueError, match="alphabet_share"):
        check_invariance("different", None, 0.0)


def test_which_bodies_get_the_measures():
    demo_body = Pendulum(theta_min=TM)
    measures = ("alphabet", "noise", "time")
    assert body_measures(demo_body, MASS4, "different", measures)[0] == measures
    assert body_measures(demo_body, demo_body, "different", measures)[0] == ()
    assert body_measures(demo_body, demo_body, "all", measures)[0] == measures
    assert body_measures(demo_body, MASS4, "none", measures)[0] == ()
    assert body_measures(demo_body, MASS4, "different", measures, latent_body=True)[0] == ()
    arm, longer = TwoLinkArm(), TwoLinkArm(link1=0.35, link2=0.35)
    assert body_measures(arm, longer, "different", measures, pendulum=False)[0] == ("alphabet",)
    assert body_measures(arm, arm, "different", measures, pendulum=False)[0] == ()


def test_pool_alphabet_refuses_short_candidates(demo):
    lik = DoFLikelihood.fit(demo, method=METHOD, random_state=0)
    pos = demo.positions().numpy()
    with pytest.raises(ValueError, match="at least as long as the demonstration"):
        pool_alphabet(lik, pos.reshape(-1, 2), pos.reshape(1, -1, 2)[:, :100], seed=0)


def test_latent_length_axis_keeps_working(demo):
    """grid={"G", "length"}: the body is a hypothesis, so no measure applies (one alphabet
    for every hypothesis); the posterior has both axes and sums to 1."""
    post = infer_goal(demo, grid={"G": GOALS, "length": [1.0, 2.0]}, **SMALL)
    rec = post.settings["body_invariance"]
    assert rec["measures"] == [] and rec["reason"].startswith("latent body axes")
    lengths, probs = post.marginal("length")
    np.testing.assert_allclose(lengths, [1.0, 2.0])
    assert abs(probs.sum() - 1.0) < 1e-9


@pytest.mark.slow
def test_infer_bodies_compares_on_one_alphabet(demo):
    """infer_bodies symbolises the demonstration once, so compare ranks the imitators; the
    posteriors still carry each body's noise measure."""
    posts = infer_bodies(
        demo,
        {"same": Pendulum(theta_min=TM), "mass4": MASS4},
        grid=GOALS,
        method=METHOD,
        duration=20.0,
        transient=5.0,
        seed=7,
    )
    np.testing.assert_array_equal(
        posts["same"].observed["transitions"], posts["mass4"].observed["transitions"]
    )
    assert posts["mass4"].settings["body_invariance"]["alphabet"] == "given"
    assert posts["mass4"].settings["body_invariance"]["noise_factor"] > 2.0
    table = compare(posts)
    assert set(table.index) == {"same", "mass4"}
    attrs = posts["mass4"].to_inference_data(predictive=False).attrs
    assert attrs["setting_body_invariance_measures"] == "alphabet, noise, time"
    assert attrs["setting_shared_alphabet"] == "mass4, same"


@pytest.mark.slow
def test_arm_of_other_links_pools_the_alphabet():
    """An imitator arm of other link lengths pools the alphabet (the arm's only measure);
    the same arm runs the plain method."""
    arm = TwoLinkArm(goal_grid=(0.34, 0.46, 4))
    longer = TwoLinkArm(link1=0.35, link2=0.35, goal_grid=(0.34, 0.46, 4))
    demo = simulate(arm, ReachController(goal=0.5), duration=7.0, seed=3, drop=1.0)
    kw = {"num_trials": 2, "duration": 7.0, "transient": 1.0, "seed": 5}
    post = infer_goal(demo, body=longer, **kw)
    assert post.settings["body_invariance"]["alphabet"] == "pooled"
    assert post.settings["body_invariance"]["measures"] == ["alphabet"]
    same = infer_goal(demo, body=arm, **kw)
    assert same.settings["body_invariance"]["measures"] == []
