"""Paper Figs. 6-8 (Simulation I): recognising goal-failed vs goal-achieved actions.

Two demonstrators perform the swing-up-no-hit task (``theta_min = pi/8``): goal-failed
(G = 0) and goal-achieved (G = theta_min). For every replicate, each demonstrator
produces one training and one test action, from distinct simulation seeds; each is 60 s
with the first 10 s dropped (5000 samples). For each feature of
:data:`goalbayes.recognition.FEATURES` a density is fitted per class on the training
action (Gaussian mixture with AIC for the six plain features, the Weibull-gamma mixture
with AIC on the delay-embedded positions for the pointwise dimension, the test point's
neighbours searched in the class's training set) and every test point goes to the class
of larger density (the study's pieces: :mod:`goalbayes.studies.recognition`). Reported: the
balanced accuracy per feature, mean and sd over replicates (Fig. 6), the y-position /
energy plane coloured by the neighbourhood-averaged pointwise dimension (Fig. 7) and that
dimension against y (Fig. 8).

Beyond the paper: whole-action classification, summing the point log-densities over
windows of the test action, with accuracy against the window length. The sensitivity
study over sigma, K and single-choice variants is the experiment
``recognition_sensitivity``.
"""

from __future__ import annotations

import dataclasses
import math
import sys
import time
from collections.abc import Mapping
from numbers import Integral, Real
from typing import Any

import numpy as np

from goalbayes._validation import each, interval
from goalbayes.recognition import (
    FEATURES,
    per_class_accuracy,
    summarize,
    window_accuracy,
)
from goalbayes.studies.recognition import (
    CLASSES,
    METHOD_KEYS,
    RecognitionConfig,
    classify,
    make_classifier,
    replicate_features,
    simulate_actions,
)
from goalbayes.workflow import ConfigError, RunDir, report, script_main

NAME = "fig06_recognition"
DESCRIPTION = "Figs. 6-8: recognising goal-failed vs goal-achieved actions by feature densities"
#: Approximate values read from the paper's text (section 3.3; docs/science.md §5).
PAPER_ACCURACY: dict[str, float] = {"energy": 0.95, "pointwise_dimension": 0.92}
PAPER = (
    "balanced accuracy: angle/velocity/acceleration/jerk/spectrum near chance (50%), "
    "energy ~95%, pointwise dimension ~92%"
)
#: Width of the band of y just below the bound cos(theta_min) called "near the bound".
TOP_BAND = 0.05
LABELS = {
    "angle": "angle",
    "velocity": "velocity",
    "acceleration": "acceleration",
    "jerk": "jerk",
    "power_spectrum": "power spectrum",
    "energy": "mechanical energy",
    "pointwise_dimension": "pointwise dimension",
}


@dataclasses.dataclass(frozen=True)
class Config(RecognitionConfig):
    """Simulation I settings; see :class:`~goalbayes.studies.recognition.RecognitionConfig`.

    Attributes:
        windows: Window lengths (s) of whole-action classification; a window longer
            than a feature's test action is cut to the whole action.
        neighborhood: Neighbours averaged over in the y-energy plane (Figs. 7-8).
    """

    _parameter_constraints = {
        "windows": each(interval(Real, 0, None, closed="neither")),
        "neighborhood": interval(Integral, 1, None, closed="left"),
    }
    SMOKE = {
        "duration": 15.0,
        "transient": 5.0,
        "replicates": 2,
        "lags": 10,
        "max_components": 3,
        "spectrum_window": 2.0,
        "windows": (0.1, 1.0, 10.0),
        "neighborhood": 20,
    }

    windows: tuple[float, ...] = (0.1, 0.2, 0.5, 1.0, 2.0, 5.0, 10.0, 20.0, 50.0)
    neighborhood: int = 100

    def validate(self) -> None:
        super().validate()
        if any(int(round(v / self.dt)) < 1 for v in self.windows):
            raise ConfigError(f"every window must be at least one step dt={self.dt}")


