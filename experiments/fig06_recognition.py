"""Paper Figs. 6-8 (Simulation I): recognising goal-failed vs goal-achieved actions.

Two demonstrators perform the swing-up-no-hit task (``theta_min = pi/8``): goal-failed
(G = 0) and goal-achieved (G = theta_min). For every replicate, each demonstrator
produces one training and one test action, from distinct simulation seeds; each is 60 s
with the first 10 s dropped (5000 samples). For each feature of
:data:`goalbayes.recognition.FEATURES` a density is fitted per class on the training
action (Gaussian mixture with AIC for the six plain features, the Weibull-gamma mixture
with AIC on the delay-embedded positions for the pointwise dimension, the test point's
neighbours searched in the class's training set) and every test point goes to the class
of larger density. Reported: the balanced accuracy per feature, mean and sd over
replicates (Fig. 6), the y-position / energy plane coloured by the neighbourhood-averaged
pointwise dimension (Fig. 7) and that dimension against y (Fig. 8).

Beyond the paper: (i) whole-action classification, summing the point log-densities over
windows of the test action, with accuracy against the window length; (ii) a sensitivity
study (``sensitivity = true``) over the torque noise sigma and the number of neighbours
K, plus single-choice variants (embedding lags, Theiler window, scale convention, ...)
at the default setting. Seeds: replicate ``r`` of class ``c`` and split ``s`` is trial
``r`` of ``simulate(seed=child_seed(seed, "action", c, s))``, the same for every sigma
(common random numbers), and every density fit has a seed derived from
``(seed, "density", feature, r)``; so the sensitivity row at the default setting equals
the first replicates of the main run.
"""

from __future__ import annotations

import csv
import dataclasses
import io
import math
import sys
import time
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
from scipy.spatial import cKDTree

from goalbayes.recognition import (
    FEATURES,
    DensityClassifier,
    action_features,
    dimension_classifier,
    gmm_classifier,
    per_class_accuracy,
    summarize,
    window_accuracy,
)
from goalbayes.sim.pendulum import EnergyController, Pendulum, Trajectory, simulate
from goalbayes.workflow.runs import ConfigError, ExperimentConfig, RunDir, child_seed, script_main

NAME = "fig06_recognition"
DESCRIPTION = "Figs. 6-8: recognising goal-failed vs goal-achieved actions by feature densities"

CLASSES: tuple[str, str] = ("goal_failed", "goal_achieved")
SPLITS: tuple[str, str] = ("train", "test")
#: Approximate values read from the paper's text (section 3.3).
PAPER_ACCURACY: dict[str, float] = {"energy": 0.95, "pointwise_dimension": 0.92}
#: Keys a sensitivity variant may override, with their types.
VARIANT_KEYS: dict[str, type] = {
    "noise_std": float,
    "n_neighbors": int,
    "lags": int,
    "theiler": int,
    "scale": str,
    "common_units": bool,
}
#: Width of the band of y just below the bound cos(theta_min) called "near the bound".
TOP_BAND = 0.05
_LABELS = {
    "angle": "angle",
    "velocity": "velocity",
    "acceleration": "acceleration",
    "jerk": "jerk",
    "power_spectrum": "power spectrum",
    "energy": "mechanical energy",
    "pointwise_dimension": "pointwise dimension",
}


# =========================================================================== config
def _check_method(
    *, noise_std: float, n_neighbors: int, lags: int, theiler: int, scale: str, where: str
) -> None:
    """Range checks shared by the config and its sensitivity variants."""
    if not (math.isfinite(noise_std) and noise_std >= 0):
        raise ConfigError(f"{where}noise_std must be finite and >= 0, got {noise_std}")
    if n_neighbors < 1:
        raise ConfigError(f"{where}n_neighbors must be >= 1, got {n_neighbors}")
    if lags < 1:
        raise ConfigError(f"{where}lags must be >= 1, got {lags}")
    if theiler < 0:
        raise ConfigError(f"{where}theiler must be >= 0, got {theiler}")
    if scale not in ("rms", "none"):
        raise ConfigError(f"{where}scale must be 'rms' or 'none', got {scale!r}")


