"""Fig. 10 end to end: 3 conditions x 19 goals x 20 actions = 1140 symbolised candidates.

Reports the wall time of the whole experiment, cold (no cache; target of issue 14: at most
30 s on the 2-core machine) and where it goes (simulation, mixture fit, symbolisation and
scoring; the K-NN search inside symbolisation dominates).
"""

from __future__ import annotations

import tempfile
import time

from goalbayes.experiments import fig10_completion
from goalbayes.workflow import RunDir


def main(argv: list[str] | None = None) -> dict:
    cfg = fig10_completion.Config()
    with tempfile.TemporaryDirectory() as tmp:
        t = time.perf_counter()
        summary = fig10_completion.main(cfg, RunDir(tmp))
        wall = time.perf_counter() - t
    result = {
        "num_candidates": summary["num_candidates"],
        "wall_s": wall,
        "target_s": 30.0,
        "wall_over_target": wall / 30.0,
        "stages_s": summary["timing_s"],
        "t": {k: v["t"] for k, v in summary["conditions"].items()},
    }
    for k, v in result.items():
        print(f"{k:>18}: {v:.4g}" if isinstance(v, float) else f"{k:>18}: {v}")
    return result


if __name__ == "__main__":
    main()
