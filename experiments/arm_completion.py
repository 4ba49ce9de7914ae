"""Simulation II for the two-link arm: completing a reach past the wall by its DoF dynamics.

For each demonstration seed, the goal-failed demonstrator (target ``goal_failed`` beyond
the wall) and the goal-achieved one (target at the wall) each perform one action of
``duration`` s (first ``transient`` s dropped). The observer fits the DoF-dynamics
likelihood (:class:`goalbayes.symbols.likelihood.DoFLikelihood`: delay embedding with
``lags`` lags, Weibull-gamma mixture with AIC, symbols, transitions) on the action's
observed positions (hand and elbow, :meth:`goalbayes.sim.arm.ArmTrajectory.positions`, or
the hand only with ``observe = "hand"``), and scores the imitator's mental simulations of
every goal of the grid (``num_actions`` actions per goal, common random numbers, one
candidate seed shared by all demonstrations):

* mimic direction (the paper's eq. 4.4): the mean normalised log-likelihood of each goal's
  actions; the sign of (mean over infeasible goals, beyond the wall) - (mean over feasible
  goals) and Welch's t-test between the two sets of actions;
* model direction (docs/science.md §4.3): each complete reach of the demonstration is one
  observation scored under each goal's pooled Markov chain, tempered by ``1 / L`` (``L`` the
  mean symbol run length, as the pendulum's goal model), a uniform prior over the grid, and
  the posterior ``P(goal beyond the wall | demo)``.

The IRL comparison (docs/science.md §5, Fig. 13), on the first ``irl_demos`` seeds: MaxEnt
IRL (:func:`goalbayes.irl.maxent_irl`) fits one reward per hand-position tile of a gridworld
model of the hand (:func:`hand_gridworld`: moves to neighbouring tiles, blocked at the wall)
so that its visitation matches the demonstration's (paths of ``irl_horizon`` samples); the
summary says where the reward is highest, overall and among the tiles of the reach's end
(``x >=`` the grid's first goal), and its value at the goal-failed target beyond the wall.

Seeds: demonstration seed ``s`` simulates trial 0 (goal-failed) and trial 1 (goal-achieved)
of seed ``s``; the candidates use ``candidate_seed``. Reported runs use seeds 10000 and up.
"""

from __future__ import annotations

import dataclasses
import sys
from collections.abc import Mapping
from typing import Any

import numpy as np
import scipy.sparse as sp
from scipy import stats

from goalbayes.irl import TabularMDP, maxent_irl
from goalbayes.sim.arm import ReachController, TwoLinkArm, simulate_arm
from goalbayes.symbols.likelihood import DoFLikelihood, Movements
from goalbayes.symbols.transitions import transition_counts
from goalbayes.workflow import (
    ArmDemonstrationConfig,
    ConfigError,
    RunDir,
    Timer,
    report,
    script_main,
)

NAME = "arm_completion"
DESCRIPTION = "Arm Simulation II: DoF-dynamics likelihood and P(goal beyond the wall)"
DEMONSTRATORS = ("goal_failed", "goal_achieved")


