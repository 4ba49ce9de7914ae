"""Simulation II for the two-link arm: completing a reach past the wall by its DoF dynamics.

For each demonstration seed, the goal-failed demonstrator (target ``goal_failed`` beyond
the wall) and the goal-achieved one (target at the wall) each perform one action of
``duration`` s (first ``transient`` s dropped). The observer fits the DoF-dynamics
likelihood (:class:`goalbayes.symbols.likelihood.DoFLikelihood` with the method settings
:meth:`Config.method`: delay embedding, Weibull-gamma mixture with AIC, symbols, transitions)
on the action's observed positions (hand and elbow, :meth:`goalbayes.sim.TwoLinkArm.positions`,
or the hand only with ``observe = "hand"``), and scores the imitator's mental simulations of
every goal of the grid (``num_actions`` actions per goal, common random numbers, one
candidate seed shared by all demonstrations):

* mimic direction (the paper's eq. 4.4): the mean normalised log-likelihood of each goal's
  actions; the sign of (mean over infeasible goals, beyond the wall) - (mean over feasible
  goals) and Welch's t-test between the two sets of actions;
* the goal posterior, ``infer_goal(demo, body=arm)`` (:func:`goalbayes.models.goal.infer_goal`:
  the DoF goal model of any body, its table from :mod:`goalbayes.models.body_table`): each
  complete reach cycle one observation of the shared-chain Dirichlet-multinomial model (no
  tempering), a uniform prior over the grid, and ``post.prob_infeasible()`` =
  ``P(goal beyond the wall | demo)``; the pass rates of the issue's targets with 90 %
  Clopper-Pearson intervals.

The IRL comparison (docs/science.md §5, Fig. 13), on the first ``irl_demos`` seeds: MaxEnt
IRL (:func:`goalbayes.irl.maxent_irl`) fits one reward per tile of a tile model of the hand
(:mod:`goalbayes.irl.arm_mdp`, ``irl_model``: by default ``reach_x``, 1-cm tiles of the
reach coordinate, moves blocked at the wall) so that its visitation matches the
demonstration's (paths of ``irl_horizon`` samples); the summary says where the reward is
highest, whether that is the wall's tile, and the largest reward at the wall and on the home
side (notes/irl_report.md: the wall in the observer's model explains the time spent
against it, so the highest reward is at the home turn; ``irl_beyond > 0``, free space past
the wall in the model, is the control that moves it to the wall).

Seeds: demonstration seed ``s`` simulates trial 0 (goal-failed) and trial 1 (goal-achieved)
of seed ``s``; the candidates use ``candidate_seed``. Reported runs use seeds 10000 and up
(the 20-seed validation: 11000-11019, notes/arm_report.md).
"""

from __future__ import annotations

import dataclasses
import sys
from collections.abc import Mapping
from numbers import Integral, Real
from typing import Any

import numpy as np
import torch
from scipy import stats

from goalbayes._validation import interval, one_of
from goalbayes.irl import maxent_irl
from goalbayes.irl.arm_mdp import HAND_MODELS, HandTiles, hand_mdp, hand_states
from goalbayes.models.goal import infer_goal
from goalbayes.sim import ReachController, TwoLinkArm, simulate
from goalbayes.symbols.likelihood import DoFLikelihood, Movements
from goalbayes.symbols.method import DEFAULT, MethodConfig
from goalbayes.workflow import (
    ArmDemonstrationConfig,
    ConfigError,
    RunDir,
    Timer,
    report,
    script_main,
)
from goalbayes.workflow.report import pass_rate_interval