def parse_variant(text: str) -> dict[str, Any]:
    """Parse a variant ``"key=value[,key=value...]"`` (keys from :data:`VARIANT_KEYS`).

    Raises:
        ConfigError: naming the offending variant and key.
    """
    out: dict[str, Any] = {}
    for part in text.split(","):
        key, sep, raw = (s.strip() for s in part.partition("="))
        if not sep or key not in VARIANT_KEYS:
            raise ConfigError(
                f"variants: {text!r} must be key=value pairs with keys in {', '.join(VARIANT_KEYS)}"
            )
        kind = VARIANT_KEYS[key]
        try:
            if kind is bool:
                if raw.lower() not in ("true", "false"):
                    raise ValueError
                value: Any = raw.lower() == "true"
            else:
                value = kind(raw)
        except ValueError as exc:
            raise ConfigError(f"variants: {key} in {text!r} must be a {kind.__name__}") from exc
        out[key] = value
    return out


@dataclasses.dataclass(frozen=True)
class Config(ExperimentConfig):
    """Simulation I settings (defaults justified in notes/recognition_report.md).

    Attributes:
        theta_min: Half-width of the infeasible region (rad).
        noise_std: Torque noise sigma per step (docs/science.md §3); 0.3 reproduces the paper's
            energy accuracy (about 95%; it is 94% here and falls with sigma).
        duration, transient, dt: Run length, dropped transient (s) and time step.
        replicates: Independent train/test pairs per class.
        lags: Delay-embedding lags k of the pointwise dimension (paper: 20).
        n_neighbors: K of the Weibull-gamma mixture.
        theiler: Theiler window of the mixture fit (self-reference only).
        scale: ``"rms"`` (distances in units of the reference set's RMS radius) or
            ``"none"`` (raw distances).
        common_units: Compare the classes' distance densities in data units (Jacobian
            ``-K log scale``); see :mod:`goalbayes.recognition`.
        max_components: Largest number of mixture components tried by AIC (both kinds).
        spectrum_window: Moving window of the power-spectrum feature (s).
        num_peaks: Peak frequencies per window.
        windows: Window lengths (s) of whole-action classification; a window longer
            than a feature's test action is cut to the whole action.
        neighborhood: Neighbours averaged over in the y-energy plane (Figs. 7-8).
        sensitivity: Also run the sensitivity study.
        sensitivity_noise, sensitivity_neighbors: Its sigma x K grid.
        sensitivity_replicates: Replicates per cell (the first ones of the main run).
        variants: Single-choice variants at the default setting, each
            ``"key=value[,key=value]"`` with keys noise_std, n_neighbors, lags, theiler,
            scale, common_units.
        backend: Simulator backend, ``"numba"`` or ``"eager"`` (agree to ~1e-13).
    """

    theta_min: float = math.pi / 8
    noise_std: float = 0.3
    duration: float = 60.0
    transient: float = 10.0
    dt: float = 0.01
    replicates: int = 20
    lags: int = 20
    n_neighbors: int = 3
    theiler: int = 0
    scale: str = "rms"
    common_units: bool = True
    max_components: int = 8
    spectrum_window: float = 5.0
    num_peaks: int = 1
    windows: tuple[float, ...] = (0.1, 0.2, 0.5, 1.0, 2.0, 5.0, 10.0, 20.0, 50.0)
    neighborhood: int = 100
    sensitivity: bool = True
    sensitivity_noise: tuple[float, ...] = (0.3, 1.0, 3.0)
    sensitivity_neighbors: tuple[int, ...] = (2, 3, 5, 10, 20)
    sensitivity_replicates: int = 5
    variants: tuple[str, ...] = (
        "n_neighbors=1",
        "lags=10",
        "lags=40",
        "theiler=20",
        "scale=none",
        "common_units=false",
        "n_neighbors=10,common_units=false,noise_std=1.0",
        "n_neighbors=10,theiler=20,noise_std=1.0",
        "n_neighbors=3,noise_std=1.0",
        "noise_std=0.1",
    )
    backend: str = "numba"
    seed: int = 6

    def validate(self) -> None:
        super().validate()
        if not 0.0 < self.theta_min < math.pi:
            raise ConfigError(f"theta_min must be in (0, pi), got {self.theta_min}")
        if not (math.isfinite(self.dt) and self.dt > 0):
            raise ConfigError(f"dt must be > 0, got {self.dt}")
        if not 0 <= self.transient < self.duration:
            raise ConfigError(f"transient must be in [0, duration), got {self.transient}")
        kept = int(round(self.duration / self.dt)) - int(round(self.transient / self.dt))
        _check_method(
            noise_std=self.noise_std,
            n_neighbors=self.n_neighbors,
            lags=self.lags,
            theiler=self.theiler,
            scale=self.scale,
            where="",
        )
        w = int(round(self.spectrum_window / self.dt))
        if not 4 <= w <= kept:
            raise ConfigError(
                f"spectrum_window must span 4..{kept} samples, got {self.spectrum_window} s"
            )
        if self.lags + self.n_neighbors + 2 * self.theiler + 1 > kept:
            raise ConfigError(f"lags={self.lags} leave too few of the {kept} kept samples")
        for name, low in (
            ("replicates", 1),
            ("max_components", 1),
            ("num_peaks", 1),
            ("neighborhood", 1),
            ("sensitivity_replicates", 1),
        ):
            if getattr(self, name) < low:
                raise ConfigError(f"{name} must be >= {low}, got {getattr(self, name)}")
        if not self.windows or any(not (math.isfinite(v) and v > 0) for v in self.windows):
            raise ConfigError(f"windows must be positive lengths in s, got {self.windows}")
        if any(int(round(v / self.dt)) < 1 for v in self.windows):
            raise ConfigError(f"every window must be at least one step dt={self.dt}")
        if any(not (math.isfinite(v) and v >= 0) for v in self.sensitivity_noise):
            raise ConfigError(f"sensitivity_noise must be >= 0, got {self.sensitivity_noise}")
        if any(k < 1 for k in self.sensitivity_neighbors):
            raise ConfigError(
                f"sensitivity_neighbors must be >= 1, got {self.sensitivity_neighbors}"
            )
        if self.sensitivity and not (self.sensitivity_noise and self.sensitivity_neighbors):
            raise ConfigError("sensitivity needs sensitivity_noise and sensitivity_neighbors")
        for text in self.variants:
            settings = {**self.method(), **parse_variant(text)}
            _check_method(
                **{k: settings[k] for k in ("noise_std", "n_neighbors", "lags", "theiler")},
                scale=settings["scale"],
                where=f"variants: {text!r}: ",
            )
        if self.backend not in ("numba", "eager"):
            raise ConfigError(f"backend must be 'numba' or 'eager', got {self.backend!r}")

    def method(self) -> dict[str, Any]:
        """The settings a variant can override, at their configured values."""
        return {k: getattr(self, k) for k in VARIANT_KEYS}

    def smoke(self) -> Config:
        return dataclasses.replace(
            self,
            duration=15.0,
            transient=5.0,
            replicates=2,
            lags=10,
            max_components=3,
            spectrum_window=2.0,
            windows=(0.1, 1.0, 10.0),
            neighborhood=20,
            sensitivity=True,
            sensitivity_noise=(1.0,),
            sensitivity_neighbors=(3,),
            sensitivity_replicates=1,
            variants=("lags=5,n_neighbors=2",),
        )


