"""One frozen configuration of the DoF-dynamics method (docs/science.md §4.1-4.3).

Recognition, completion and inference all run the same pipeline: delay-embed the positions
(``embedding_lags``), fit a Weibull-gamma mixture to the K-NN distances (``n_neighbors``,
the component-selection rule, ``max_components``, restarts), symbolise, count transitions
and smooth them (``pseudocount``), and, for completion and inference, simulate
``num_actions`` candidate actions per goal. :class:`MethodConfig` holds these settings in
one validated, frozen object that a task passes on and records in its manifest
(:meth:`MethodConfig.to_dict`; an experiment config declares it with ``method()``).

**What is shared.** :data:`DEFAULT` is the one configuration every task runs unless it is
listed in :data:`EXCEPTIONS`: embedding lags 5, K = 20, AIC over M <= 8 (no
effective-sample-size correction), one start per M, Theiler window 0, distances in the
reference set's RMS unit, pseudocount 0.5 (the Jeffreys prior), 20 candidate actions per
goal. It is the completion setting, the one validated on held-out seeds: chosen on
demonstration seeds 1-3 of Fig. 10 (development range), then frozen and run on the
held-out seeds 10000-10019, where every imitator body got the correct sign on 20 of 20
seeds (median t 58.2 / 37.2 / 42.8 for the same pendulum, mass 4 and length 2;
notes/completion_report.md). The goal model (inference) now runs it too: its former
K = 10 was chosen on seeds 100-109 for a tempered model that no longer exists. Its former 8
candidates per goal were compared with 20 on tuning seeds 1000-1009 (K 20): no
difference in the stability of the posterior between two candidate seeds (median total
variation 0.032 vs 0.051, max 0.366 vs 0.171, Wilcoxon p = 0.84 over 20 pairs) or in the
targets (the same 2 of 40 demonstrations failed), at twice the time (4 s vs 8 s), so it
takes the shared 20 rather than an exception. Its held-out targets at this configuration
are in notes/inference_report.md (seeds 11000-11019). The spread of the AIC alphabet at
this setting is in notes/dimension_report.md ("Shared configuration" section, seeds
11000-11019).

**Exceptions** (:data:`EXCEPTIONS`, each with its reason and the seeds of its evidence):

* ``recognition`` (Fig. 6): K 3, 20 lags (the paper's lags). The shared setting fails the
  recognition bar: balanced accuracy of the pointwise dimension 57.3 +- 2.1 % on the
  held-out seeds 11000-11019 (59.5 % on development seeds 0-4) against 94.9 +- 2.1 % at
  K 3 / lags 20 (energy 93.9 %); either override alone stays near 75 %
  (:data:`goalbayes.studies.recognition.METHOD`, notes/recognition_report.md).
* ``completion_ablations``: 6 candidates per goal instead of 20, for cost only (a tuning
  study of many variants, each a whole Fig. 10 grid); the symbol settings are the shared
  ones.
* ``fig12_single_shot``: 10 lags (embedding dimension 20, the paper's setting of Fig. 12):
  a one-swing demonstration is too short to be compared with the paper at another
  embedding; no held-out study chose it.

:data:`TASK_SETTINGS` keeps what each task ran before the shared configuration existed
(recognition K 3 / lags 20; completion K 20 / lags 5, 20 actions; inference K 10 / lags 5,
8 candidates), so that an old run's numbers can be traced to their settings.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from numbers import Integral, Real
from typing import TYPE_CHECKING, Any, ClassVar

from goalbayes._validation import Interval, StrOptions, validate_params

if TYPE_CHECKING:
    from goalbayes.dimension import WeibullGammaMixture

#: Model-selection criteria of ``n_components`` (those of :mod:`goalbayes.dimension.selection`,
#: which a test holds equal); here so that a config imports no numerical library.
CRITERIA = ("aic", "bic")

__all__ = ["DEFAULT", "EXCEPTIONS", "TASK_SETTINGS", "MethodConfig", "MethodException"]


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
    n_neighbors: int = 20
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
        from goalbayes.dimension import WeibullGammaMixture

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


@dataclasses.dataclass(frozen=True)
class MethodException:
    """A task that runs another configuration than :data:`DEFAULT`, and why.

    Attributes:
        method: The configuration the task runs.
        reason: Why, with the evidence and the seeds it was measured on.
    """

    method: MethodConfig
    reason: str

    def differences(self) -> dict[str, tuple[Any, Any]]:
        """``field -> (shared value, this task's value)`` for every field that differs."""
        ours, shared = self.method.to_dict(), DEFAULT.to_dict()
        return {k: (shared[k], v) for k, v in ours.items() if shared[k] != v}


#: The shared configuration (module docstring): the completion setting validated on the
#: held-out seeds 10000-10019 (notes/completion_report.md).
DEFAULT = MethodConfig(
    embedding_lags=5,
    n_neighbors=20,
    n_components="aic",
    max_components=8,
    autocorrelation_time=None,
    n_init=1,
    theiler=0,
    scale="rms",
    pseudocount=0.5,
    num_actions=20,
)

#: Tasks that keep another configuration, with their reasons (module docstring).
EXCEPTIONS: dict[str, MethodException] = {
    "recognition": MethodException(
        DEFAULT.replace(embedding_lags=20, n_neighbors=3),
        "Fig. 6 keeps the paper's 20 lags and K 3: at the shared setting the pointwise "
        "dimension's balanced accuracy is 57.3 +- 2.1 % on held-out seeds 11000-11019, at "
        "K 3 / lags 20 94.9 +- 2.1 % (energy 93.9 %); either override alone stays near 75 % "
        "(goalbayes.studies.recognition.METHOD, notes/recognition_report.md).",
    ),
    "completion_ablations": MethodException(
        DEFAULT.replace(num_actions=6),
        "cost only: a tuning study of many variants, each a whole Fig. 10 grid; its "
        "comparisons are between variants at the same 6 actions per goal.",
    ),
    "fig12_single_shot": MethodException(
        DEFAULT.replace(embedding_lags=10),
        "the paper's Fig. 12 setting (embedding dimension 20 for one-swing demonstrations); "
        "kept to compare with the paper, not chosen by a held-out study.",
    ),
}

#: What each task ran before :data:`DEFAULT` existed (module docstring; a record only).
TASK_SETTINGS: dict[str, MethodConfig] = {
    "recognition": MethodConfig(embedding_lags=20, n_neighbors=3),
    "completion": MethodConfig(embedding_lags=5, n_neighbors=20, num_actions=20),
    "inference": MethodConfig(embedding_lags=5, n_neighbors=10, num_actions=8),
}