def window_samples(config: Config, n_points: int) -> list[int]:
    """Window lengths in points for :attr:`Config.windows`, cut to ``n_points``."""
    return [min(max(int(round(w / config.dt)), 1), n_points) for w in config.windows]


def neighbor_average(points: np.ndarray, values: np.ndarray, k: int) -> np.ndarray:
    """Mean of ``values`` ``(N,)`` over each point's ``k`` nearest neighbours (itself
    included) among ``points`` ``(N, D)``."""
    from scipy.spatial import cKDTree

    k = min(int(k), points.shape[0])
    _, idx = cKDTree(points).query(points, k=k)
    idx = idx.reshape(points.shape[0], k)
    return values[idx].mean(axis=1)


def _pm(mean: float, sd: float) -> str:
    return f"{100 * mean:.1f} ± {100 * sd:.1f}"


def replicate_cell(config: Config, replicate: int) -> dict[str, np.ndarray]:
    """Grid-cell function: one replicate, every feature (reproducible on any worker).

    Returns:
        ``per_class`` ``(F, 2)`` accuracies per feature and class, ``windows`` ``(F, W)``
        balanced window accuracies, ``window_points`` ``(F, W)``, ``n_components`` and
        ``mean_dimension`` ``(2,)`` of the classes' dimension models; replicate 0 also
        ``y_<class>``, ``energy_<class>``, ``dimension_<class>`` (Figs. 7-8).
    """
    trajs = simulate_actions(config, config.noise_std, 1, first_trial=replicate)
    feats = replicate_features(config, trajs, 0, lags=config.lags)
    out: dict[str, Any] = {"per_class": [], "windows": [], "window_points": []}
    for f in FEATURES:
        clf = make_classifier(config, f, replicate)
        lds = classify(clf, feats, f)
        out["per_class"].append(per_class_accuracy(lds))
        wins = window_samples(config, min(ld.shape[0] for ld in lds))
        out["window_points"].append(wins)
        out["windows"].append([float(window_accuracy(lds, w).mean()) for w in wins])
        if f != "pointwise_dimension":
            continue
        out["n_components"], out["mean_dimension"] = [], []
        for c, est in zip(CLASSES, clf.estimators_, strict=True):
            dims = est.pointwise_dimension(feats[(c, "train")][f])
            out["n_components"].append(int(est.n_components_))
            out["mean_dimension"].append(float(dims.mean()))
            if replicate == 0:
                traj, n = trajs[(c, "train")], dims.shape[0]
                out[f"y_{c}"] = traj.positions()[0, :n, 1].numpy() / float(traj.body.length)
                out[f"energy_{c}"] = traj.energy()[0, :n].numpy()
                out[f"dimension_{c}"] = dims
    return {k: np.asarray(v) for k, v in out.items()}


def run_replicates(config: Config, run: RunDir | None = None) -> dict[str, Any]:
    """The main study: every feature, every replicate, point and window accuracies.

    Args:
        config: The settings.
        run: Run the replicates as the cells of a resumable grid on the run's executor
            (``cells/replicates/``); without one, one after another in this process.
    """
    cells = [(f"r{r:03d}", r) for r in range(config.replicates)]
    if run is None:
        results = {key: replicate_cell(config, r) for key, r in cells}
    else:
        results = run.grid(replicate_cell, config, cells, name="replicates")
    res = [results[key] for key, _ in cells]
    first = res[0]
    return {
        "per_class": {
            f: np.stack([x["per_class"][i] for x in res]) for i, f in enumerate(FEATURES)
        },
        "windows": {f: np.stack([x["windows"][i] for x in res]) for i, f in enumerate(FEATURES)},
        "window_points": {f: first["window_points"][i].tolist() for i, f in enumerate(FEATURES)},
        "dimension_models": {
            c: {
                "n_components": [int(x["n_components"][j]) for x in res],
                "mean_dimension": [float(x["mean_dimension"][j]) for x in res],
            }
            for j, c in enumerate(CLASSES)
        },
        "fig_data": {
            c: {k: first[f"{k}_{c}"] for k in ("y", "energy", "dimension")} for c in CLASSES
        },
    }


