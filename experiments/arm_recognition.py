"""Simulation I for the two-link arm: recognising goal-failed vs goal-achieved reaches.

The body is :class:`goalbayes.sim.arm.TwoLinkArm` with a wall at ``x = wall_x``. The
goal-failed demonstrator reaches for a target beyond the wall (``goal_failed``, infeasible:
its hand hits the wall on every reach); the goal-achieved one reaches for a target at the
wall (``goal = wall_x``; its hand turns back just short of it). For every replicate each
demonstrator produces a training and a test action (``duration`` s, the first ``transient``
s dropped), all from distinct trials of ``seed`` (goal-failed: trials ``0 .. 2R-1``,
goal-achieved: ``2R .. 4R-1``; trial ``2r`` trains and ``2r + 1`` tests replicate ``r``).

Features, one density per class fitted on the training action (Gaussian mixture with AIC,
:func:`goalbayes.recognition.gmm_classifier`, for the apparent and energy features; the
Weibull-gamma mixture with AIC on the delay-embedded positions,
:func:`goalbayes.recognition.dimension_classifier`, for the pointwise dimension):

* apparent: ``hand_position`` (x, y), ``hand_velocity`` (forward differences / dt),
  ``joint_angles`` (q1, q2), ``joint_velocity`` (q1', q2');
* energy-like: ``energy``, the mechanical energy ``0.5 q'^T M q' + V`` from the true state
  (the pendulum study's "best possible but inaccessible" reference feature);
* ``pointwise_dimension``: the delay embedding of the observed hand and elbow positions
  (4 coordinates x ``lags``).

Each test point goes to the class of larger density; the score is the balanced accuracy,
mean and sd over replicates (chance 50 %).
"""

from __future__ import annotations

import dataclasses
import sys
from collections.abc import Mapping
from numbers import Integral
from typing import Any

import numpy as np

from goalbayes._validation import interval
from goalbayes.features import delay_embed
from goalbayes.recognition import (
    dimension_classifier,
    gmm_classifier,
    per_class_accuracy,
    summarize,
)
from goalbayes.sim import ReachController, TwoLinkArm, simulate
from goalbayes.symbols.method import DEFAULT, MethodConfig
from goalbayes.workflow import (
    ArmDemonstrationConfig,
    RunDir,
    Timer,
    child_seed,
    report,
    script_main,
)

NAME = "arm_recognition"
DESCRIPTION = "Arm Simulation I: recognising goal-failed vs goal-achieved reaches by feature"
CLASSES = ("goal_failed", "goal_achieved")
APPARENT = ("hand_position", "hand_velocity", "joint_angles", "joint_velocity")
FEATURES = (*APPARENT, "energy", "pointwise_dimension")
#: What issue 17 predicts (there is no arm in the paper).
PAPER = (
    "no arm in the paper; issue 17 predicts that the pointwise dimension tells the two "
    "demonstrators apart better than every apparent feature"
)


@dataclasses.dataclass(frozen=True)
class Config(ArmDemonstrationConfig):
    """Arm recognition settings (the demonstrations: :class:`ArmDemonstrationConfig`; reported
    runs use seeds 10000 and above).

    The pointwise dimension's settings are the shared :data:`goalbayes.symbols.DEFAULT`
    (5 lags, K 20, AIC up to 8 components); on demonstration seed 1000 (3 replicates) they
    scored as the earlier arm settings (10 lags, K 10, AIC up to 6): 96.5 vs 96.8 %, both
    above every apparent feature in 3 of 3 replicates (notes/arm_report.md). The GMMs of the
    other features try up to ``max_components`` components too. Two replicates keep
    ``goalbayes reproduce`` short.

    Attributes:
        replicates: Train/test pairs of actions per demonstrator.
        lags: Delay-embedding lags of the pointwise dimension (``4 lags`` dims).
        n_neighbors: K of the K-NN distances of the pointwise dimension.
        max_components: Largest number of mixture components tried by AIC.
    """

    _parameter_constraints = {
        "replicates": interval(Integral, 1, None, closed="left"),
        "lags": interval(Integral, 1, None, closed="left"),
        "n_neighbors": interval(Integral, 1, None, closed="left"),
        "max_components": interval(Integral, 1, None, closed="left"),
    }
    SMOKE = {"duration": 12.0, "transient": 2.0, "replicates": 1, "lags": 5, "max_components": 3}

    replicates: int = 2  # reproduce-sized (notes/arm_report.md)
    lags: int = DEFAULT.embedding_lags
    n_neighbors: int = DEFAULT.n_neighbors
    max_components: int = DEFAULT.max_components

    def method(self) -> MethodConfig:
        """The pointwise dimension's method settings (recorded in the manifest); no
        candidates are simulated, so ``num_actions`` is the shared value, unused."""
        return DEFAULT.replace(
            embedding_lags=self.lags,
            n_neighbors=self.n_neighbors,
            max_components=self.max_components,
        )


def simulate_actions(config: Config) -> dict[str, Any]:
    """Both demonstrators' ``2 R`` actions: ``{class: ArmTrajectory (2R, T)}``."""
    arm = TwoLinkArm(wall_x=config.wall_x, noise_std=config.noise_std)
    n = 2 * config.replicates
    goals = {"goal_failed": config.goal_failed, "goal_achieved": config.goal_achieved}
    return {
        c: simulate(
            arm,
            ReachController(goal=goals[c]),
            duration=config.duration,
            num_trials=n,
            seed=config.seed,
            first_trial=i * n,
            drop=config.transient,
        )
        for i, c in enumerate(CLASSES)
    }


