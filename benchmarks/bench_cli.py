"""Start-up time of the command line: ``goalbayes --help`` and ``goalbayes list``.

Each command runs in a fresh interpreter (``python -m goalbayes.cli``) a few times; the
median wall time is reported beside that of a bare ``python -c pass`` (the interpreter's
own start-up) and of ``import torch`` (what ``--help`` used to pay for). Target: ``--help``
within 1 s. The report also says whether ``--help`` imported torch at all.

``python -m benchmarks cli`` (option ``--repeat N``).
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import time


def _median_seconds(args: list[str], repeat: int) -> float:
    times = []
    for _ in range(repeat):
        start = time.perf_counter()
        subprocess.run([sys.executable, *args], capture_output=True, check=True)
        times.append(time.perf_counter() - start)
    return statistics.median(times)


def main(argv: list[str] | None = None) -> dict:
    parser = argparse.ArgumentParser(prog="python -m benchmarks cli")
    parser.add_argument("--repeat", type=int, default=5)
    args = parser.parse_args(argv or [])
    probe = (
        "import sys; from goalbayes.cli import build_parser; build_parser();"
        "print(int('torch' in sys.modules))"
    )
    heavy = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True)
    result = {
        "python_startup_s": _median_seconds(["-c", "pass"], args.repeat),
        "help_s": _median_seconds(["-m", "goalbayes.cli", "--help"], args.repeat),
        "list_s": _median_seconds(["-m", "goalbayes.cli", "list"], args.repeat),
        "import_torch_s": _median_seconds(["-c", "import torch"], max(1, args.repeat // 2)),
        "help_imports_torch": heavy.stdout.strip() == "1",
        "target_help_s": 1.0,
        "load_average": list(os.getloadavg()),
    }
    result["help_within_target"] = result["help_s"] <= result["target_help_s"]
    for key, value in result.items():
        print(f"{key:>20}: {value:.3f}" if isinstance(value, float) else f"{key:>20}: {value}")
    return result


if __name__ == "__main__":
    main(sys.argv[1:])