# =========================================================================== pieces
def _density_seed(config: Config, feature: str, replicate: int) -> int:
    """A 31-bit seed for a replicate's density fits (scikit-learn wants < 2**32)."""
    return child_seed(config.seed, "density", feature, replicate) % (2**31 - 1)


def simulate_actions(
    config: Config, noise_std: float, replicates: int
) -> dict[tuple[str, str], Trajectory]:
    """``{(class, split): Trajectory}`` with ``replicates`` trials each, transient dropped.

    Trial ``r`` of ``(c, s)`` depends on ``(seed, c, s, r)`` only (and the physics), not on
    ``replicates`` or ``noise_std``'s other users.
    """
    body = Pendulum(theta_min=config.theta_min, noise_std=noise_std)
    goals = (0.0, config.theta_min)
    out = {}
    for cls, goal in zip(CLASSES, goals, strict=True):
        for split in SPLITS:
            out[(cls, split)] = simulate(
                body,
                EnergyController(goal),
                duration=config.duration,
                dt=config.dt,
                num_trials=replicates,
                seed=child_seed(config.seed, "action", cls, split),
                backend=config.backend,
            ).drop(config.transient)
    return out


def replicate_features(
    config: Config,
    trajs: Mapping[tuple[str, str], Trajectory],
    replicate: int,
    *,
    lags: int,
    features: Sequence[str] = FEATURES,
) -> dict[tuple[str, str], dict[str, np.ndarray]]:
    """The features of replicate ``replicate`` of every (class, split)."""
    out = {}
    for key, traj in trajs.items():
        body = traj.body
        out[key] = action_features(
            traj.theta[replicate].numpy(),
            traj.omega[replicate].numpy(),
            dt=traj.dt,
            mass=float(body.mass),
            length=float(body.length),
            gravity=float(body.gravity),
            lags=lags,
            spectrum_window=config.spectrum_window,
            num_peaks=config.num_peaks,
            features=features,
        )
    return out


