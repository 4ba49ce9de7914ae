"""The main job: posterior over the goal G behind a goal-failed demonstration.

Simulates the built-in goal-failed demonstration (G = 0 on the pendulum with theta_min =
pi/8; docs/science.md §3) -- or loads a user's observed angle series (``observed_path``, CSV with
``time,theta`` or NPZ) -- infers the posterior over G with :func:`goalbayes.models.goal
.infer_goal`, prints and writes a summary table, saves the InferenceData as NetCDF
(``posterior.nc``) and a plot of the posterior with theta_min marked
(``goal_posterior.png``). With ``compare_models`` it also compares, by exact grid LOO and
``az.compare``, the hypotheses ``goal_in_infeasible_region`` (prior uniform on G < theta_min)
and ``goal_feasible`` (prior uniform on G >= theta_min), on the same observations.

CLI: ``goalbayes demo`` runs ``Config()``; ``goalbayes infer PATH --theta-min X --engine E``
runs ``Config(observed_path=PATH, theta_min=X, engine=E)``, and ``--mass``, ``--length``,
``--trial`` set ``observed_mass``, ``observed_length``, ``observed_trial``; a bad file is a
ConfigError (a ValueError) with a one-line message.
"""

from __future__ import annotations

import dataclasses
import os
import sys
import time
from numbers import Integral, Real
from typing import TYPE_CHECKING

import numpy as np

from goalbayes._validation import interval, one_of
from goalbayes.models.settings import GoalEngineConfig
from goalbayes.names import ENGINES
from goalbayes.workflow import ConfigError, RunDir, child_seed, script_main

if TYPE_CHECKING:
    from goalbayes.sim import Pendulum

NAME = "goal_posterior"
DESCRIPTION = "Posterior over the goal G of a goal-failed (or a user's observed) demonstration"


@dataclasses.dataclass(frozen=True)
class Config(GoalEngineConfig):
    """Settings of the goal-posterior job (docs/science.md §3, §4.3; models/goal.py).

    Attributes:
        demo_goal: Goal of the built-in goal-failed demonstration (rad).
        observed_path: A user's angle series (CSV ``time,theta`` or NPZ) instead of it.
        observed_mass: Mass of the pendulum that produced the observed series (> 0).
        observed_length: Length of the pendulum that produced the observed series (> 0).
        observed_trial: The trial of an NPZ file holding several (None: the only one).
        imitator_mass: Mass of the imitator's pendulum (> 0).
        imitator_length: Length of the imitator's pendulum (> 0).
        engine: Inference engine: grid, svi or importance.
        compare_models: Compare "goal in the infeasible region" with "goal feasible".
    """

    # Smoke-only settings (seconds-long CI runs, no reported number): short movements,
    # 2-3 candidates per goal and K 10 (K 20 cost the goal smoke runs ~13 % more CPU); every
    # reported run uses the shared method of ``method()``.
    SMOKE = {
        "n_neighbors": 10,
        "duration": 25.0,
        "transient": 5.0,
        "candidate_duration": 20.0,
        "goal_step": 0.15,
        "num_trials": 3,
        "num_samples": 300,
    }
    NEEDS_BOUND = False  # a user's series may come from a body without a bound
    _parameter_constraints = {
        "observed_mass": interval(Real, 0, None, closed="neither"),
        "observed_length": interval(Real, 0, None, closed="neither"),
        "observed_trial": [interval(Integral, 0, None, closed="left"), None],
        "imitator_mass": interval(Real, 0, None, closed="neither"),
        "imitator_length": interval(Real, 0, None, closed="neither"),
        "engine": one_of(*ENGINES),
    }

    demo_goal: float = 0.0
    observed_path: str | None = None
    observed_mass: float = 1.0
    observed_length: float = 1.0
    observed_trial: int | None = None
    imitator_mass: float = 1.0
    imitator_length: float = 1.0
    engine: str = "grid"
    compare_models: bool = True

    def validate(self) -> None:
        super().validate()
        if self.observed_path is not None:
            from goalbayes.sim.io import load_series

            try:
                load_series(
                    self.observed_path, trial=self.observed_trial, body=self.observed_body()
                )
            except ValueError as exc:
                raise ConfigError(str(exc)) from None

    def observed_body(self) -> Pendulum:
        """The :class:`~goalbayes.sim.Pendulum` that produced the observed series."""
        from goalbayes.sim import Pendulum

        return Pendulum(
            mass=self.observed_mass,
            length=self.observed_length,
            theta_min=self.theta_min,
            noise_std=self.noise_std,
        )


def load_demonstration(config: Config):
    """The demonstration: the user's series, or the built-in goal-failed simulation."""
    if config.observed_path is not None:
        from goalbayes.sim.io import as_demonstration, load_series

        body = config.observed_body()
        t, th = load_series(config.observed_path, trial=config.observed_trial, body=body)
        keys = ("theta_min", "mass", "length", "noise_std")
        return as_demonstration(t, th, **{k: getattr(body, k) for k in keys})
    return config.demonstration(config.demo_goal, child_seed(config.seed, "demo"))