# =========================================================================== figures
def _plot_bars(config: Config, acc: Mapping[str, Mapping[str, float]], run: RunDir) -> None:
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(8, 4.2), constrained_layout=True)
    x = np.arange(len(FEATURES))
    means = [100 * acc[f]["mean"] for f in FEATURES]
    sds = [100 * acc[f]["sd"] for f in FEATURES]
    colors = ["0.6"] * 5 + ["C0", "C3"]
    ax.bar(x, means, yerr=sds, color=colors, capsize=3)
    for i, f in enumerate(FEATURES):
        ax.text(i, 3, f"{means[i]:.1f}", ha="center", fontsize=8, color="w")
        if f in PAPER_ACCURACY:
            ax.plot([i - 0.4, i + 0.4], [100 * PAPER_ACCURACY[f]] * 2, "k--", lw=1)
    ax.axhline(50, color="k", lw=0.8, ls=":", label="chance")
    ax.plot([], [], "k--", lw=1, label="paper (approx.)")
    ax.set_xticks(x, [LABELS[f] for f in FEATURES], rotation=30, ha="right")
    ax.set(
        ylabel="balanced accuracy (%)",
        ylim=(0, 105),
        title=f"Telling the two demonstrators apart, by feature ({config.replicates} replicates)",
    )
    ax.legend(loc="upper left", fontsize=8)
    run.save_figure("fig06_recognition.png", fig)


def _plot_dimension_plane(
    config: Config, fig_data: Mapping[str, Any], run: RunDir
) -> dict[str, np.ndarray]:
    """Figs. 7 and 8; returns the neighbourhood-averaged dimension per class."""
    import matplotlib.pyplot as plt

    ys = np.concatenate([fig_data[c]["y"] for c in CLASSES])
    es = np.concatenate([fig_data[c]["energy"] for c in CLASSES])
    sd = np.array([ys.std(), es.std()])
    sd[sd == 0] = 1.0
    smooth = {}
    for c in CLASSES:
        pts = np.stack([fig_data[c]["y"], fig_data[c]["energy"]], axis=1) / sd
        smooth[c] = neighbor_average(pts, fig_data[c]["dimension"], config.neighborhood)
    lo = min(float(v.min()) for v in smooth.values())
    hi = max(float(v.max()) for v in smooth.values())
    bound = math.cos(config.theta_min)

    fig, axes = plt.subplots(1, 2, figsize=(11, 4.3), sharey=True, constrained_layout=True)
    for ax, c in zip(axes, CLASSES, strict=True):
        sc = ax.scatter(
            fig_data[c]["y"], fig_data[c]["energy"], c=smooth[c], s=3, vmin=lo, vmax=hi,
            cmap="viridis",
        )  # fmt: skip
        ax.axvline(bound, ls="--", c="k", lw=0.8, label="bound: y = cos(theta_min)")
        ax.set(xlabel="height y (cos theta)", title=f"{c.replace('_', '-')} demonstrator")
        ax.legend(loc="lower left", fontsize=8)
    axes[0].set_ylabel("mechanical energy")
    fig.colorbar(sc, ax=axes, label=f"pointwise dimension ({config.neighborhood}-NN average)")
    run.save_figure("fig07_energy_dimension.png", fig)

    fig, ax = plt.subplots(figsize=(6.5, 4.2), constrained_layout=True)
    for i, c in enumerate(CLASSES):
        ax.scatter(fig_data[c]["y"], smooth[c], s=2, c=f"C{3 * i}", label=c.replace("_", "-"))
    ax.axvline(bound, ls="--", c="k", lw=0.8, label="bound: y = cos(theta_min)")
    ax.set(
        xlabel="height y (cos theta)",
        ylabel=f"pointwise dimension ({config.neighborhood}-NN average)",
        title="Pointwise dimension against height",
    )
    ax.legend(markerscale=4, fontsize=8)
    run.save_figure("fig08_dimension_vs_y.png", fig)
    return smooth


