"""Simulation I as a study: the actions, features and classifiers of the recognition runs.

The recognition experiments (Figs. 6-8 and their sensitivity study) share one design
(docs/science.md §3): two demonstrators perform the swing-up-no-hit task, goal-failed
(G = 0) and goal-achieved (G = theta_min); for every replicate each produces one training
and one test action, from distinct simulation seeds. For each feature of
:data:`goalbayes.recognition.FEATURES` a density is fitted per class on the training action
and every test point goes to the class of larger density (:mod:`goalbayes.recognition`).

Seeds: replicate ``r`` of class ``c`` and split ``s`` is trial ``r`` of
``simulate(seed=child_seed(seed, "action", c, s))``, whatever the number of replicates or
the noise (common random numbers); every density fit has the seed
``child_seed(seed, "density", feature, r)``. So a study with fewer replicates, or another
noise level, reuses the first replicates' random numbers.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping, Sequence
from numbers import Integral, Real
from typing import Any, ClassVar

import numpy as np

from goalbayes._validation import interval, one_of, validate_params
from goalbayes.names import DEFAULT_BACKEND, REFERENCE_BACKEND
from goalbayes.recognition import (
    FEATURES,
    DensityClassifier,
    action_features,
    dimension_classifier,
    gmm_classifier,
)
from goalbayes.sim import EnergyController, Pendulum, Trajectory, simulate
from goalbayes.symbols.method import DEFAULT, MethodConfig
from goalbayes.workflow.config import ConfigError, DemonstrationConfig
from goalbayes.workflow.seeds import child_seed

__all__ = [
    "CLASSES",
    "METHOD",
    "METHOD_CONSTRAINTS",
    "METHOD_KEYS",
    "SPLITS",
    "RecognitionConfig",
    "check_method",
    "classify",
    "density_seed",
    "make_classifier",
    "replicate_features",
    "simulate_actions",
]

CLASSES: tuple[str, str] = ("goal_failed", "goal_achieved")
SPLITS: tuple[str, str] = ("train", "test")
#: The method settings a study may vary, with their types.
METHOD_KEYS: dict[str, type] = {
    "noise_std": float,
    "n_neighbors": int,
    "lags": int,
    "theiler": int,
    "scale": str,
    "common_units": bool,
}


#: Recognition's method configuration: the shared :data:`goalbayes.symbols.DEFAULT`
#: (lags 5, K 20) with K and the lags overridden, because the shared setting fails the
#: recognition bar (pointwise dimension >= 90 % and within 5 points of energy). Balanced
#: accuracy of the pointwise dimension, sigma 0.3, AIC M <= 8, one replicate per seed
#: (mean +- sd over seeds; notes/open_questions_report.md):
#:   development seeds 0-4: shared 59.5 +- 3.1 %, K 20 / lags 20 75.0, K 3 / lags 5 75.9,
#:   K 3 / lags 20 95.7 +- 0.9 (energy 93.9);
#:   held-out seeds 11000-11019: shared 57.3 +- 2.1 %, K 20 / lags 20 72.9 +- 4.2,
#:   K 3 / lags 5 77.0 +- 1.9, K 3 / lags 20 94.9 +- 2.1 (95 % CI 93.9-95.9; energy 93.9).
#: Both overrides are needed (each alone leaves the accuracy near 75 %): the accuracy
#: falls monotonically with K (notes/recognition_report.md), and 20 lags are the paper's.
METHOD: MethodConfig = DEFAULT.replace(n_neighbors=3, embedding_lags=20)


#: Declared constraints of the method settings (:data:`METHOD_KEYS` but ``common_units``).
METHOD_CONSTRAINTS: dict[str, Any] = {
    "noise_std": interval(Real, 0, None, closed="left"),
    "n_neighbors": interval(Integral, 1, None, closed="left"),
    "lags": interval(Integral, 1, None, closed="left"),
    "theiler": interval(Integral, 0, None, closed="left"),
    "scale": one_of("rms", "none"),
}


def check_method(
    *, noise_std: float, n_neighbors: int, lags: int, theiler: int, scale: str, where: str = ""
) -> None:
    """Check method settings against :data:`METHOD_CONSTRAINTS`; ``where`` prefixes the
    message.

    Raises:
        ConfigError: naming the offending setting.
    """
    values = {
        "noise_std": noise_std,
        "n_neighbors": n_neighbors,
        "lags": lags,
        "theiler": theiler,
        "scale": scale,
    }
    try:
        validate_params(values, METHOD_CONSTRAINTS, caller=where.rstrip(": ") or None)
    except ValueError as exc:
        raise ConfigError(str(exc)) from None


@dataclasses.dataclass(frozen=True)
class RecognitionConfig(DemonstrationConfig):
    """Settings of a recognition study (defaults justified in notes/recognition_report.md).

    Attributes:
        noise_std: Torque noise sigma per step (docs/science.md §3); 0.3 reproduces the
            paper's energy accuracy (about 95%; it is 94% here and falls with sigma).
        replicates: Independent train/test pairs per class.
        lags: Delay-embedding lags k of the pointwise dimension (paper: 20, not the
            shared 5; evidence in goalbayes.studies.recognition.METHOD).
        n_neighbors: K of the Weibull-gamma mixture (3, not the shared 20: accuracy 94.9 %
            vs 57.3 % with the shared lags 5 / K 20 on held-out seeds 11000-11019; see
            goalbayes.studies.recognition.METHOD).
        theiler: Theiler window of the mixture fit (self-reference only).
        scale: ``"rms"`` (distances in units of the reference set's RMS radius) or
            ``"none"`` (raw distances).
        common_units: Compare the classes' distance densities in data units (Jacobian
            ``-K log scale``); see :mod:`goalbayes.recognition`.
        max_components: Largest number of mixture components tried by AIC (both kinds).
        spectrum_window: Moving window of the power-spectrum feature (s).
        num_peaks: Peak frequencies per window.
    """

    _parameter_constraints: ClassVar[Mapping[str, Any]] = {
        **METHOD_CONSTRAINTS,
        "theta_min": interval(Real, 0, math.pi, closed="neither"),
        "replicates": interval(Integral, 1, None, closed="left"),
        "max_components": interval(Integral, 1, None, closed="left"),
        "num_peaks": interval(Integral, 1, None, closed="left"),
        "backend": one_of(DEFAULT_BACKEND, REFERENCE_BACKEND),
    }

    noise_std: float = 0.3
    replicates: int = 20
    # The method settings are METHOD's: the shared configuration with K 3 and 20 lags
    # (the evidence is in the comment of METHOD above).
    lags: int = METHOD.embedding_lags
    n_neighbors: int = METHOD.n_neighbors
    theiler: int = METHOD.theiler
    scale: str = "none" if METHOD.scale is None else METHOD.scale
    common_units: bool = True
    max_components: int = METHOD.max_components
    spectrum_window: float = 5.0
    num_peaks: int = 1
    seed: int = 10000  # held out (docs/seeds.md); the settings were chosen on seed 6

    def validate(self) -> None:
        super().validate()
        kept = self.samples_per_action
        w = int(round(self.spectrum_window / self.dt))
        if not 4 <= w <= kept:
            raise ConfigError(
                f"spectrum_window must span 4..{kept} samples, got {self.spectrum_window} s"
            )
        if self.lags + self.n_neighbors + 2 * self.theiler + 1 > kept:
            raise ConfigError(f"lags={self.lags} leave too few of the {kept} kept samples")

    @property
    def samples_per_action(self) -> int:
        """Samples of an action after the transient."""
        return int(round(self.duration / self.dt)) - int(round(self.transient / self.dt))

    def method_settings(self) -> dict[str, Any]:
        """The settings of :data:`METHOD_KEYS`, at their configured values."""
        return {k: getattr(self, k) for k in METHOD_KEYS}

    def method(self) -> MethodConfig:
        """The pointwise dimension's settings as a :class:`~goalbayes.symbols.MethodConfig`
        (:data:`METHOD` with this config's values; recorded in the run's manifest)."""
        return METHOD.replace(
            embedding_lags=self.lags,
            n_neighbors=self.n_neighbors,
            max_components=self.max_components,
            theiler=self.theiler,
            scale=None if self.scale == "none" else self.scale,
        )


def density_seed(config: RecognitionConfig, feature: str, replicate: int) -> int:
    """A 31-bit seed for a replicate's density fits (scikit-learn wants < 2**32)."""
    return child_seed(config.seed, "density", feature, replicate) % (2**31 - 1)


