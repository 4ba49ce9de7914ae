"""Run every benchmark (``make bench``) or the ones named: ``python -m benchmarks pendulum``;
options after one name go to it (``python -m benchmarks cli --repeat=3``: flags only, values
as ``--repeat=3`` or attached).

Timings on a shared 2-core machine are noisy, so each benchmark reports ratios against a
baseline timed in the same process; results go to ``runs/bench/<name>.json``.
"""

from __future__ import annotations

import importlib
import pkgutil
import sys
from pathlib import Path

from goalbayes.workflow import atomic_write_json


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    here = Path(__file__).parent
    names = sorted(
        m.name[6:] for m in pkgutil.iter_modules([str(here)]) if m.name.startswith("bench_")
    )
    chosen = [a for a in argv if not a.startswith("-")] or names
    options = [a for a in argv if a.startswith("-")]  # passed to the benchmark(s)
    if options and len(chosen) != 1:
        print("error: options need exactly one benchmark name", file=sys.stderr)
        return 2
    unknown = sorted(set(chosen) - set(names))
    if unknown:
        print(
            f"error: unknown benchmark(s) {', '.join(unknown)}; known: {', '.join(names)}",
            file=sys.stderr,
        )
        return 2
    for name in chosen:
        print(f"== {name}")
        result = importlib.import_module(f"benchmarks.bench_{name}").main(options)
        atomic_write_json(Path("runs") / "bench" / f"{name}.json", result)
    return 0


if __name__ == "__main__":
    sys.exit(main())