def action_features(traj: Any, j: int, lags: int) -> dict[str, np.ndarray]:
    """The features of trial ``j`` of an unbatched arm trajectory, ``{name: (N_f, D_f)}``."""
    dt = traj.dt
    pos = traj.positions()[j].numpy()  # (T, 4)
    hand = pos[:, :2]
    return {
        "hand_position": hand,
        "hand_velocity": np.diff(hand, axis=0) / dt,
        "joint_angles": traj.q[j].numpy(),
        "joint_velocity": traj.qd[j].numpy(),
        "energy": traj.energy()[j].numpy()[:, None],
        "pointwise_dimension": delay_embed(pos, lags),
    }


def _classifier(config: Config, feature: str, replicate: int):
    seed = child_seed(config.seed, NAME, feature, replicate) % (2**31)
    if feature == "pointwise_dimension":
        return dimension_classifier(
            config.n_neighbors, max_components=config.max_components, random_state=seed
        )
    return gmm_classifier(config.max_components, random_state=seed)


def main(config: Config, run: RunDir) -> dict:
    """Simulate, classify every feature in every replicate, write the table."""
    timer = Timer()
    with timer("simulate"):
        trajs = simulate_actions(config)
    per_class: dict[str, list[np.ndarray]] = {f: [] for f in FEATURES}
    hits = {c: trajs[c].contact_reaches.double() / trajs[c].reaches.double() for c in CLASSES}
    with timer("classify"):
        for r in range(config.replicates):
            feats = {
                (c, split): action_features(trajs[c], 2 * r + k, config.lags)
                for c in CLASSES
                for k, split in enumerate(("train", "test"))
            }
            for f in FEATURES:
                clf = _classifier(config, f, r)
                clf.fit([feats[(c, "train")][f] for c in CLASSES])
                lds = [clf.log_densities(feats[(c, "test")][f]) for c in CLASSES]
                per_class[f].append(per_class_accuracy(lds))
    balanced = {f: [float(np.mean(a)) for a in v] for f, v in per_class.items()}
    accuracy = summarize(balanced)
    rows = [
        (f, f"{100 * accuracy[f]['mean']:.1f}", f"{100 * accuracy[f]['sd']:.1f}") for f in FEATURES
    ]
    run.write_table("accuracy.csv", ("feature", "balanced_accuracy_pct", "sd_pct"), rows)
    best_apparent = max(APPARENT, key=lambda f: accuracy[f]["mean"])
    _plot_accuracy(config, accuracy, run)
    return {
        "accuracy": accuracy,
        "per_class": {f: np.array(v).tolist() for f, v in per_class.items()},
        "best_apparent": best_apparent,
        "dimension_beats_apparent": bool(
            accuracy["pointwise_dimension"]["mean"] > accuracy[best_apparent]["mean"]
        ),
        "contact_reach_fraction": {c: float(h.mean()) for c, h in hits.items()},
        "samples_per_action": int(trajs["goal_failed"].num_steps),
        "method": config.method().to_dict(),
        "seeds": {"demonstrations": config.seed},
        "times_s": timer.rounded(),
        "figure": "arm_recognition.png",
    }


def _plot_accuracy(config: Config, acc: Mapping[str, Mapping[str, float]], run: RunDir) -> None:
    """Bars of the balanced accuracy per feature (mean and sd over replicates)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7, 4), constrained_layout=True)
    x = np.arange(len(FEATURES))
    means = [100 * acc[f]["mean"] for f in FEATURES]
    ax.bar(
        x,
        means,
        yerr=[100 * acc[f]["sd"] for f in FEATURES],
        capsize=3,
        color=["0.6"] * len(APPARENT) + ["C0", "C3"],
    )
    for i, m in enumerate(means):
        ax.text(i, 3, f"{m:.1f}", ha="center", fontsize=8, color="w")
    ax.axhline(50, color="k", lw=0.8, ls=":", label="chance")
    ax.set_xticks(x, [f.replace("_", " ") for f in FEATURES], rotation=30, ha="right")
    ax.set(
        ylabel="balanced accuracy (%)",
        ylim=(0, 105),
        title=f"Arm: goal-failed vs goal-achieved reaches ({config.replicates} replicates)",
    )
    ax.legend(loc="upper left", fontsize=8)
    run.save_figure("arm_recognition.png", fig)


def report_rows(summary: Mapping[str, Any]) -> list[report.Row]:
    """Balanced accuracy of the pointwise dimension, the energy and the best apparent
    feature, and the dimension's lead over the best apparent feature."""
    acc = summary.get("accuracy", {})
    best = summary.get("best_apparent", "")
    rows = []
    for f in ("pointwise_dimension", "energy", best):
        if f in acc:
            rows.append((f"arm: {f} balanced accuracy", "", f"{100 * acc[f]['mean']:.1f} %"))
    if "pointwise_dimension" in acc and best in acc:
        lead = 100 * (acc["pointwise_dimension"]["mean"] - acc[best]["mean"])
        rows.append(
            (f"arm: pointwise dimension minus {best}", "> 0 (issue 17)", f"{lead:+.1f} points")
        )
    return rows


if __name__ == "__main__":
    sys.exit(script_main(NAME, Config, main))