def make_classifier(
    config: Config, feature: str, replicate: int, settings: Mapping[str, Any] | None = None
) -> DensityClassifier:
    """The unfitted classifier of ``feature`` (``settings`` overrides :meth:`Config.method`)."""
    s = {**config.method(), **(settings or {})}
    seed = _density_seed(config, feature, replicate)
    if feature == "pointwise_dimension":
        return dimension_classifier(
            s["n_neighbors"],
            max_components=config.max_components,
            theiler=s["theiler"],
            scale=None if s["scale"] == "none" else "rms",
            common_units=s["common_units"],
            random_state=seed,
        )
    return gmm_classifier(config.max_components, random_state=seed)


def classify(
    clf: DensityClassifier,
    feats: Mapping[tuple[str, str], Mapping[str, np.ndarray]],
    feature: str,
) -> list[np.ndarray]:
    """Fit ``clf`` on the training actions; ``(N_c, 2)`` test log-densities per class."""
    clf.fit([feats[(c, "train")][feature] for c in CLASSES])
    return [clf.log_densities(feats[(c, "test")][feature]) for c in CLASSES]


def window_samples(config: Config, n_points: int) -> list[int]:
    """Window lengths in points for :attr:`Config.windows`, cut to ``n_points``."""
    return [min(max(int(round(w / config.dt)), 1), n_points) for w in config.windows]


def neighbor_average(points: np.ndarray, values: np.ndarray, k: int) -> np.ndarray:
    """Mean of ``values`` ``(N,)`` over each point's ``k`` nearest neighbours (itself
    included) among ``points`` ``(N, D)``."""
    k = min(int(k), points.shape[0])
    _, idx = cKDTree(points).query(points, k=k)
    idx = idx.reshape(points.shape[0], k)
    return values[idx].mean(axis=1)