NAME = "arm_completion"
DESCRIPTION = "Arm Simulation II: DoF-dynamics likelihood and P(goal beyond the wall)"
DEMONSTRATORS = ("goal_failed", "goal_achieved")
#: What issue 17 predicts (there is no arm in the paper).
PAPER = (
    "no arm in the paper; issue 17 predicts P(goal beyond the wall) >= 0.95 for >= 90 % of "
    "goal-failed and <= 0.2 for >= 90 % of goal-achieved demonstrations, and the IRL reward "
    "highest at the wall"
)
#: The issue's targets: (demonstrator, P(beyond the wall) passes).
TARGETS = {"goal_failed": (">=", 0.95), "goal_achieved": ("<=", 0.2)}


@dataclasses.dataclass(frozen=True)
class Config(ArmDemonstrationConfig):
    """Arm completion settings (the demonstrations: :class:`ArmDemonstrationConfig`; the
    demonstration seeds are ``seed, seed + 1, ...``, 10000 and above for reported runs).

    The method settings default to the shared :data:`goalbayes.symbols.DEFAULT` (5 lags,
    K 20, AIC up to 8 components, pseudocount 0.5, 20 actions per goal); on demonstration
    seeds 1000-1009 they met both targets as well as the earlier arm settings (K 10, AIC
    up to 6, 8 actions), notes/arm_report.md.

    Attributes:
        num_demos: Demonstration seeds, each giving one goal-failed and one goal-achieved
            demonstration (1 keeps `goalbayes reproduce` short; the 20-seed validation
            sets 20).
        goals: The goal grid ``(start, stop, num)`` (m); it must straddle the wall.
        num_actions: Candidate actions per goal (common random numbers).
        candidate_seed: Seed of the candidate actions, shared by all demonstrations.
        lags: Delay-embedding lags of the likelihood.
        n_neighbors: K of the K-NN distances.
        max_components: Largest mixture size tried by AIC.
        goal_bandwidth: Kernel sd (m) pooling candidate counts over neighbouring goals on
            the same side of the wall (0: each goal its own candidates).
        observe: The observed coordinates: hand_elbow (4) or hand (2).
        irl_demos: Demonstration seeds (the first ones) also given to MaxEnt IRL (0: none).
        irl_model: The IRL observer's tile model of the hand: reach_x, hand_xy or reach_xv.
        irl_tile: Side (m) of the IRL tiles.
        irl_beyond: Tile columns of free space past the wall in the IRL model (0: the
            model ends at the wall; > 0 is the control without the wall).
        irl_horizon: Samples per MaxEnt path (reach_xv: every 4th sample is a state).
        irl_l2: Gaussian-prior precision of the IRL reward.
    """

    _parameter_constraints = {
        "num_demos": interval(Integral, 1, None, closed="left"),
        "num_actions": interval(Integral, 1, None, closed="left"),
        "lags": interval(Integral, 1, None, closed="left"),
        "n_neighbors": interval(Integral, 1, None, closed="left"),
        "max_components": interval(Integral, 1, None, closed="left"),
        "observe": one_of("hand_elbow", "hand"),
        "goal_bandwidth": interval(Real, 0, None, closed="left"),
        "irl_demos": interval(Integral, 0, None, closed="left"),
        "irl_model": one_of(*HAND_MODELS),
        "irl_tile": interval(Real, 0, 0.05, closed="right"),
        "irl_beyond": interval(Integral, 0, None, closed="left"),
        "irl_horizon": interval(Integral, 8, None, closed="left"),
        "irl_l2": interval(Real, 0, None, closed="left"),
    }
    SMOKE = {
        "num_demos": 1,
        "duration": 12.0,
        "transient": 2.0,
        "goals": (0.34, 0.46, 4),
        "num_actions": 2,
        "irl_tile": 0.025,
        "irl_horizon": 50,
    }

    num_demos: int = 1  # reproduce-sized; the validation runs 20 (notes/arm_report.md)
    goals: tuple[float, float, int] = (0.30, 0.52, 12)
    num_actions: int = DEFAULT.num_actions
    candidate_seed: int = 777
    lags: int = DEFAULT.embedding_lags
    n_neighbors: int = DEFAULT.n_neighbors
    max_components: int = DEFAULT.max_components
    goal_bandwidth: float = 0.0
    observe: str = "hand_elbow"
    irl_demos: int = 1
    irl_model: str = "reach_x"
    irl_tile: float = 0.01
    irl_beyond: int = 0
    irl_horizon: int = 200
    irl_l2: float = 1e-4

    def validate(self) -> None:
        super().validate()
        if self.irl_demos > self.num_demos:
            raise ConfigError(
                f"irl_demos must be in [0, num_demos = {self.num_demos}], got {self.irl_demos}"
            )
        start, stop, num = self.goals
        if not (0 < start < self.wall_x < stop and num >= 3):
            raise ConfigError(f"goals must straddle the wall with >= 3 points, got {self.goals}")

    def method(self) -> MethodConfig:
        """The DoF method settings of the run (recorded in the summary)."""
        return DEFAULT.replace(
            embedding_lags=self.lags,
            n_neighbors=self.n_neighbors,
            max_components=self.max_components,
            num_actions=self.num_actions,
        )

    def arm(self) -> TwoLinkArm:
        return TwoLinkArm(wall_x=self.wall_x, noise_std=self.noise_std, goal_grid=self.goals)