def main(config: Config, run: RunDir) -> dict:
    """Infer the goal posterior; write table, NetCDF and plot; return the summary."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import pyro.distributions as dist
    import torch

    from goalbayes.diagnostics import compare, to_inference_data
    from goalbayes.models.goal import infer_goal

    stages: dict[str, float] = {}
    t0 = time.perf_counter()
    demo = load_demonstration(config)
    body = demo.body.replace(mass=config.imitator_mass, length=config.imitator_length)
    stages["demonstration"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    table = config.likelihood_table(
        demo,
        child_seed(config.seed, "candidates"),
        body=body,
    )
    stages["likelihood_table"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    post = infer_goal(
        demo, engine=config.engine, table=table, num_samples=config.num_samples, seed=config.seed
    )
    grid_post = post if config.engine == "grid" else infer_goal(demo, table=table)
    stages["inference"] = time.perf_counter() - t0
    tm = config.theta_min
    table_df = post.summary(bounds={"G": tm})
    text = table_df.to_string(float_format=lambda v: f"{v:.4g}")
    header = f"goal posterior ({config.engine} engine, tempering {table.tempering:.4g}):"
    run.write_text("summary_table.txt", f"{header}\n{text}\n")
    run.write_text("summary_table.csv", table_df.to_csv())
    t0 = time.perf_counter()
    idata = to_inference_data(post, seed=config.seed)
    partial = run / ".posterior.nc.partial"
    idata.to_netcdf(str(partial))
    os.replace(partial, run / "posterior.nc")  # atomic: a killed run leaves no half file
    stages["arviz"] = time.perf_counter() - t0

    goals, probs = grid_post.marginal("G")
    prior_probs = np.bincount(
        np.searchsorted(goals, grid_post.prior_values["G"]),
        weights=grid_post.prior_weights,
        minlength=len(goals),
    )
    comparison = None
    if config.compare_models and np.any(goals < tm) and np.any(goals >= tm):
        below = torch.as_tensor((goals < tm - 1e-9).astype(float))
        models = {
            "goal_in_infeasible_region": infer_goal(
                demo, table=table, prior=dist.Categorical(below / below.sum())
            ),
            "goal_feasible": infer_goal(
                demo, table=table, prior=dist.Categorical((1 - below) / (1 - below).sum())
            ),
        }
        cmp = compare(models)
        comparison = {
            name: {
                "rank": int(cmp.loc[name, "rank"]),
                "elpd_loo": float(cmp.loc[name, "elpd_loo"]),
                "weight": float(cmp.loc[name, "weight"]),
                "elpd_diff": float(cmp.loc[name, "elpd_diff"]),
                "dse": float(cmp.loc[name, "dse"]),
            }
            for name in cmp.index
        }
        run.write_text("compare.txt", cmp.to_string() + "\n")

    fig, axes = plt.subplots(1, 2, figsize=(10, 3.6), constrained_layout=True)
    width = 0.8 * (goals[1] - goals[0]) if len(goals) > 1 else 0.04
    ax = axes[0]
    ax.bar(goals, probs, width=width, color="C0", label="posterior (grid)")
    ax.plot(goals, prior_probs, "o-", ms=2, c="C7", lw=1, label="prior")
    if config.engine != "grid":
        ax.hist(
            post.values["G"],
            bins=40,
            weights=post.weights * len(post.weights) / len(goals),
            histtype="step",
            density=False,
            color="C1",
            label=f"{config.engine} (scaled)",
        )
    ax.axvline(tm, ls="--", c="k", lw=1, label=f"bound theta_min = {tm:.3f}")
    ax.set(
        xlabel="goal angle G (rad)",
        ylabel="probability",
        title="Which goal explains the demonstration?",
    )
    ax.legend(fontsize=8)
    ax = axes[1]
    xs = np.linspace(0, config.goal_max, 400)
    ax.plot(xs, [post.cdf(x) for x in xs], c="C0")
    ax.axvline(tm, ls="--", c="k", lw=1, label=f"bound theta_min = {tm:.3f}")
    ax.legend(fontsize=8)
    p_below = post.prob_below(tm - 1e-9)
    ax.set(
        xlabel="goal angle G (rad)",
        ylabel="P(G <= x)",
        title=f"Probability that the goal is in the infeasible region: {p_below:.3f}",
        ylim=(0, 1.02),
    )
    run.save_figure("goal_posterior.png", fig)
    hdi = post.hdi(0.94)
    return {
        "source": config.observed_path or "simulated goal-failed demonstration",
        "theta_min": tm,
        "demo_goal": None if config.observed_path else config.demo_goal,
        "engine": config.engine,
        "p_goal_below_theta_min": p_below,
        "posterior_mean": post.mean(),
        "posterior_sd": post.sd(),
        "hdi_94": [hdi[0], hdi[1]],
        "log_evidence": post.log_evidence,
        post.concentration_name: post.ess,
        "grid": goals.tolist(),
        "grid_posterior": probs.tolist(),
        "tempering": table.tempering,
        "implied_tempering": table.info["implied_tempering"],
        "tempering_sensitivity": {
            f"{tau:g}": infer_goal(demo, table=table.with_tempering(tau)).prob_below(tm - 1e-9)
            for tau in (0.05, 0.1, 0.2, 0.5, 1.0)
        },
        "mean_run_length": table.info["mean_run_length"],
        "n_observations": table.n_obs,
        "n_symbols": table.info["n_symbols"],
        "comparison": comparison,
        "stage_seconds": {k: round(v, 3) for k, v in stages.items()},
        "files": ["summary_table.txt", "summary_table.csv", "posterior.nc", "goal_posterior.png"]
        + (["compare.txt"] if comparison else []),
    }


if __name__ == "__main__":
    sys.exit(script_main(NAME, Config, main))