def _plot_windows(config: Config, curves: Mapping[str, Any], run: RunDir) -> None:
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7, 4.3), constrained_layout=True)
    secs = np.array(config.windows)
    for i, f in enumerate(FEATURES):
        m = 100 * np.array(curves[f]["mean"])
        s = 100 * np.array(curves[f]["sd"])
        ax.plot(secs, m, "o-", ms=3, c=f"C{i}", label=LABELS[f])
        ax.fill_between(secs, m - s, np.minimum(m + s, 100), color=f"C{i}", alpha=0.12)
    ax.axhline(50, color="k", lw=0.8, ls=":", label="chance")
    ax.set(
        xscale="log",
        xlabel="window length (s)",
        ylabel="balanced accuracy (%)",
        ylim=(40, 101),
        title="Classifying whole windows of an action",
    )
    ax.legend(fontsize=7, ncol=2, loc="lower right")
    run.save_figure("window_accuracy.png", fig)


# =========================================================================== tables
def _accuracy_tables(config: Config, res: Mapping[str, Any], run: RunDir) -> dict[str, Any]:
    """Write accuracy.{csv,md} and replicates.csv; return the accuracy per feature."""
    balanced = {f: a.mean(axis=1) for f, a in res["per_class"].items()}
    acc = summarize(balanced)
    rows = []
    for f in FEATURES:
        a = res["per_class"][f]
        rows.append(
            {
                "feature": f,
                "mean": acc[f]["mean"],
                "sd": acc[f]["sd"],
                "min": float(balanced[f].min()),
                "max": float(balanced[f].max()),
                "goal_failed": float(a[:, 0].mean()),
                "goal_achieved": float(a[:, 1].mean()),
                "paper": PAPER_ACCURACY.get(f, "near chance"),
            }
        )
    run.write_table("accuracy.csv", None, rows)
    run.write_table(
        "accuracy.md",
        ["feature", "balanced accuracy (%)", "goal-failed (%)", "goal-achieved (%)", "paper"],
        [
            [
                r["feature"],
                _pm(r["mean"], r["sd"]),
                f"{100 * r['goal_failed']:.1f}",
                f"{100 * r['goal_achieved']:.1f}",
                r["paper"] if isinstance(r["paper"], str) else f"~{100 * r['paper']:.0f}",
            ]
            for r in rows
        ],
    )
    rep_rows = [
        {
            "replicate": r,
            "feature": f,
            "goal_failed": float(res["per_class"][f][r, 0]),
            "goal_achieved": float(res["per_class"][f][r, 1]),
            "balanced": float(balanced[f][r]),
        }
        for r in range(config.replicates)
        for f in FEATURES
    ]
    run.write_table("replicates.csv", None, rep_rows)
    return acc


def _window_tables(config: Config, res: Mapping[str, Any], run: RunDir) -> dict[str, Any]:
    """Write window_accuracy.{csv,md}; return the mean/sd curves per feature."""
    curves, rows = {}, []
    for f in FEATURES:
        w = res["windows"][f]
        curves[f] = {
            "mean": w.mean(axis=0).tolist(),
            "sd": (w.std(axis=0, ddof=1) if w.shape[0] > 1 else np.zeros(w.shape[1])).tolist(),
        }
        for i, secs in enumerate(config.windows):
            rows.append(
                {
                    "feature": f,
                    "window_s": secs,
                    "window_points": res["window_points"][f][i],
                    "mean": curves[f]["mean"][i],
                    "sd": curves[f]["sd"][i],
                }
            )
    run.write_table("window_accuracy.csv", None, rows)
    run.write_table(
        "window_accuracy.md",
        ["window (s)", *FEATURES],
        [
            [f"{secs:g}", *(_pm(curves[f]["mean"][i], curves[f]["sd"][i]) for f in FEATURES)]
            for i, secs in enumerate(config.windows)
        ],
    )
    return curves


