"""Each speed-up of issue 28 beside the code path it replaced, timed in the same process.

Parts (``--parts``; all by default but ``reproduce``):

* ``infer_goal``: ``infer_goal`` on ``goalbayes demo``'s demonstration (the default goal
  model and config), the candidates symbolised in a thread pool
  (:meth:`~goalbayes.dimension.WeibullGammaMixture.predict_many`) against the loop it
  replaced (``goalbayes.dimension.mixture._THREADED_SETS = False``: one candidate after
  another, each tree query threaded by scipy, the path at 08fe58a). The two alternate
  (old, new, old, new, ...; ``--repeats`` pairs) after one untimed warm-up call, so both
  see the same load; the posteriors must be identical (max abs weight difference printed).
* ``tv``: the posterior of both paths on ``--tv-seeds`` held-out demonstrations
  (``Config(seed=s)``: goal-failed below ``--tv-achieved-from``, goal-achieved from it;
  default 17000-17004 and 17005-17009): the total
  variation distance between the two, per seed (issue 28 asks TV <= 0.01).
* ``fig06``: ``--fig06-cells`` replicate cells of Fig. 6 (its default config) one after
  another in this process against the same cells on a two-worker
  :class:`~goalbayes.workflow.executors.ProcessExecutor` (the per-cell results must be
  equal, bit for bit).
* ``reproduce``: ``goalbayes reproduce`` cold (each with its own empty cache and output
  directory, in a child process) with ``--executor serial`` (the old default) and with the
  new default; minutes of CPU each, so only when asked.

Every time is printed beside the other path's and the load average at its start and end;
``--out FILE.json`` keeps them. ``python -m benchmarks.speed_ratios [--parts ...]
[--repeats N] [--tv-seeds A B] [--fig06-cells N] [--out FILE]``.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import os
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import numpy as np

PARTS = ("infer_goal", "tv", "fig06", "reproduce")


def _load() -> list[float]:
    return [round(x, 2) for x in os.getloadavg()]


def _timed(fn: Callable[[], Any]) -> tuple[Any, dict[str, Any]]:
    load0, w0, c0 = _load(), time.perf_counter(), time.process_time()
    out = fn()
    wall, cpu = time.perf_counter() - w0, time.process_time() - c0
    return out, {"wall_s": round(wall, 3), "cpu_s": round(cpu, 3), "load": [load0, _load()]}


@contextlib.contextmanager
def old_symbols(old: bool) -> Iterator[None]:
    """The candidates symbolised one after another (the code path before the thread pool)."""
    from goalbayes.dimension import mixture

    saved = mixture._THREADED_SETS
    mixture._THREADED_SETS = not old
    try:
        yield
    finally:
        mixture._THREADED_SETS = saved


@contextlib.contextmanager
def empty_cache() -> Iterator[Path]:
    with tempfile.TemporaryDirectory(prefix="goalbayes-speed-") as d:
        saved = os.environ.get("GOALBAYES_CACHE_DIR")
        os.environ["GOALBAYES_CACHE_DIR"] = d
        try:
            yield Path(d)
        finally:
            if saved is None:
                os.environ.pop("GOALBAYES_CACHE_DIR", None)
            else:
                os.environ["GOALBAYES_CACHE_DIR"] = saved


def _goal_call(seed: int | None = None, goal: float | None = None) -> Callable[[], Any]:
    from goalbayes.experiments import goal_posterior as job
    from goalbayes.models.goal import infer_goal
    from goalbayes.workflow import child_seed

    cfg = job.Config() if seed is None else job.Config(seed=seed)
    if goal is not None:
        cfg = cfg.replace(demo_goal=goal)
    demo = job.load_demonstration(cfg)
    body = demo.body.replace(mass=cfg.imitator_mass, length=cfg.imitator_length)
    options = {
        "method": cfg.method(),
        "duration": cfg.candidate_duration,
        "transient": cfg.transient,
        "tempering": cfg.tempering,
    }
    cseed = child_seed(cfg.seed, "candidates")
    return lambda: infer_goal(
        demo, body=body, grid={"G": cfg.goals}, seed=cseed, progress=False, **options
    )


def part_infer_goal(repeats: int) -> dict[str, Any]:
    """Old and new path alternating on the default demonstration."""
    call = _goal_call()
    with old_symbols(False):
        _, cold = _timed(call)  # numba kernels, imports, first allocations
    runs: dict[str, list[dict[str, Any]]] = {"old": [], "new": []}
    posts: dict[str, Any] = {}
    for _ in range(repeats):
        for path in ("old", "new"):
            with old_symbols(path == "old"):
                posts[path], t = _timed(call)
            runs[path].append(t)
    diff = float(np.abs(posts["old"].weights - posts["new"].weights).max())
    med = {p: float(np.median([r["wall_s"] for r in runs[p]])) for p in runs}
    return {
        "first_call_new": cold,
        "runs": runs,
        "median_wall_s": med,
        "ratio_new_over_old": round(med["new"] / med["old"], 3),
        "max_abs_weight_difference": diff,
    }


def part_tv(first: int, last: int, achieved_from: int) -> dict[str, Any]:
    """TV between the old and new path's posterior on held-out demonstrations (goal-failed
    below seed ``achieved_from``, goal-achieved from it on)."""
    from goalbayes.experiments import goal_posterior as job

    seeds = list(range(first, last + 1))
    rows = []
    for s in seeds:
        goal = job.Config().demo_goal if s < achieved_from else job.Config().theta_min
        call = _goal_call(s, goal)
        with old_symbols(True):
            old, t_old = _timed(call)
        with old_symbols(False):
            new, t_new = _timed(call)
        tv = 0.5 * float(np.abs(old.weights - new.weights).sum())
        rows.append({
            "seed": s, "goal": float(goal), "tv": tv,
            "p_infeasible_old": old.prob_infeasible(), "p_infeasible_new": new.prob_infeasible(),
            "old": t_old, "new": t_new,
        })  # fmt: skip
        print(f"  seed {s} G={goal:.3f}: TV {tv:.3g}, old {t_old['wall_s']:.2f} s, new "
              f"{t_new['wall_s']:.2f} s, load {t_new['load'][1]}", flush=True)  # fmt: skip
    return {"rows": rows, "max_tv": max(r["tv"] for r in rows)}


def part_fig06(cells: int) -> dict[str, Any]:
    """Fig. 6's replicate cells serial, then on a two-worker process pool."""
    from goalbayes.experiments import fig06_recognition as fig06
    from goalbayes.workflow.executors import ProcessExecutor, SerialExecutor

    config = fig06.Config()
    todo = [(f"r{r:03d}", r) for r in range(cells)]
    out: dict[str, Any] = {}
    results = {}
    for name, make in (("serial", SerialExecutor), ("processes", lambda: ProcessExecutor(2))):
        with make() as ex:
            res, t = _timed(lambda ex=ex: dict(ex.map_cells(fig06.replicate_cell, config, todo)))
        results[name], out[name] = res, t
        print(f"  fig06 {cells} cells {name}: {t['wall_s']:.1f} s, load {t['load']}", flush=True)
    same = all(
        np.array_equal(results["serial"][k][a], results["processes"][k][a])
        for k in results["serial"]
        for a in results["serial"][k]
    )
    out["ratio_processes_over_serial"] = round(
        out["processes"]["wall_s"] / out["serial"]["wall_s"], 3
    )
    out["identical"] = bool(same)
    return out