# =========================================================================== main run
def run_replicates(config: Config) -> dict[str, Any]:
    """The main study: every feature, every replicate, point and window accuracies."""
    trajs = simulate_actions(config, config.noise_std, config.replicates)
    per_class = {f: [] for f in FEATURES}  # f -> list of (2,)
    windows = {f: [] for f in FEATURES}  # f -> list of (n_windows,) balanced
    window_points = {}
    dim_models = {c: {"n_components": [], "mean_dimension": []} for c in CLASSES}
    fig_data: dict[str, Any] = {}
    for r in range(config.replicates):
        feats = replicate_features(config, trajs, r, lags=config.lags)
        for f in FEATURES:
            clf = make_classifier(config, f, r)
            lds = classify(clf, feats, f)
            per_class[f].append(per_class_accuracy(lds))
            n_min = min(ld.shape[0] for ld in lds)
            wins = window_samples(config, n_min)
            window_points[f] = wins
            windows[f].append([float(window_accuracy(lds, w).mean()) for w in wins])
            if f == "pointwise_dimension":
                for c, est in zip(CLASSES, clf.estimators_, strict=True):
                    dims = est.pointwise_dimension(feats[(c, "train")][f])
                    dim_models[c]["n_components"].append(int(est.n_components_))
                    dim_models[c]["mean_dimension"].append(float(dims.mean()))
                    if r == 0:
                        traj = trajs[(c, "train")]
                        n = dims.shape[0]
                        fig_data[c] = {
                            "y": traj.positions()[0, :n, 1].numpy() / float(traj.body.length),
                            "energy": traj.energy()[0, :n].numpy(),
                            "dimension": dims,
                            "component_dimensions": est.dimensions_.tolist(),
                            "weights": est.weights_.tolist(),
                        }
    return {
        "per_class": {f: np.array(v) for f, v in per_class.items()},
        "windows": {f: np.array(v) for f, v in windows.items()},
        "window_points": window_points,
        "dimension_models": dim_models,
        "fig_data": fig_data,
    }


# =========================================================================== sensitivity
def run_sensitivity(config: Config) -> dict[str, Any]:
    """The sigma x K grid (all features per sigma) and the single-choice variants."""
    n = config.sensitivity_replicates
    cache: dict[float, dict[tuple[str, str], Trajectory]] = {}

    def actions(sigma: float) -> dict[tuple[str, str], Trajectory]:
        if sigma not in cache:
            cache[sigma] = simulate_actions(config, sigma, n)
        return cache[sigma]

    grid_rows = []
    by_noise: dict[str, dict[str, dict[str, float]]] = {}
    for sigma in config.sensitivity_noise:
        trajs = actions(sigma)
        plain = {f: [] for f in FEATURES if f != "pointwise_dimension"}
        pd_acc: dict[int, list[np.ndarray]] = {k: [] for k in config.sensitivity_neighbors}
        for r in range(n):
            feats = replicate_features(config, trajs, r, lags=config.lags)
            for f in plain:
                plain[f].append(
                    per_class_accuracy(classify(make_classifier(config, f, r), feats, f))
                )
            for k in config.sensitivity_neighbors:
                clf = make_classifier(config, "pointwise_dimension", r, {"n_neighbors": k})
                pd_acc[k].append(per_class_accuracy(classify(clf, feats, "pointwise_dimension")))
        by_noise[f"{sigma:g}"] = summarize({f: np.mean(v, axis=1) for f, v in plain.items()})
        for k in config.sensitivity_neighbors:
            a = np.array(pd_acc[k])
            s = summarize({"x": a.mean(axis=1)})["x"]
            grid_rows.append(
                {
                    "noise_std": sigma,
                    "n_neighbors": k,
                    "mean": s["mean"],
                    "sd": s["sd"],
                    "goal_failed": float(a[:, 0].mean()),
                    "goal_achieved": float(a[:, 1].mean()),
                    "energy_mean": by_noise[f"{sigma:g}"]["energy"]["mean"],
                    "energy_sd": by_noise[f"{sigma:g}"]["energy"]["sd"],
                    "angle_mean": by_noise[f"{sigma:g}"]["angle"]["mean"],
                }
            )
    variant_rows = []
    for text in ("default", *config.variants):
        settings = {**config.method(), **({} if text == "default" else parse_variant(text))}
        trajs = actions(settings["noise_std"])
        accs = []
        for r in range(n):
            feats = replicate_features(
                config, trajs, r, lags=settings["lags"], features=("pointwise_dimension",)
            )
            clf = make_classifier(config, "pointwise_dimension", r, settings)
            accs.append(per_class_accuracy(classify(clf, feats, "pointwise_dimension")))
        a = np.array(accs)
        s = summarize({"x": a.mean(axis=1)})["x"]
        variant_rows.append(
            {
                "variant": text,
                **{k: settings[k] for k in VARIANT_KEYS},
                "mean": s["mean"],
                "sd": s["sd"],
                "goal_failed": float(a[:, 0].mean()),
                "goal_achieved": float(a[:, 1].mean()),
            }
        )
    return {"replicates": n, "grid": grid_rows, "by_noise": by_noise, "variants": variant_rows}