def _dimension_profile(
    config: Config, fig_data: Mapping[str, Any], smooth: Mapping[str, np.ndarray], run: RunDir
) -> dict[str, Any]:
    """Write fig08_profile.csv (the averaged dimension in bins of y); return the summary."""
    edges = np.linspace(-1.0, 1.0, 11)
    rows = []
    for lo, hi in zip(edges[:-1], edges[1:], strict=True):
        row: dict[str, Any] = {"y_low": float(lo), "y_high": float(hi)}
        for c in CLASSES:
            y = fig_data[c]["y"]
            sel = (y >= lo) & ((y < hi) if hi < 1.0 else (y <= hi))
            row[c] = float(smooth[c][sel].mean()) if sel.any() else float("nan")
            row[f"{c}_points"] = int(sel.sum())
        rows.append(row)
    run.write_table("fig08_profile.csv", None, rows)
    top = math.cos(config.theta_min) - TOP_BAND
    out = {}
    for c in CLASSES:
        y = fig_data[c]["y"]
        out[c] = {
            "near_bound": float(smooth[c][y >= top].mean()) if (y >= top).any() else float("nan"),
            "below_horizontal": float(smooth[c][y <= 0].mean()),
            "min": float(smooth[c].min()),
            "max": float(smooth[c].max()),
        }
    return out


def targets(acc: Mapping[str, Mapping[str, float]]) -> dict[str, bool]:
    """The paper's bar: pointwise dimension >= 90% and within 5 points of energy, etc."""
    pd_, en = acc["pointwise_dimension"]["mean"], acc["energy"]["mean"]
    out = {
        "pointwise_dimension_ge_90": pd_ >= 0.90,
        "pointwise_dimension_within_5_of_energy": abs(pd_ - en) <= 0.05,
        "energy_ge_90": en >= 0.90,
        "others_le_65": max(acc[f]["mean"] for f in FEATURES[:5]) <= 0.65,
    }
    out["all"] = all(out.values())
    return out


# =========================================================================== main
def main(config: Config, run: RunDir) -> dict:
    """Run Simulation I; write figures and tables into ``run``; return the summary."""
    import matplotlib

    matplotlib.use("Agg")
    start = time.perf_counter()
    res = run_replicates(config, run)
    acc = _accuracy_tables(config, res, run)
    curves = _window_tables(config, res, run)
    _plot_bars(config, acc, run)
    smooth = _plot_dimension_plane(config, res["fig_data"], run)
    profile = _dimension_profile(config, res["fig_data"], smooth, run)
    _plot_windows(config, curves, run)
    return {
        "accuracy": acc,
        "replicates": config.replicates,
        "per_class_accuracy": {
            f: {c: float(res["per_class"][f][:, i].mean()) for i, c in enumerate(CLASSES)}
            for f in FEATURES
        },
        "window_accuracy": {"seconds": list(config.windows), "by_feature": curves},
        "dimension_models": {
            c: {
                "n_components_mean": float(np.mean(v["n_components"])),
                "mean_pointwise_dimension": float(np.mean(v["mean_dimension"])),
            }
            for c, v in res["dimension_models"].items()
        },
        "dimension_profile": profile,
        "targets": targets(acc),
        "settings": {k: getattr(config, k) for k in METHOD_KEYS},
        "samples_per_action": config.samples_per_action,
        "figures": [
            "fig06_recognition.png",
            "fig07_energy_dimension.png",
            "fig08_dimension_vs_y.png",
            "window_accuracy.png",
        ],
        "tables": [
            "accuracy.csv",
            "accuracy.md",
            "replicates.csv",
            "fig08_profile.csv",
            "window_accuracy.csv",
            "window_accuracy.md",
        ],
        "wall_time_s": round(time.perf_counter() - start, 2),
    }


#: The paper's value per feature, as the report shows it.
_PAPER_TEXT = {
    **{f: "~50% (chance)" for f in FEATURES[:5]},
    "energy": "~95%",
    "pointwise_dimension": "~92%",
}


def report_rows(summary: Mapping[str, Any]) -> list[report.Row]:
    """The balanced accuracy of every feature beside the paper's."""
    return [
        (
            f"{feature} accuracy",
            paper,
            report.fmt_pct(report.lookup(summary, "accuracy", feature, "mean")),
        )
        for feature, paper in _PAPER_TEXT.items()
    ]


if __name__ == "__main__":
    sys.exit(script_main(NAME, Config, main))