def simulate_actions(
    config: RecognitionConfig, noise_std: float, replicates: int, first_trial: int = 0
) -> dict[tuple[str, str], Trajectory]:
    """``{(class, split): Trajectory}`` of replicates ``first_trial .. first_trial +
    replicates - 1``, transient dropped.

    Trial ``r`` of ``(c, s)`` depends on ``(seed, c, s, r)`` only (and the physics), not on
    ``replicates``, ``first_trial`` or ``noise_std``'s other users: a replicate simulated on
    its own equals the same replicate of a batch, bit for bit.
    """
    body = Pendulum(theta_min=config.theta_min, noise_std=noise_std)
    goals = (config.goal_failed, config.goal_achieved)
    return {
        (cls, split): simulate(
            body,
            EnergyController(goal),
            duration=config.duration,
            dt=config.dt,
            num_trials=replicates,
            seed=child_seed(config.seed, "action", cls, split),
            first_trial=first_trial,
            backend=config.backend,
        ).drop(config.transient)
        for cls, goal in zip(CLASSES, goals, strict=True)
        for split in SPLITS
    }


def replicate_features(
    config: RecognitionConfig,
    trajs: Mapping[tuple[str, str], Trajectory],
    replicate: int,
    *,
    lags: int,
    features: Sequence[str] = FEATURES,
) -> dict[tuple[str, str], dict[str, np.ndarray]]:
    """The features of replicate ``replicate`` of every (class, split).

    Returns:
        ``{(class, split): {feature: (N_feature, D_feature)}}``.
    """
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
    config: RecognitionConfig,
    feature: str,
    replicate: int,
    settings: Mapping[str, Any] | None = None,
) -> DensityClassifier:
    """The unfitted classifier of ``feature`` (``settings`` overrides
    :meth:`RecognitionConfig.method_settings`)."""
    s = {**config.method_settings(), **(settings or {})}
    seed = density_seed(config, feature, replicate)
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
