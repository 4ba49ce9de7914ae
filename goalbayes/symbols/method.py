"""One frozen configuration of the DoF-dynamics method (docs/science.md §4.1-4.3).

Recognition, completion and inference all run the same pipeline: delay-embed the positions
(``embedding_lags``), fit a Weibull-gamma mixture to the K-NN distances (``n_neighbors``,
the component-selection rule, ``max_components``, restarts), symbolise, count transitions
and smooth them (``pseudocount``), and, for completion and inference, simulate
``num_actions`` candidate actions per goal. :class:`MethodConfig` holds these settings in
one validated, frozen object that a task passes on and records in its manifest
(:meth:`MethodConfig.to_dict`); :data:`DEFAULT` is the shared configuration.

:data:`TASK_SETTINGS` records what each task ran before the shared configuration existed,
with its provenance, so that a task that keeps another value can point at the evidence:

* ``recognition`` (Fig. 6): K 3, 20 lags (the paper's lags; K 3 picked so that the
  dimension classifier lands near the paper's accuracy, notes/recognition_report.md);
* ``completion`` (Figs. 10-12): K 20, 5 lags (picked on demonstration seeds 1-3 of
  Fig. 10), 20 actions per goal;
* ``inference`` (the goal posterior): K 10, 5 lags (picked on demonstration seeds
  100-109), 8 mental simulations per grid point.

Each uses AIC over ``M <= 8`` and pseudocount 0.5 (the Jeffreys prior). :data:`DEFAULT`
equals the inference setting (with 20 actions per goal), the one checked by SBC; the
component-selection rule is AIC until the measurements in ``notes/dimension_report.md``
(held-out seeds) settle the corrected rule.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from numbers import Integral, Real
from typing import Any, ClassVar

from goalbayes._validation import Interval, StrOptions, validate_params
from goalbayes.dimension import WeibullGammaMixture
from goalbayes.dimension.selection import CRITERIA

__all__ = ["DEFAULT", "TASK_SETTINGS", "MethodConfig"]


@dataclasses.dataclass(frozen=True)
class MethodConfig:
    """The settings of the DoF-dynamics method, validated on construction.

    Args:
        embedding_lags: Delay-embedding lags ``k`` (``2 k`` dimensions of the positions).
        n_neighbors: K of the K-NN distances.
        n_components: Component-selection rule, ``"aic"`` or ``"bic"``, or a fixed M.
        max_components: Largest M a selection rule tries.
        autocorrelation_time: Effective-sample-size correction of the selection rule:
            ``None`` (points independent), ``"auto"`` (estimated) or ``tau >= 1``
            (:mod:`goalbayes.dimension.selection`).
        n_init: Quantile / k-means++ starts per M (restarts).
        theiler: Theiler window of the neighbour search (self-reference).
        scale: Distance unit of the mixture, ``"rms"`` (the reference set's RMS radius)
            or ``None`` (raw distances).
        pseudocount: Dirichlet pseudocount of the transition probabilities (> 0).
        num_actions: Candidate actions simulated per goal (completion, inference).

    Raises:
        ValueError: one line naming the first invalid setting.
    """

    _parameter_constraints: ClassVar[dict[str, Any]] = {
        "embedding_lags": Interval(Integral, 1, None, closed="left"),
        "n_neighbors": Interval(Integral, 1, None, closed="left"),
        "n_components": [StrOptions(set(CRITERIA)), Interval(Integral, 1, None, closed="left")],
        "max_components": Interval(Integral, 1, None, closed="left"),
        "autocorrelation_time": [
            None,
            StrOptions({"auto"}),
            Interval(Real, 1, None, closed="left"),
        ],
        "n_init": Interval(Integral, 1, None, closed="left"),
        "theiler": Interval(Integral, 0, None, closed="left"),
        "scale": [None, StrOptions({"rms"})],
        "pseudocount": Interval(Real, 0, None, closed="neither"),
        "num_actions": Interval(Integral, 1, None, closed="left"),
    }

    embedding_lags: int = 5
    n_neighbors: int = 10
    n_components: int | str = "aic"
    max_components: int = 8
    autocorrelation_time: str | float | None = None
    n_init: int = 1
    theiler: int = 0
    scale: str | None = "rms"
    pseudocount: float = 0.5
    num_actions: int = 20

    def __post_init__(self) -> None:
        validate_params(self)

    def replace(self, **changes: Any) -> MethodConfig:
        """A copy with ``changes`` applied (validated again)."""
        return dataclasses.replace(self, **changes)

    def to_dict(self) -> dict[str, Any]:
        """The settings as a JSON-able dict (for manifests and cache keys)."""
        return dataclasses.asdict(self)

    @classmethod
    def from_dict(cls, values: Mapping[str, Any]) -> MethodConfig:
        """The inverse of :meth:`to_dict`; unknown keys are refused, naming them."""
        known = {f.name for f in dataclasses.fields(cls)}
        unknown = sorted(set(values) - known)
        if unknown:
            raise ValueError(f"MethodConfig: unknown setting(s) {', '.join(unknown)}")
        return cls(**dict(values))

    def mixture(self, random_state: int | None = 0) -> WeibullGammaMixture:
        """An unfitted :class:`~goalbayes.dimension.WeibullGammaMixture` with these settings."""
        return WeibullGammaMixture(
            n_neighbors=self.n_neighbors,
            n_components=self.n_components,
            max_components=self.max_components,
            n_init=self.n_init,
            theiler=self.theiler,
            scale=self.scale,
            autocorrelation_time=self.autocorrelation_time,
            random_state=random_state,
        )


#: The shared configuration (module docstring).
DEFAULT = MethodConfig()

#: What each task ran before :data:`DEFAULT` existed (module docstring).
TASK_SETTINGS: dict[str, MethodConfig] = {
    "recognition": MethodConfig(embedding_lags=20, n_neighbors=3),
    "completion": MethodConfig(embedding_lags=5, n_neighbors=20, num_actions=20),
    "inference": MethodConfig(embedding_lags=5, n_neighbors=10, num_actions=8),
}
