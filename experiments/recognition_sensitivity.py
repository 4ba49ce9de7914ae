"""Sensitivity of Simulation I (Figs. 6-8) to the noise, K and single method choices.

A tuning study (seeds 1000-9999, docs/seeds.md). Two parts; with the same ``seed`` both
use the first ``replicates`` replicates of ``fig06_recognition`` (common random numbers,
see :mod:`goalbayes.studies.recognition`):

1. a grid over the torque noise sigma (``noise_values``) and the number of neighbours K
   (``neighbors_values``): the pointwise dimension's balanced accuracy per cell, and every
   plain feature's per sigma;
2. single-choice variants at the default setting: each :class:`Variant` overrides some of
   noise_std, n_neighbors, lags, theiler, scale, common_units (TOML: one ``[[variants]]``
   table each), and the pointwise dimension's accuracy is reported.

At the same seed, the row ``default`` of the variants and the grid cell at the default
(sigma, K) equal the first replicates of ``fig06_recognition``.
"""

from __future__ import annotations

import dataclasses
import sys
import time
from collections.abc import Mapping
from numbers import Integral, Real
from typing import Any

import numpy as np

from goalbayes._validation import each, interval
from goalbayes.recognition import FEATURES, per_class_accuracy, summarize
from goalbayes.sim import Trajectory
from goalbayes.studies.recognition import (
    METHOD_KEYS,
    RecognitionConfig,
    check_method,
    classify,
    make_classifier,
    replicate_features,
    simulate_actions,
)
from goalbayes.workflow import ConfigError, RunDir, script_main

NAME = "recognition_sensitivity"
DESCRIPTION = "Figs. 6-8 sensitivity: recognition accuracy over sigma, K and method variants"


@dataclasses.dataclass(frozen=True)
class Variant:
    """One single-choice variant: the settings it changes (None: the study's value)."""

    noise_std: float | None = None
    n_neighbors: int | None = None
    lags: int | None = None
    theiler: int | None = None
    scale: str | None = None
    common_units: bool | None = None

    def __post_init__(self) -> None:
        for key, kind in METHOD_KEYS.items():
            value = getattr(self, key)
            if value is None:
                continue
            if kind is float and isinstance(value, int) and not isinstance(value, bool):
                object.__setattr__(self, key, float(value))
            elif not isinstance(value, kind) or (kind is int and isinstance(value, bool)):
                raise ConfigError(f"variants: {key} must be a {kind.__name__}, got {value!r}")

    def changes(self) -> dict[str, Any]:
        """The settings this variant sets, in :data:`METHOD_KEYS` order."""
        return {k: getattr(self, k) for k in METHOD_KEYS if getattr(self, k) is not None}

    @property
    def label(self) -> str:
        """``key=value,...`` of the changed settings (``default`` when none)."""
        parts = [
            f"{k}={str(v).lower() if isinstance(v, bool) else v}" for k, v in self.changes().items()
        ]
        return ",".join(parts) or "default"


def _variant(value: Any) -> Any:
    if isinstance(value, Mapping):
        unknown = sorted(set(value) - set(METHOD_KEYS))
        if unknown:
            raise ConfigError(
                f"variants: unknown key(s) {', '.join(unknown)}; known: {', '.join(METHOD_KEYS)}"
            )
        return Variant(**value)
    return value


@dataclasses.dataclass(frozen=True)
class Config(RecognitionConfig):
    """Sensitivity settings on top of :class:`~goalbayes.studies.recognition.RecognitionConfig`.

    Attributes:
        replicates: Replicates per cell (the first ones of ``fig06_recognition``).
        noise_values, neighbors_values: The sigma x K grid.
        variants: Single-choice variants at the default setting.
    """

    _parameter_constraints = {
        "noise_values": each(interval(Real, 0, None, closed="left"), allow_empty=True),
        "neighbors_values": each(interval(Integral, 1, None, closed="left"), allow_empty=True),
    }
    SMOKE = {
        "duration": 15.0,
        "transient": 5.0,
        "replicates": 1,
        "lags": 10,
        "max_components": 3,
        "spectrum_window": 2.0,
        "noise_values": (1.0,),
        "neighbors_values": (3,),
        "variants": (Variant(lags=5, n_neighbors=2),),
    }

    replicates: int = 5
    seed: int = 1000  # a tuning study (docs/seeds.md)
    noise_values: tuple[float, ...] = (0.3, 1.0, 3.0)
    neighbors_values: tuple[int, ...] = (2, 3, 5, 10, 20)
    variants: tuple[Variant, ...] = (
        Variant(n_neighbors=1),
        Variant(lags=10),
        Variant(lags=40),
        Variant(theiler=20),
        Variant(scale="none"),
        Variant(common_units=False),
        Variant(n_neighbors=10, common_units=False, noise_std=1.0),
        Variant(n_neighbors=10, theiler=20, noise_std=1.0),
        Variant(n_neighbors=3, noise_std=1.0),
        Variant(noise_std=0.1),
    )

    def __post_init__(self) -> None:
        if isinstance(self.variants, (list, tuple)):
            object.__setattr__(self, "variants", tuple(_variant(v) for v in self.variants))
        super().__post_init__()

    def validate(self) -> None:
        super().validate()
        if not (self.noise_values and self.neighbors_values):
            raise ConfigError("sensitivity needs noise_values and neighbors_values")
        for v in self.variants:
            s = self.settings(v)
            check_method(
                **{k: s[k] for k in METHOD_KEYS if k != "common_units"},
                where=f"variants: {v.label}: ",
            )

    def settings(self, variant: Variant) -> dict[str, Any]:
        """The method settings of ``variant`` (the study's, overridden)."""
        return {**self.method_settings(), **variant.changes()}