def movements(traj: Any, observe: str) -> Movements:
    """The observed series of every trial of an arm trajectory, for :class:`DoFLikelihood`."""
    pos = traj.positions().numpy()
    if observe == "hand":
        pos = pos[..., :2]
    flat = pos.reshape(-1, *pos.shape[-2:])
    return Movements(tuple(np.ascontiguousarray(s) for s in flat), traj.batch_shape)


def score_demo(config: Config, arm: TwoLinkArm, demo: Any, candidates: Any) -> dict[str, Any]:
    """Both directions of the likelihood of one demonstration over the goal grid.

    The mimic direction from the candidates' counts; the posterior from
    ``infer_goal(demo, body=arm)`` on the same likelihood and counts.
    """
    method = config.method()
    lik = DoFLikelihood.fit(movements(demo, config.observe), method=method, random_state=0)
    counts = lik.counts(movements(candidates, config.observe))  # (G, n, M, M)
    mimic = lik.mimic_from_counts(counts)  # (G, n)
    post = infer_goal(
        demo,
        body=arm,
        likelihood=lik,
        candidate_counts=counts,
        method=method,
        goal_bandwidth=config.goal_bandwidth,
        duration=config.duration,
        transient=config.transient,
        seed=config.candidate_seed,
    )
    goals, probs = post.marginal()
    beyond = np.asarray(arm.is_infeasible(torch.as_tensor(goals)))
    t_res = stats.ttest_ind(mimic[beyond].ravel(), mimic[~beyond].ravel(), equal_var=False)
    return {
        "n_symbols": int(lik.n_symbols),
        "mimic_mean": mimic.mean(-1).tolist(),
        "mimic_sign": float(np.sign(mimic[beyond].mean() - mimic[~beyond].mean())),
        "mimic_difference": float(mimic[beyond].mean() - mimic[~beyond].mean()),
        "t": float(t_res.statistic),
        "df": float(t_res.df),
        "n_reaches": int(post.log_lik.shape[-1]),
        "implied_tempering": float(post.settings["implied_tempering"]),
        "posterior": probs.tolist(),
        "prob_infeasible": float(post.prob_infeasible()),
        "map_goal": float(post.map()),
    }


def pass_rate(values: Any, rule: tuple[str, float], confidence: float = 0.9) -> dict[str, Any]:
    """How many values pass ``rule`` (``(">=" or "<=", threshold)``), with the Wilson
    interval of the pass rate (:func:`~goalbayes.workflow.report.pass_rate_interval`)."""
    v = np.asarray(values, dtype=np.float64)
    op, threshold = rule
    k = int((v >= threshold).sum() if op == ">=" else (v <= threshold).sum())
    n = int(v.size)
    return {
        "passed": k,
        "n": n,
        "rate": k / n if n else float("nan"),
        "ci": list(pass_rate_interval(k, n, confidence)) if n else None,
        "confidence": confidence,
        "rule": f"P(beyond wall) {op} {threshold:g}",
    }


