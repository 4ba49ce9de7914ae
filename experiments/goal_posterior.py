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
import sys
import time
import warnings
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
#: The line under the hypothesis table (compare.txt): what its columns are and are not.
HYPOTHESES_NOTE = (
    "weight is a LOO stacking weight (the mix of the two hypotheses that best predicts a "
    "left-out swing), not the probability that one is true: p_model is that, at even prior "
    "odds (exact marginal likelihoods); P(G < theta_min) above is under the prior over all goals."
)
DESCRIPTION = "Posterior over the goal G of a goal-failed (or a user's observed) demonstration"


@dataclasses.dataclass(frozen=True)
class Config(GoalEngineConfig):
    """Settings of the goal-posterior job (docs/science.md §3, §4.3; models/goal.py).

    Attributes:
        demo_goal: Goal of the built-in goal-failed demonstration (rad); ``None`` (and
            recorded so) when ``observed_path`` gives a user's series instead.
        observed_path: A user's angle series (CSV ``time,theta`` or NPZ) instead of it.
        observed_mass: Mass of the pendulum that produced the observed series (> 0).
        observed_length: Length of the pendulum that produced the observed series (> 0).
        observed_trial: The trial of an NPZ file holding several (None: the only one).
        observed_dt: Resample the observed series onto this interval (s; None: its own).
        observed_segment: None (the whole series) or "longest" (the longest part between
            gaps too long to interpolate; goalbayes.sim.io).
        imitator_mass: Mass of the imitator's pendulum (> 0).
        imitator_length: Length of the imitator's pendulum (> 0).
        engine: Inference engine: grid, svi or importance.
        model: Goal model, a name of ``goalbayes.models.registry.MODELS`` (dof: the DoF
            dynamics, the default).
        prior: Prior of G as text: ``uniform``, ``uniform:A,B`` or ``beta:A,B`` (Beta
            scaled to [0, goal_max]; :func:`goalbayes.models.priors.parse_prior`).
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
        "observed_dt": [interval(Real, 0, None, closed="neither"), None],
        "observed_segment": [one_of("longest"), None],
    }

    demo_goal: float | None = 0.0
    observed_path: str | None = None
    observed_mass: float = 1.0
    observed_length: float = 1.0
    observed_trial: int | None = None
    observed_dt: float | None = None
    observed_segment: str | None = None
    imitator_mass: float = 1.0
    imitator_length: float = 1.0
    engine: str = "grid"
    model: str = "dof"
    prior: str = "uniform"
    compare_models: bool = True

    def __post_init__(self) -> None:
        if self.observed_path is not None:  # a user's series has no built-in goal
            object.__setattr__(self, "demo_goal", None)
        super().__post_init__()

    def validate(self) -> None:
        super().validate()
        if self.observed_path is None and self.demo_goal is None:
            raise ConfigError("demo_goal is needed without observed_path (e.g. 0.0)")
        if self.observed_path is not None:
            from goalbayes.sim.io import load_series

            try:
                with warnings.catch_warnings():  # said once, when the run reads it
                    warnings.simplefilter("ignore")
                    load_series(
                        self.observed_path, body=self.observed_body(), **self.series_options()
                    )
            except ValueError as exc:
                raise ConfigError(str(exc)) from None

    def series_options(self) -> dict:
        """The reading options of :func:`goalbayes.sim.io.load_series` for the series."""
        return {
            "trial": self.observed_trial,
            "dt": self.observed_dt,
            "segment": self.observed_segment,
        }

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
        t, th = load_series(config.observed_path, body=body, **config.series_options())
        keys = ("theta_min", "mass", "length", "noise_std")
        return as_demonstration(t, th, **{k: getattr(body, k) for k in keys})
    return config.demonstration(config.demo_goal, child_seed(config.seed, "demo"))


def model_and_prior(config: Config):
    """``(model name, prior distribution or None)`` of the config, checked (the names of
    ``goalbayes.models.registry.MODELS``; the text of :func:`~goalbayes.models.priors
    .parse_prior`); checked here rather than in ``validate`` so that building a config
    imports no numerical library."""
    from goalbayes.models.priors import parse_prior
    from goalbayes.models.registry import MODELS

    if config.model not in MODELS:
        raise ConfigError(f"model must be one of {', '.join(MODELS)}, got {config.model!r}")
    try:
        return config.model, parse_prior(config.prior, (0.0, config.goal_max))
    except ValueError as exc:
        raise ConfigError(str(exc)) from None


def main(config: Config, run: RunDir) -> dict:
    """Infer the goal posterior; write table, NetCDF and plot; return the summary."""
    model, prior = model_and_prior(config)
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import pyro.distributions as dist
    import torch

    from goalbayes.diagnostics import compare, to_inference_data
    from goalbayes.models.goal import infer_goal, with_barrier

    stages: dict[str, float] = {}
    t0 = time.perf_counter()
    demo = load_demonstration(config)
    body = demo.body.replace(mass=config.imitator_mass, length=config.imitator_length)
    stages["demonstration"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    tm = config.theta_min
    table = None
    if model != "irl":  # the IRL model has its own likelihood (no candidate table)
        goals = config.goals if model == "dof" else with_barrier(config.goals, tm)
        table = config.likelihood_table(
            demo,
            child_seed(config.seed, "candidates"),
            body=body,
            axes={"G": goals},
            progress=run.progress,
        )
    stages["likelihood_table"] = time.perf_counter() - t0

    def fit(prior_g, engine: str = "grid", tab=table):
        """The posterior of the configured model under ``prior_g``."""
        if tab is None:
            return infer_goal(demo, model="irl", grid=config.goals, prior=prior_g, seed=config.seed)
        return infer_goal(
            demo, model=model, engine=engine, table=tab, prior=prior_g,
            num_samples=config.num_samples, seed=config.seed, progress=run.progress,
        )  # fmt: skip

    t0 = time.perf_counter()
    post = fit(prior, config.engine)
    grid_post = post if config.engine == "grid" else fit(prior)
    stages["inference"] = time.perf_counter() - t0
    tm = config.theta_min
    table_df = post.summary(bounds={"G": tm})
    text = table_df.to_string(float_format=lambda v: f"{v:.4g}")
    tempering = "" if table is None else f", tempering {table.tempering:.4g}"
    header = (
        f"goal posterior ({model} model, {config.engine} engine{tempering}, prior {config.prior}):"
    )
    run.write_text("summary_table.txt", f"{header}\n{text}\n")
    run.write_text("summary_table.csv", table_df.to_csv())
    t0 = time.perf_counter()
    idata = to_inference_data(post, seed=config.seed, progress=run.progress)
    run.write_netcdf("posterior.nc", idata)  # in memory, then atomic: no half file
    stages["arviz"] = time.perf_counter() - t0

    goals, probs = grid_post.marginal("G")
    comparison = None
    if config.compare_models and np.any(goals < tm) and np.any(goals >= tm):
        below = torch.as_tensor((goals < tm - 1e-9).astype(float))
        models = {
            "goal_in_infeasible_region": fit(dist.Categorical(below / below.sum())),
            "goal_feasible": fit(dist.Categorical((1 - below) / (1 - below).sum())),
        }
        cmp = compare(models)
        comparison = {
            name: {
                "rank": int(cmp.loc[name, "rank"]),
                "elpd_loo": float(cmp.loc[name, "elpd_loo"]),
                "weight": float(cmp.loc[name, "weight"]),
                "elpd_diff": float(cmp.loc[name, "elpd_diff"]),
                "dse": float(cmp.loc[name, "dse"]),
                "p_model": float(cmp.loc[name, "p_model"]) if "p_model" in cmp else None,
            }
            for name in cmp.index
        }
        run.write_text("compare.txt", cmp.to_string() + "\n" + HYPOTHESES_NOTE + "\n")

    fig, axes = plt.subplots(1, 2, figsize=(10, 3.6), constrained_layout=True)
    ax = grid_post.plot(ax=axes[0], bound=tm)  # the figure post.plot() draws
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
        ax.legend(fontsize=8)
    ax.set_title("Which goal explains the demonstration?")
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
        "model": model,
        "prior": config.prior,
        "tempering": None if table is None else table.tempering,
        "implied_tempering": None if table is None else table.info["implied_tempering"],
        "tempering_sensitivity": None
        if table is None
        else {
            f"{tau:g}": fit(prior, tab=table.with_tempering(tau)).prob_below(tm - 1e-9)
            for tau in (0.05, 0.1, 0.2, 0.5, 1.0)
        },
        "mean_run_length": None if table is None else table.info["mean_run_length"],
        "n_observations": post.log_lik.shape[1],
        "n_symbols": None if table is None else table.info["n_symbols"],
        "comparison": comparison,
        "stage_seconds": {k: round(v, 3) for k, v in stages.items()},
        "files": ["summary_table.txt", "summary_table.csv", "posterior.nc", "goal_posterior.png"]
        + (["compare.txt"] if comparison else []),
    }


if __name__ == "__main__":
    sys.exit(script_main(NAME, Config, main))