# =========================================================================== output
def _pm(mean: float, sd: float) -> str:
    return f"{100 * mean:.1f} ± {100 * sd:.1f}"


def _csv(rows: Sequence[Mapping[str, Any]]) -> str:
    """RFC-4180 CSV of dict rows (header from the first row; floats to 6 digits)."""
    buf = io.StringIO()
    writer = csv.writer(buf, lineterminator="\n")
    writer.writerow(list(rows[0]))
    for r in rows:
        writer.writerow([f"{v:.6g}" if isinstance(v, float) else v for v in r.values()])
    return buf.getvalue()


def _markdown(header: Sequence[str], rows: Sequence[Sequence[Any]]) -> str:
    lines = ["| " + " | ".join(header) + " |", "|" + "|".join("---" for _ in header) + "|"]
    lines += ["| " + " | ".join(str(c) for c in row) + " |" for row in rows]
    return "\n".join(lines) + "\n"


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
    ax.set_xticks(x, [_LABELS[f] for f in FEATURES], rotation=30, ha="right")
    ax.set(
        ylabel="balanced accuracy (%)",
        ylim=(0, 105),
        title=f"Fig. 6: recognition, {config.replicates} replicates "
        f"(sigma={config.noise_std:g}, K={config.n_neighbors}, k={config.lags})",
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
        ax.axvline(bound, ls="--", c="k", lw=0.8)
        ax.set(
            xlabel="y position (cos theta)",
            title=c.replace("_", "-"),
        )
    axes[0].set_ylabel("mechanical energy")
    fig.colorbar(sc, ax=axes, label=f"pointwise dimension ({config.neighborhood}-NN average)")
    run.save_figure("fig07_energy_dimension.png", fig)

    fig, ax = plt.subplots(figsize=(6.5, 4.2), constrained_layout=True)
    for i, c in enumerate(CLASSES):
        ax.scatter(fig_data[c]["y"], smooth[c], s=2, c=f"C{3 * i}", label=c.replace("_", "-"))
    ax.axvline(bound, ls="--", c="k", lw=0.8)
    ax.set(
        xlabel="y position (cos theta)",
        ylabel=f"pointwise dimension ({config.neighborhood}-NN average)",
        title="Fig. 8: averaged pointwise dimension vs y",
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
        ax.plot(secs, m, "o-", ms=3, c=f"C{i}", label=_LABELS[f])
        ax.fill_between(secs, m - s, np.minimum(m + s, 100), color=f"C{i}", alpha=0.12)
    ax.axhline(50, color="k", lw=0.8, ls=":")
    ax.set(
        xscale="log",
        xlabel="window length (s)",
        ylabel="balanced accuracy (%)",
        ylim=(40, 101),
        title="Whole-action classification: summed point log-densities",
    )
    ax.legend(fontsize=7, ncol=2, loc="lower right")
    run.save_figure("window_accuracy.png", fig)


def _plot_sensitivity(config: Config, sens: Mapping[str, Any], run: RunDir) -> None:
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6.5, 4.2), constrained_layout=True)
    for i, sigma in enumerate(config.sensitivity_noise):
        rows = [r for r in sens["grid"] if r["noise_std"] == sigma]
        ks = [r["n_neighbors"] for r in rows]
        ax.errorbar(
            ks, [100 * r["mean"] for r in rows], yerr=[100 * r["sd"] for r in rows],
            fmt="o-", c=f"C{i}", capsize=3, label=f"pointwise dim., sigma={sigma:g}",
        )  # fmt: skip
        ax.axhline(100 * rows[0]["energy_mean"], c=f"C{i}", ls="--", lw=1)
    ax.plot([], [], "k--", lw=1, label="energy (same sigma)")
    ax.axhline(50, color="k", lw=0.8, ls=":")
    ax.set(
        xscale="log",
        xlabel="K (neighbours)",
        ylabel="balanced accuracy (%)",
        title=f"Sensitivity ({sens['replicates']} replicates per cell, k={config.lags})",
    )
    ax.set_xticks(
        list(config.sensitivity_neighbors), [str(k) for k in config.sensitivity_neighbors]
    )
    ax.minorticks_off()
    ax.legend(fontsize=7)
    run.save_figure("sensitivity.png", fig)


