"""Deprecated: moved to :mod:`goalbayes.studies.recognition`."""

from __future__ import annotations

import warnings

from goalbayes.studies.recognition import *  # noqa: F403
from goalbayes.studies.recognition import __all__  # noqa: F401

warnings.warn(
    "goalbayes.recognition_study is deprecated; import goalbayes.studies.recognition instead",
    DeprecationWarning,
    stacklevel=2,
)