def part_reproduce() -> dict[str, Any]:
    """``goalbayes reproduce`` cold, serial (the old default) and with the new default."""
    out: dict[str, Any] = {}
    exe = Path(sys.executable).with_name("goalbayes")
    for name, extra in (("serial", ["--executor", "serial"]), ("default", [])):
        with tempfile.TemporaryDirectory(prefix="goalbayes-repro-") as d:
            env = {**os.environ, "GOALBAYES_CACHE_DIR": str(Path(d) / "cache")}
            cmd = [str(exe), "reproduce", "--out", str(Path(d) / "out"), "--no-progress", *extra]
            _, t = _timed(lambda cmd=cmd, env=env: subprocess.run(cmd, env=env, check=True))
            walls = {}
            for m in sorted((Path(d) / "out").glob("*/manifest.json")):
                walls[m.parent.name] = json.loads(m.read_text())["wall_time_s"]
        t["experiments_wall_s"] = walls
        out[name] = t
        print(f"  reproduce {name}: {t['wall_s']:.1f} s, load {t['load']}", flush=True)
    out["ratio_default_over_serial"] = round(out["default"]["wall_s"] / out["serial"]["wall_s"], 3)
    return out


def main(argv: list[str] | None = None) -> dict[str, Any]:
    parser = argparse.ArgumentParser(prog="python -m benchmarks.speed_ratios")
    parser.add_argument("--parts", nargs="+", choices=PARTS, default=list(PARTS[:3]))
    parser.add_argument("--repeats", type=int, default=3, help="old/new pairs of infer_goal")
    parser.add_argument("--tv-seeds", type=int, nargs=2, default=(17000, 17009))
    parser.add_argument(
        "--tv-achieved-from", type=int, default=17005, help="first goal-achieved seed"
    )
    parser.add_argument("--fig06-cells", type=int, default=4)
    parser.add_argument("--out", default="runs/bench/speed_ratios.json")
    args = parser.parse_args(argv)
    result: dict[str, Any] = {"cores": len(os.sched_getaffinity(0)), "started_load": _load()}
    with empty_cache():
        if "infer_goal" in args.parts:
            r = result["infer_goal"] = part_infer_goal(args.repeats)
            med = r["median_wall_s"]
            print(f"infer_goal warm: old {med['old']:.2f} s, new {med['new']:.2f} s, ratio "
                  f"{r['ratio_new_over_old']:.2f}; max |weight diff| "
                  f"{r['max_abs_weight_difference']:.3g}", flush=True)  # fmt: skip
        if "tv" in args.parts:
            r = result["tv"] = part_tv(*args.tv_seeds, args.tv_achieved_from)
            print(f"TV old vs new, seeds {args.tv_seeds[0]}-{args.tv_seeds[1]}: max "
                  f"{r['max_tv']:.3g}", flush=True)  # fmt: skip
        if "fig06" in args.parts:
            r = result["fig06"] = part_fig06(args.fig06_cells)
            print(f"fig06 cells: ratio processes/serial {r['ratio_processes_over_serial']:.2f}, "
                  f"identical {r['identical']}", flush=True)  # fmt: skip
    if "reproduce" in args.parts:
        r = result["reproduce"] = part_reproduce()
        print(f"reproduce cold: ratio default/serial {r['ratio_default_over_serial']:.2f}")
    result["ended_load"] = _load()
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(result, indent=1))
    print(f"written {out}")
    return result


if __name__ == "__main__":
    main()
