"""Wall time per named stage of an experiment."""

from __future__ import annotations

import time
from collections.abc import Iterator
from contextlib import contextmanager

__all__ = ["Timer"]


class Timer:
    """Accumulates wall time per named stage: ``with timer("fit"): ...``.

    Attributes:
        seconds: Stage name -> accumulated seconds.
    """

    def __init__(self) -> None:
        self.seconds: dict[str, float] = {}

    @contextmanager
    def __call__(self, name: str) -> Iterator[None]:
        start = time.perf_counter()
        try:
            yield
        finally:
            self.add(name, time.perf_counter() - start)

    def add(self, name: str, seconds: float) -> None:
        """Add ``seconds`` measured elsewhere (a worker, say) to stage ``name``."""
        self.seconds[name] = self.seconds.get(name, 0.0) + float(seconds)

    def rounded(self, digits: int = 3) -> dict[str, float]:
        """The stage times rounded to ``digits`` decimals."""
        return {k: round(v, digits) for k, v in self.seconds.items()}