def run_grid(config: Config, actions) -> tuple[list[dict], dict[str, Any]]:
    """The sigma x K grid: rows per (sigma, K), and every plain feature per sigma."""
    n = config.replicates
    grid_rows, by_noise = [], {}
    for sigma in config.noise_values:
        trajs = actions(sigma)
        plain = {f: [] for f in FEATURES if f != "pointwise_dimension"}
        pd_acc: dict[int, list[np.ndarray]] = {k: [] for k in config.neighbors_values}
        for r in range(n):
            feats = replicate_features(config, trajs, r, lags=config.lags)
            for f in plain:
                plain[f].append(
                    per_class_accuracy(classify(make_classifier(config, f, r), feats, f))
                )
            for k in config.neighbors_values:
                clf = make_classifier(config, "pointwise_dimension", r, {"n_neighbors": k})
                pd_acc[k].append(per_class_accuracy(classify(clf, feats, "pointwise_dimension")))
        noise = by_noise[f"{sigma:g}"] = summarize(
            {f: np.mean(v, axis=1) for f, v in plain.items()}
        )
        for k in config.neighbors_values:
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
                    "energy_mean": noise["energy"]["mean"],
                    "energy_sd": noise["energy"]["sd"],
                    "angle_mean": noise["angle"]["mean"],
                }
            )
    return grid_rows, by_noise


def run_variants(config: Config, actions) -> list[dict[str, Any]]:
    """The pointwise dimension's accuracy of the default and of every variant."""
    rows = []
    for variant in (Variant(), *config.variants):
        settings = config.settings(variant)
        trajs = actions(settings["noise_std"])
        accs = []
        for r in range(config.replicates):
            feats = replicate_features(
                config, trajs, r, lags=settings["lags"], features=("pointwise_dimension",)
            )
            clf = make_classifier(config, "pointwise_dimension", r, settings)
            accs.append(per_class_accuracy(classify(clf, feats, "pointwise_dimension")))
        a = np.array(accs)
        s = summarize({"x": a.mean(axis=1)})["x"]
        rows.append(
            {
                "variant": variant.label,
                **settings,
                "mean": s["mean"],
                "sd": s["sd"],
                "goal_failed": float(a[:, 0].mean()),
                "goal_achieved": float(a[:, 1].mean()),
            }
        )
    return rows


def run_sensitivity(config: Config) -> dict[str, Any]:
    """Both parts; the actions of each sigma are simulated once."""
    memo: dict[float, dict[tuple[str, str], Trajectory]] = {}

    def actions(sigma: float) -> dict[tuple[str, str], Trajectory]:
        if sigma not in memo:
            memo[sigma] = simulate_actions(config, sigma, config.replicates)
        return memo[sigma]

    grid, by_noise = run_grid(config, actions)
    return {"grid": grid, "by_noise": by_noise, "variants": run_variants(config, actions)}


def _pm(mean: float, sd: float) -> str:
    return f"{100 * mean:.1f} ± {100 * sd:.1f}"


def _tables(config: Config, sens: Mapping[str, Any], run: RunDir) -> None:
    run.write_table("sensitivity.csv", None, sens["grid"])
    ks = list(config.neighbors_values)
    md_rows = []
    for sigma in config.noise_values:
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
    header = ["sigma", *(f"pointwise dim. K={k}" for k in ks), "energy", "angle"]
    run.write_table("sensitivity.md", header, md_rows)
    run.write_table("variants.csv", None, sens["variants"])
    run.write_table(
        "variants.md",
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
    )


def _plot(config: Config, sens: Mapping[str, Any], run: RunDir) -> None:
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6.5, 4.2), constrained_layout=True)
    for i, sigma in enumerate(config.noise_values):
        rows = [r for r in sens["grid"] if r["noise_std"] == sigma]
        ks = [r["n_neighbors"] for r in rows]
        ax.errorbar(
            ks, [100 * r["mean"] for r in rows], yerr=[100 * r["sd"] for r in rows],
            fmt="o-", c=f"C{i}", capsize=3, label=f"pointwise dimension, noise {sigma:g}",
        )  # fmt: skip
        ax.axhline(
            100 * rows[0]["energy_mean"], c=f"C{i}", ls="--", lw=1, label=f"energy, noise {sigma:g}"
        )
    ax.axhline(50, color="k", lw=0.8, ls=":", label="chance")
    ax.set(
        xscale="log",
        xlabel="K (neighbours)",
        ylabel="balanced accuracy (%)",
        title=f"Accuracy against noise and K ({config.replicates} replicates per point)",
    )
    ax.set_xticks(list(config.neighbors_values), [str(k) for k in config.neighbors_values])
    ax.minorticks_off()
    ax.legend(fontsize=7)
    run.save_figure("sensitivity.png", fig)


def main(config: Config, run: RunDir) -> dict:
    """Run both parts; write tables and the figure; return the summary."""
    import matplotlib

    matplotlib.use("Agg")
    start = time.perf_counter()
    sens = run_sensitivity(config)
    _tables(config, sens, run)
    _plot(config, sens, run)
    return {
        "replicates": config.replicates,
        "grid": sens["grid"],
        "by_noise": sens["by_noise"],
        "variants": sens["variants"],
        "settings": config.method_settings(),
        "figures": ["sensitivity.png"],
        "tables": ["sensitivity.csv", "sensitivity.md", "variants.csv", "variants.md"],
        "wall_time_s": round(time.perf_counter() - start, 2),
    }


if __name__ == "__main__":
    sys.exit(script_main(NAME, Config, main))