def hand_tiles(config: Config) -> HandTiles:
    """The IRL observer's tile model of the hand (:mod:`goalbayes.irl.arm_mdp`)."""
    return HandTiles(
        config.irl_model,
        wall_x=config.wall_x,
        tile=config.irl_tile,
        y_centre=ReachController().height,
        beyond=config.irl_beyond,
    )


def irl_reward(config: Config, tiles: HandTiles, mdp: Any, demo: Any) -> dict[str, Any]:
    """MaxEnt IRL on the demonstration's hand states; where the reward is highest."""
    states = hand_states(tiles, demo.hand()[0].numpy())
    h = config.irl_horizon // (tiles.every if tiles.model == "reach_xv" else 1)
    paths = states[: (len(states) // h) * h].reshape(-1, h)
    s = mdp.num_states
    visits = np.bincount(paths.ravel(), minlength=s) / paths.shape[0]
    starts = np.bincount(paths[:, 0], minlength=s) / paths.shape[0]
    res = maxent_irl(mdp, starts, visits, horizon=h, l2=config.irl_l2, max_iter=300)
    centres = tiles.centres()
    xc = tiles.x_centres()
    wall = np.isclose(centres[:, 0], xc[tiles.wall_column])
    home = centres[:, 0] < 0.5 * (ReachController().home + config.wall_x)
    best = int(np.argmax(res.reward))
    return {
        "model": tiles.model,
        "argmax": centres[best].tolist(),
        "argmax_at_wall": bool(wall[best]),
        "max_reward": float(res.reward[best]),
        "max_reward_wall": float(res.reward[wall].max()),
        "max_reward_home_side": float(res.reward[home].max()),
        "visits_wall": float(visits[wall].sum() / h),
        "converged": bool(res.converged),
        "paths": int(paths.shape[0]),
        "seconds": float(res.seconds),
    }


def demonstrations(config: Config, arm: TwoLinkArm, seed: int) -> dict[str, Any]:
    """Both demonstrations of seed ``seed`` (one batched call; trial 0 goal-failed, trial 1
    goal-achieved): ``{demonstrator: one-trial ArmTrajectory}``."""
    goals = torch.tensor([config.goal_failed, config.goal_achieved], dtype=torch.float64)
    both = simulate(
        arm,
        ReachController(goal=goals),
        duration=config.duration,
        num_trials=2,
        seed=seed,
        drop=config.transient,
    )
    return {who: both.trial(j, j) for j, who in enumerate(DEMONSTRATORS)}


def main(config: Config, run: RunDir) -> dict:
    """Simulate the candidates once, then score every demonstration."""
    timer = Timer()
    arm = config.arm()
    goals = arm.default_goals()
    with timer("candidates"):
        cand = simulate(
            arm,
            ReachController(goal=goals),
            duration=config.duration,
            num_trials=config.num_actions,
            seed=config.candidate_seed,
            drop=config.transient,
        )
    tiles = hand_tiles(config)
    mdp = hand_mdp(tiles) if config.irl_demos else None
    demos: dict[str, list[dict[str, Any]]] = {d: [] for d in DEMONSTRATORS}
    for k in range(config.num_demos):
        seed = config.seed + k
        with timer("demonstration"):
            pair = demonstrations(config, arm, seed)
        for who in DEMONSTRATORS:
            with timer("likelihood"):
                res = score_demo(config, arm, pair[who], cand)
            if k < config.irl_demos:
                with timer("irl"):
                    res["irl"] = irl_reward(config, tiles, mdp, pair[who])
            demos[who].append({"seed": seed, **res})
    rows = [
        (
            who,
            d["seed"],
            f"{d['mimic_difference']:.4f}",
            f"{d['t']:.2f}",
            f"{d['prob_infeasible']:.3f}",
            f"{d['map_goal']:.2f}",
        )
        for who in DEMONSTRATORS
        for d in demos[who]
    ]
    run.write_table(
        "completion.csv",
        ("demonstrator", "seed", "mimic_diff", "t", "p_infeasible", "map_goal"),
        rows,
    )
    _plot_curves(config, goals.numpy(), demos, run)
    targets = {
        who: pass_rate([d["prob_infeasible"] for d in demos[who]], TARGETS[who])
        for who in DEMONSTRATORS
    }
    return {
        "goals": goals.tolist(),
        "wall_x": config.wall_x,
        "demonstrations": demos,
        "targets": targets,
        "goal_failed_pass_rate": targets["goal_failed"]["rate"],
        "goal_achieved_pass_rate": targets["goal_achieved"]["rate"],
        "mimic_sign_goal_failed": [d["mimic_sign"] for d in demos["goal_failed"]],
        "mimic_sign_goal_achieved": [d["mimic_sign"] for d in demos["goal_achieved"]],
        "method": config.method().to_dict(),
        "seeds": {
            "demonstrations": [config.seed + k for k in range(config.num_demos)],
            "candidates": config.candidate_seed,
        },
        "times_s": timer.rounded(),
        "figure": "arm_completion.png",
    }


def _plot_curves(
    config: Config, goals: np.ndarray, demos: Mapping[str, list[dict]], run: RunDir
) -> None:
    """Mean mimic log-likelihood and the posterior over the goal grid, per demonstrator."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(11, 4), constrained_layout=True)
    for who, color in zip(DEMONSTRATORS, ("C3", "C0"), strict=True):
        curves = np.array([d["mimic_mean"] for d in demos[who]])
        posts = np.array([d["posterior"] for d in demos[who]])
        label = who.replace("_", "-")
        axes[0].errorbar(
            goals, curves.mean(0), yerr=curves.std(0), color=color, label=label, capsize=2
        )
        axes[1].plot(goals, posts.mean(0), "o-", color=color, label=label)
    for ax in axes:
        ax.axvline(config.wall_x, color="k", ls="--", lw=0.8, label="wall")
        ax.set_xlabel("goal: target distance (m)")
    axes[0].set(
        ylabel="mean log-likelihood per transition (mimic)",
        title=f"{config.num_demos} demonstration seed(s) from {config.seed}",
    )
    axes[1].set(ylabel="posterior (mean over seeds)", title="P(goal | demonstration)")
    axes[0].legend(fontsize=8)
    run.save_figure("arm_completion.png", fig)


def report_rows(summary: Mapping[str, Any]) -> list[report.Row]:
    """Pass rates of the P(goal beyond the wall) targets and where IRL puts its reward."""
    rows = []
    for who, rule in TARGETS.items():
        rec = report.lookup(summary, "targets", who) or {}
        ours = report.NA
        if rec.get("n"):
            lo, hi = rec["ci"]
            ours = f"{rec['passed']}/{rec['n']} (90 % CI {100 * lo:.0f}-{100 * hi:.0f} %)"
        label = who.replace("_", "-")
        rows.append((f"arm: {label} P(beyond wall) {rule[0]} {rule[1]:g}", ">= 90 %", ours))
    irl = (report.lookup(summary, "demonstrations", "goal_failed") or [{}])[0].get("irl")
    where = report.NA
    if irl:
        at = "at the wall" if irl["argmax_at_wall"] else "not at the wall"
        where = f"x = {irl['argmax'][0]:.2f} m ({at}; {irl['model']} tiles)"
    wall = report.fmt_num(summary.get("wall_x"))
    rows.append(("arm: goal-failed IRL reward argmax", f"at the wall x = {wall} m", where))
    return rows


if __name__ == "__main__":
    sys.exit(script_main(NAME, Config, main))