def main(config: Config, run: RunDir) -> dict:
    """Run Simulation I; write figures and tables into ``run``; return the summary."""
    import matplotlib

    matplotlib.use("Agg")
    start = time.perf_counter()
    res = run_replicates(config)
    balanced = {f: a.mean(axis=1) for f, a in res["per_class"].items()}
    acc = summarize(balanced)

    # ------------------------------------------------------------- tables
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
    run.write_text("accuracy.csv", _csv(rows))
    run.write_text(
        "accuracy.md",
        _markdown(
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
        ),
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
    run.write_text("replicates.csv", _csv(rep_rows))

    curves = {}
    win_rows = []
    for f in FEATURES:
        w = res["windows"][f]
        curves[f] = {
            "mean": w.mean(axis=0).tolist(),
            "sd": (w.std(axis=0, ddof=1) if w.shape[0] > 1 else np.zeros(w.shape[1])).tolist(),
        }
        for i, secs in enumerate(config.windows):
            win_rows.append(
                {
                    "feature": f,
                    "window_s": secs,
                    "window_points": res["window_points"][f][i],
                    "mean": curves[f]["mean"][i],
                    "sd": curves[f]["sd"][i],
                }
            )
    run.write_text("window_accuracy.csv", _csv(win_rows))
    run.write_text(
        "window_accuracy.md",
        _markdown(
            ["window (s)", *FEATURES],
            [
                [f"{secs:g}", *(_pm(curves[f]["mean"][i], curves[f]["sd"][i]) for f in FEATURES)]
                for i, secs in enumerate(config.windows)
            ],
        ),
    )

    # ------------------------------------------------------------- figures
    _plot_bars(config, acc, run)
    smooth = _plot_dimension_plane(config, res["fig_data"], run)
    edges = np.linspace(-1.0, 1.0, 11)
    profile_rows = []
    for lo, hi in zip(edges[:-1], edges[1:], strict=True):
        row: dict[str, Any] = {"y_low": float(lo), "y_high": float(hi)}
        for c in CLASSES:
            y = res["fig_data"][c]["y"]
            sel = (y >= lo) & ((y < hi) if hi < 1.0 else (y <= hi))
            row[c] = float(smooth[c][sel].mean()) if sel.any() else float("nan")
            row[f"{c}_points"] = int(sel.sum())
        profile_rows.append(row)
    run.write_text("fig08_profile.csv", _csv(profile_rows))
    top = math.cos(config.theta_min) - TOP_BAND
    dimension_profile = {
        c: {
            "near_bound": float(smooth[c][res["fig_data"][c]["y"] >= top].mean())
            if (res["fig_data"][c]["y"] >= top).any()
            else float("nan"),
            "below_horizontal": float(smooth[c][res["fig_data"][c]["y"] <= 0].mean()),
            "min": float(smooth[c].min()),
            "max": float(smooth[c].max()),
        }
        for c in CLASSES
    }
    _plot_windows(config, curves, run)
    figures = [
        "fig06_recognition.png",
        "fig07_energy_dimension.png",
        "fig08_dimension_vs_y.png",
        "window_accuracy.png",
    ]
    tables = [
        "accuracy.csv",
        "accuracy.md",
        "replicates.csv",
        "fig08_profile.csv",
        "window_accuracy.csv",
        "window_accuracy.md",
    ]
    main_wall = time.perf_counter() - start

    pd_, en = acc["pointwise_dimension"]["mean"], acc["energy"]["mean"]
    others = [acc[f]["mean"] for f in FEATURES[:5]]
    targets = {
        "pointwise_dimension_ge_90": pd_ >= 0.90,
        "pointwise_dimension_within_5_of_energy": abs(pd_ - en) <= 0.05,
        "energy_ge_90": en >= 0.90,
        "others_le_65": max(others) <= 0.65,
    }
    targets["all"] = all(targets.values())
    summary: dict[str, Any] = {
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
        "dimension_profile": dimension_profile,
        "targets": targets,
        "settings": {k: getattr(config, k) for k in VARIANT_KEYS},
        "samples_per_action": int(round(config.duration / config.dt))
        - int(round(config.transient / config.dt)),
        "main_wall_time_s": round(main_wall, 2),
    }

    if config.sensitivity:
        t0 = time.perf_counter()
        sens = run_sensitivity(config)
        run.write_text("sensitivity.csv", _csv(sens["grid"]))
        ks = list(config.sensitivity_neighbors)
        md_rows = []
        for sigma in config.sensitivity_noise:
            cells = {r["n_neighbors"]: r for r in sens["grid"] if r["noise_std"] == sigma}
            bn = sens["by_noise"][f"{sigma:g}"]
            md_rows.append(
                [
                    f"{sigma:g}",
                    *(_pm(cells[k]["mean"], cells[k]["sd"]) for k in ks),
                    _pm(bn["energy"]["mean"], bn["energy"]["sd"]),
                    _pm(bn["angle"]["mean"], bn["angle"]["sd"]),
                ]
            )
        run.write_text(
            "sensitivity.md",
            _markdown(
                ["sigma", *(f"pointwise dim. K={k}" for k in ks), "energy", "angle"], md_rows
            ),
        )
        run.write_text("variants.csv", _csv(sens["variants"]))
        run.write_text(
            "variants.md",
            _markdown(
                ["variant", "pointwise dim. (%)", "goal-failed (%)", "goal-achieved (%)"],
                [
                    [
                        r["variant"],
                        _pm(r["mean"], r["sd"]),
                        f"{100 * r['goal_failed']:.1f}",
                        f"{100 * r['goal_achieved']:.1f}",
                    ]
                    for r in sens["variants"]
                ],
            ),
        )
        _plot_sensitivity(config, sens, run)
        figures.append("sensitivity.png")
        tables += ["sensitivity.csv", "sensitivity.md", "variants.csv", "variants.md"]
        summary["sensitivity"] = {
            "replicates": sens["replicates"],
            "grid": sens["grid"],
            "by_noise": sens["by_noise"],
            "variants": sens["variants"],
            "wall_time_s": round(time.perf_counter() - t0, 2),
        }
    summary["figures"] = figures
    summary["tables"] = tables
    summary["wall_time_s"] = round(time.perf_counter() - start, 2)
    return summary


if __name__ == "__main__":
    sys.exit(script_main(NAME, Config, main))