@dataclasses.dataclass(frozen=True)
class Config(ArmDemonstrationConfig):
    """Arm completion settings (the demonstrations: :class:`ArmDemonstrationConfig`; the
    demonstration seeds are ``seed, seed + 1, ...``, 10000 and above for reported runs).

    Attributes:
        num_demos: Demonstration seeds, each giving one goal-failed and one goal-achieved
            demonstration.
        goals: The goal grid ``(start, stop, num)`` (m); it must straddle the wall.
        num_actions: Candidate actions per goal (common random numbers).
        candidate_seed: Seed of the candidate actions, shared by all demonstrations.
        lags: Delay-embedding lags of the likelihood.
        n_neighbors: K of the K-NN distances.
        max_components: Largest mixture size tried by AIC.
        observe: The observed coordinates: hand_elbow (4) or hand (2).
        irl_demos: Demonstration seeds (the first ones) also given to MaxEnt IRL (0: none).
        irl_tile: Side (m) of the square hand-position tiles of the IRL gridworld.
        irl_horizon: States per MaxEnt path (samples of the demonstration, dt apart).
        irl_l2: Gaussian-prior precision of the IRL reward.
    """

    num_demos: int = 3
    goals: tuple[float, float, int] = (0.30, 0.52, 12)
    num_actions: int = 8
    candidate_seed: int = 777
    lags: int = 5
    n_neighbors: int = 10
    max_components: int = 6
    observe: str = "hand_elbow"
    irl_demos: int = 1
    irl_tile: float = 0.01
    irl_horizon: int = 200
    irl_l2: float = 1e-4

    def validate(self) -> None:
        super().validate()
        for name in ("num_demos", "num_actions", "lags", "n_neighbors", "max_components"):
            if getattr(self, name) < 1:
                raise ConfigError(f"{name} must be >= 1, got {getattr(self, name)}")
        if self.observe not in ("hand_elbow", "hand"):
            raise ConfigError(f"observe must be 'hand_elbow' or 'hand', got {self.observe!r}")
        if self.irl_demos < 0 or self.irl_demos > self.num_demos:
            raise ConfigError(f"irl_demos must be in [0, num_demos], got {self.irl_demos}")
        if not (0 < self.irl_tile <= 0.05 and self.irl_horizon >= 2 and self.irl_l2 >= 0):
            raise ConfigError("irl_tile must be in (0, 0.05], irl_horizon >= 2, irl_l2 >= 0")
        start, stop, num = self.goals
        if not (0 < start < self.wall_x < stop and num >= 3):
            raise ConfigError(f"goals must straddle the wall with >= 3 points, got {self.goals}")

    def smoke(self) -> Config:
        return dataclasses.replace(
            self,
            num_demos=1,
            duration=12.0,
            transient=2.0,
            goals=(0.34, 0.46, 4),
            num_actions=2,
            irl_tile=0.025,
            irl_horizon=50,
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


def reach_observations(likelihood: DoFLikelihood, demo: Any) -> np.ndarray:
    """``(n_reaches, M, M)`` transition counts of each complete reach cycle of the demo."""
    symbols = likelihood.demo_symbols[0]
    t = demo.time.numpy()[: len(symbols)] + float(demo.offset[0])
    cycle = np.floor(t / demo.controller.period)
    edges = np.flatnonzero(np.diff(cycle)) + 1
    segments = [s for s in np.split(symbols, edges)[1:-1] if len(s) >= 2]
    if len(segments) < 2:
        raise ValueError(f"the demonstration has {len(segments)} complete reach(es); need 2")
    return np.stack([transition_counts(s, likelihood.n_symbols) for s in segments])


def score_demo(config: Config, demo: Any, candidates: Any, goals: np.ndarray) -> dict[str, Any]:
    """Both directions of the likelihood of one demonstration over the goal grid."""
    lik = DoFLikelihood.fit(
        movements(demo, config.observe),
        embedding_lags=config.lags,
        n_neighbors=config.n_neighbors,
        max_components=config.max_components,
        random_state=0,
    )
    counts = lik.counts(movements(candidates, config.observe))  # (G, n, M, M)
    mimic = lik.mimic_from_counts(counts)  # (G, n)
    obs = reach_observations(lik, demo)
    model = lik.model_from_counts(counts, observation_counts=obs)  # (G, n_obs)
    sym = np.concatenate(lik.demo_symbols)
    tau = 1.0 / (len(sym) / max(int(np.count_nonzero(np.diff(sym))), 1))
    log_post = tau * model.sum(-1)
    post = np.exp(log_post - log_post.max())
    post /= post.sum()
    beyond = goals > config.wall_x
    t_res = stats.ttest_ind(mimic[beyond].ravel(), mimic[~beyond].ravel(), equal_var=False)
    return {
        "n_symbols": int(lik.n_symbols),
        "mimic_mean": mimic.mean(-1).tolist(),
        "mimic_sign": float(np.sign(mimic[beyond].mean() - mimic[~beyond].mean())),
        "mimic_difference": float(mimic[beyond].mean() - mimic[~beyond].mean()),
        "t": float(t_res.statistic),
        "df": float(t_res.df),
        "tempering": float(tau),
        "n_reaches": int(obs.shape[0]),
        "posterior": post.tolist(),
        "prob_infeasible": float(post[beyond].sum()),
        "map_goal": float(goals[int(np.argmax(post))]),
    }


def hand_gridworld(config: Config, arm: TwoLinkArm) -> tuple[TabularMDP, np.ndarray]:
    """The IRL observer's model of the hand: a gridworld of ``irl_tile`` squares.

    Tiles cover ``x in [0, l1 + l2]`` and the reach height +- 0.25 m, centred so that the wall
    runs through the middle of a column; that column and the ones before it are the
    reachable tiles. Nine deterministic actions move the hand to a neighbouring tile (or
    keep it); a move off the grid or beyond the wall keeps it where it is.

    Returns:
        The MDP (``S = nx * ny`` states, tile ``i * ny + j``) and the ``(S, 2)`` tile centres.
    """
    w = config.irl_tile
    x0 = config.wall_x - (np.floor(config.wall_x / w) + 0.5) * w  # the wall mid-column
    nx = int(np.ceil((arm.link1 + arm.link2 - x0) / w))
    height = ReachController().height
    y0, ny = height - 0.25, int(np.ceil(0.5 / w))
    ii, jj = np.meshgrid(np.arange(nx), np.arange(ny), indexing="ij")
    ii, jj = ii.ravel(), jj.ravel()
    centres = np.stack([x0 + (ii + 0.5) * w, y0 + (jj + 0.5) * w], axis=1)
    rows, cols = [], []
    for a, (di, dj) in enumerate((di, dj) for di in (-1, 0, 1) for dj in (-1, 0, 1)):
        ni, nj = ii + di, jj + dj
        ok = (ni >= 0) & (ni < nx) & (nj >= 0) & (nj < ny)
        ok &= x0 + (ni + 0.5) * w <= config.wall_x + 1e-12
        rows.append(np.arange(ii.size) * 9 + a)
        cols.append(np.where(ok, ni * ny + nj, ii * ny + jj))
    rows, cols = np.concatenate(rows), np.concatenate(cols)
    p = sp.csr_matrix((np.ones(rows.size), (rows, cols)), shape=(ii.size * 9, ii.size))
    mdp = TabularMDP(p, 9, info={"x0": x0, "y0": y0, "nx": nx, "ny": ny, "tile": w})
    return mdp, centres


def irl_reward(config: Config, mdp: TabularMDP, centres: np.ndarray, demo: Any) -> dict:
    """MaxEnt IRL on the demonstration's hand tiles; where the reward is highest."""
    info = mdp.info
    hand = demo.hand()[0].numpy()
    i = np.clip(np.floor((hand[:, 0] - info["x0"]) / info["tile"]).astype(int), 0, info["nx"] - 1)
    j = np.clip(np.floor((hand[:, 1] - info["y0"]) / info["tile"]).astype(int), 0, info["ny"] - 1)
    states = i * info["ny"] + j
    h = config.irl_horizon
    paths = states[: (len(states) // h) * h].reshape(-1, h)
    s = mdp.num_states
    visits = np.bincount(paths.ravel(), minlength=s) / paths.shape[0]
    starts = np.bincount(paths[:, 0], minlength=s) / paths.shape[0]
    res = maxent_irl(mdp, starts, visits, horizon=h, l2=config.irl_l2, max_iter=300)
    reach_end = centres[:, 0] >= config.goals[0]
    best, best_end = (
        int(np.argmax(res.reward)),
        int(np.argmax(np.where(reach_end, res.reward, -np.inf))),
    )
    goal_tile = int(
        np.argmin(((centres - [config.goal_failed, ReachController().height]) ** 2).sum(1))
    )
    return {
        "argmax_xy": centres[best].tolist(),
        "argmax_reach_end_xy": centres[best_end].tolist(),
        "max_reward": float(res.reward[best]),
        "max_reward_reach_end": float(res.reward[best_end]),
        "reward_at_goal_failed_target": float(res.reward[goal_tile]),
        "converged": bool(res.converged),
        "paths": int(paths.shape[0]),
        "seconds": float(res.seconds),
    }


def main(config: Config, run: RunDir) -> dict:
    """Simulate the candidates once, then score every demonstration."""
    timer = Timer()
    arm = config.arm()
    goals = arm.default_goals()
    with timer("candidates"):
        cand = simulate_arm(
            arm,
            ReachController(goal=goals),
            duration=config.duration,
            num_trials=config.num_actions,
            seed=config.candidate_seed,
            drop=config.transient,
        )
    targets = {"goal_failed": config.goal_failed, "goal_achieved": config.goal_achieved}
    mdp, centres = hand_gridworld(config, arm)
    demos: dict[str, list[dict[str, Any]]] = {d: [] for d in DEMONSTRATORS}
    for k in range(config.num_demos):
        seed = config.seed + k
        for j, who in enumerate(DEMONSTRATORS):
            with timer("demonstration"):
                demo = simulate_arm(
                    arm,
                    ReachController(goal=targets[who]),
                    duration=config.duration,
                    seed=seed,
                    first_trial=j,
                    drop=config.transient,
                )
            with timer("likelihood"):
                res = score_demo(config, demo, cand, goals.numpy())
            if k < config.irl_demos:
                with timer("irl"):
                    res["irl"] = irl_reward(config, mdp, centres, demo)
            demos[who].append({"seed": seed, **res})
    rows = [
        (
            who,
            d["seed"],
            f"{d['mimic_difference']:.4f}",
            f"{d['t']:.2f}",
            f"{d['prob_infeasible']:.3f}",
        )
        for who in DEMONSTRATORS
        for d in demos[who]
    ]
    run.write_table(
        "completion.csv", ("demonstrator", "seed", "mimic_diff", "t", "p_infeasible"), rows
    )
    _plot_curves(config, goals.numpy(), demos, run)
    pf = np.array([d["prob_infeasible"] for d in demos["goal_failed"]])
    pa = np.array([d["prob_infeasible"] for d in demos["goal_achieved"]])
    return {
        "goals": goals.tolist(),
        "wall_x": config.wall_x,
        "demonstrations": demos,
        "goal_failed_pass_rate": float((pf >= 0.95).mean()),
        "goal_achieved_pass_rate": float((pa <= 0.2).mean()),
        "mimic_sign_goal_failed": [d["mimic_sign"] for d in demos["goal_failed"]],
        "mimic_sign_goal_achieved": [d["mimic_sign"] for d in demos["goal_achieved"]],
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
    irl = (report.lookup(summary, "demonstrations", "goal_failed") or [{}])[0].get("irl")
    where = "" if not irl else "({:.2f}, {:.2f})".format(*irl["argmax_xy"])
    return [
        ("arm: goal-failed IRL reward argmax (x, y)", "at the wall (issue 17)", where),
        (
            "arm: goal-failed P(beyond wall) >= 0.95",
            "",
            report.fmt_num(summary.get("goal_failed_pass_rate")),
        ),
        (
            "arm: goal-achieved P(beyond wall) <= 0.2",
            "",
            report.fmt_num(summary.get("goal_achieved_pass_rate")),
        ),
    ]


if __name__ == "__main__":
    sys.exit(script_main(NAME, Config, main))
