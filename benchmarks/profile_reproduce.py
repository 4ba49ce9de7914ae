"""Where the time of ``goalbayes reproduce`` and of ``infer_goal`` goes, by stage.

Each experiment of :data:`goalbayes.experiments.REPRODUCE` (the paper figures,
``model_comparison``, ``arm_recognition``, ``arm_completion``: what ``goalbayes reproduce``
runs, in its order, on the serial executor) runs once under :mod:`cProfile` into a temporary
run directory with an empty cache (``GOALBAYES_CACHE_DIR`` pointed at a fresh temporary
directory, one per experiment unless ``--shared-cache``, which shares one like a cold
``reproduce``). Then ``infer_goal`` on the default demonstration of ``goalbayes demo``
(:mod:`goalbayes.experiments.goal_posterior`) is profiled four times in one process:

* ``cold``: the first call (the table built from scratch), after the demonstration was
  simulated (which loads the numba kernels) and the modules imported (both timed apart);
* ``warm``: the same call again, in the same process;
* ``table``: the job's own ``config.likelihood_table`` (what ``demo`` builds once);
* ``with_table``: ``infer_goal(demo, table=table)``, the reuse every loop should use.

For each it prints wall and CPU seconds, the self time of each stage (every function's own
time, a function outside the stages' modules -- numpy, torch, builtins -- counted with the
stage of its callers in proportion to the time they spent in it) and, per stage, the top-N
functions by cumulative time. Stages (:data:`STAGES`, from the function's module path):
simulation, embedding/neighbours, mixture EM, symbolisation/transitions, inference,
plotting, I/O, plus ``numba JIT`` (compiling or loading the kernels), ``import`` and
``other`` (orchestration, time no stage claims).

Absolute times are the profiled ones (cProfile adds overhead to every Python call) on
whatever load the machine had (recorded as ``loadavg``): compare a stage's share, or runs
on the same machine, to see a regression; and runs of the same selection: an experiment
profiled alone pays the imports, numba's compilation and matplotlib's first figure that a
whole run pays once, in its first experiment. Not part of ``make bench`` (it runs the whole
reproduction).

``python -m benchmarks.profile_reproduce [--smoke] [--only NAME ...] [--top N]
[--out FILE.json] [--shared-cache] [--pstats DIR] [--timer wall|cpu] [--baseline
FILE.json]``; ``--baseline`` prints each time over an earlier run's; ``--only
infer_goal`` profiles only ``infer_goal``; ``--timer cpu`` counts the stages in CPU seconds
(steadier on a loaded machine). JSON (default ``runs/bench/profile_reproduce.json``):
``experiments`` and ``infer_goal``, each entry ``{wall_s, cpu_s, loadavg, timer, stages:
{stage: self_s}, top: {stage: [...]}}``. The first runs (smoke, the reproduce configs,
``infer_goal`` at the default config; on the shared 2-core machine at load 1-9, recorded in
each) are kept in ``benchmarks/profiles/`` as baselines.
"""

from __future__ import annotations

import argparse
import contextlib
import cProfile
import os
import platform
import pstats
import sys
import sysconfig
import tempfile
import time
from collections.abc import Callable, Iterator, Mapping
from pathlib import Path
from typing import Any

#: The stages, in print order; ``import`` and ``other`` take what no module rule claims.
STAGES: tuple[str, ...] = (
    "simulation",
    "embedding/neighbours",
    "mixture EM",
    "symbolisation/transitions",
    "inference",
    "plotting",
    "I/O",
    "numba JIT",
    "import",
    "other",
)

#: Module prefix -> stage; the longest matching prefix wins. A module matching none (numpy,
#: torch, scipy.linalg, builtins, the orchestration of the experiments, studies, run
#: directory and executors) inherits the stage of its callers. numba's compiler (or its
#: cache loader) is called from C, so it has no caller to inherit from: its own stage.
STAGE_OF_MODULE: dict[str, str] = {
    "goalbayes.sim": "simulation",
    "goalbayes.sim.io": "I/O",
    "goalbayes.features": "embedding/neighbours",
    "goalbayes.dimension.neighbors": "embedding/neighbours",
    "scipy.spatial": "embedding/neighbours",
    "sklearn.neighbors": "embedding/neighbours",
    "goalbayes.dimension": "mixture EM",
    "sklearn.mixture": "mixture EM",
    "goalbayes.symbols": "symbolisation/transitions",
    "goalbayes.models.goal_table": "symbolisation/transitions",
    "goalbayes.models.body_table": "symbolisation/transitions",
    "goalbayes.models.transition_rows": "symbolisation/transitions",
    "goalbayes.models.interpolation": "symbolisation/transitions",
    "goalbayes.inference": "inference",
    "goalbayes.irl": "inference",
    "goalbayes.recognition": "inference",
    "goalbayes.diagnostics": "inference",
    "goalbayes.models": "inference",
    "pyro": "inference",
    "arviz": "inference",
    "matplotlib": "plotting",
    "PIL": "plotting",
    "goalbayes.workflow.cache": "I/O",
    "goalbayes.workflow.codec": "I/O",
    "goalbayes.workflow.files": "I/O",
    "goalbayes._files": "I/O",
    "json": "I/O",
    "xarray.backends": "I/O",
    "netCDF4": "I/O",
    "h5netcdf": "I/O",
    "h5py": "I/O",
    "scipy.io": "I/O",
    "numpy.lib._npyio_impl": "I/O",
    "numpy.lib.npyio": "I/O",
    "zipfile": "I/O",
    "shutil": "I/O",
    "numba": "numba JIT",
    "llvmlite": "numba JIT",
    "importlib": "import",
}

_ROOT = Path(__file__).resolve().parents[1]
#: Project folders installed under another package name.
_INSTALLED_AS = {"experiments": "goalbayes.experiments", "models": "goalbayes.models"}

Key = tuple[str, int, str]  # pstats' (filename, line, function)


def module_of(filename: str, function: str = "") -> str:
    """The dotted module of a pstats filename (``"builtins"`` for C functions).

    Args:
        filename: pstats' filename: a path, ``"~"`` for a builtin, ``"<frozen ...>"``.
        function: pstats' function name (tells a builtin's module, e.g. ``_io``).
    """
    if filename == "~":
        if "_io." in function or "of '_io" in function:
            return "io"
        return "builtins"
    if filename.startswith("<frozen "):
        return filename[len("<frozen ") : -1]
    if filename.startswith("<"):
        return "builtins"
    path = Path(filename)
    parts: tuple[str, ...] | None = None
    if "site-packages" in path.parts:
        i = len(path.parts) - 1 - path.parts[::-1].index("site-packages")
        parts = path.parts[i + 1 :]
    else:
        for root in (_ROOT, Path(sysconfig.get_paths()["stdlib"])):
            try:
                parts = path.resolve().relative_to(root).parts
            except (ValueError, OSError):
                continue
            if root == _ROOT and parts and parts[0] in _INSTALLED_AS:
                parts = (*_INSTALLED_AS[parts[0]].split("."), *parts[1:])
            break
    if not parts:
        return path.stem
    parts = (*parts[:-1], Path(parts[-1]).stem)
    if parts[-1] == "__init__":
        parts = parts[:-1]
    return ".".join(parts)


def stage_of(module: str) -> str | None:
    """The stage of a module by its longest prefix in :data:`STAGE_OF_MODULE`; ``None``:
    it inherits its callers' (also for ``"io"``, a builtin's file method: ``I/O``)."""
    if module == "io":
        return "I/O"
    best, best_len = None, -1
    for prefix, stage in STAGE_OF_MODULE.items():
        if (module == prefix or module.startswith(prefix + ".")) and len(prefix) > best_len:
            best, best_len = stage, len(prefix)
    return best


def attribute(stats: Mapping[Key, tuple]) -> dict[Key, dict[str, float]]:
    """Each function's stage shares: ``{stage: 1.0}`` for one a module rule claims, else its
    callers' shares weighted by the cumulative time each spent in it (``other`` at the top
    or through a cycle).

    Args:
        stats: pstats' ``Stats.stats``: ``key -> (cc, nc, tt, ct, callers)`` with
            ``callers: key -> (cc, nc, tt, ct)``.

    Returns:
        ``key -> {stage: fraction}``, fractions summing to 1.
    """
    done: dict[Key, dict[str, float]] = {}
    busy: set[Key] = set()

    def shares(key: Key) -> dict[str, float]:
        if key in done:
            return done[key]
        module = module_of(key[0], key[2])
        own = None if module == "io" else stage_of(module)
        if own is not None:
            done[key] = {own: 1.0}
            return done[key]
        callers = stats[key][4] if key in stats else {}
        weights = {c: float(v[3]) for c, v in callers.items() if c in stats and c not in busy}
        total = sum(weights.values())
        if total <= 0.0:
            result = {"other": 1.0}
        else:
            busy.add(key)
            result: dict[str, float] = {}
            for caller, w in weights.items():
                for stage, f in shares(caller).items():
                    result[stage] = result.get(stage, 0.0) + f * w / total
            busy.discard(key)
        if module == "io":  # a file method: I/O, except reading the modules imported
            io = sum(f for stage, f in result.items() if stage != "import")
            result = {k: v for k, v in (("I/O", io), ("import", 1.0 - io)) if v > 0.0}
        done[key] = result  # through a cycle, approximate: the cycle's edge is left out
        return result

    limit = sys.getrecursionlimit()
    sys.setrecursionlimit(max(limit, 20000))
    try:
        return {key: shares(key) for key in stats}
    finally:
        sys.setrecursionlimit(limit)


def group_by_stage(stats: Mapping[Key, tuple], top: int = 8) -> dict[str, Any]:
    """Self time per stage and the top functions of each stage by cumulative time.

    Args:
        stats: pstats' ``Stats.stats`` (see :func:`attribute`).
        top: Functions listed per stage (a function is listed under its largest share).

    Returns:
        ``{"stages": {stage: self seconds}, "top": {stage: [{function, module, cumtime_s,
        tottime_s, ncalls}, ...]}}``, stages in :data:`STAGES` order, empty ones left out.
    """
    shares = attribute(stats)
    self_time = dict.fromkeys(STAGES, 0.0)
    listed: dict[str, list[dict[str, Any]]] = {s: [] for s in STAGES}
    for key, (_cc, nc, tt, ct, _callers) in stats.items():
        for stage, f in shares[key].items():
            self_time[stage] += f * float(tt)
        main = max(shares[key].items(), key=lambda kv: kv[1])[0]
        listed[main].append(
            {
                "function": f"{key[2]} ({Path(key[0]).name}:{key[1]})",
                "module": module_of(key[0], key[2]),
                "cumtime_s": float(ct),
                "tottime_s": float(tt),
                "ncalls": int(nc),
            }
        )
    for rows in listed.values():
        rows.sort(key=lambda r: -r["cumtime_s"])
    return {
        "stages": {s: round(t, 4) for s, t in self_time.items() if t > 0.0},
        "top": {s: rows[:top] for s, rows in listed.items() if rows},
    }


#: cProfile's clock: ``wall`` (its default; under load it counts the waits for a core too)
#: or ``cpu`` (the process's CPU time, all threads: the numba and K-NN worker threads' time
#: lands on the function waiting for them; dearer per call, steadier under load).
TIMERS: dict[str, Callable[[], float]] = {"wall": time.perf_counter, "cpu": time.process_time}


def profile(
    fn: Callable[[], Any], top: int, dump: Path | None = None, timer: str = "wall"
) -> tuple[Any, dict[str, Any]]:
    """Run ``fn()`` under cProfile: its value and ``{wall_s, cpu_s, loadavg, ...}``; the raw
    profile is written to ``dump`` (``.prof``, for ``pstats`` or snakeviz) if given; the
    stage seconds are of the ``timer`` clock (:data:`TIMERS`)."""
    profiler = cProfile.Profile(TIMERS[timer])
    load0 = os.getloadavg()[0]
    wall, cpu = time.perf_counter(), time.process_time()
    profiler.enable()
    try:
        value = fn()
    finally:
        profiler.disable()
    wall, cpu = time.perf_counter() - wall, time.process_time() - cpu
    if dump is not None:
        dump.parent.mkdir(parents=True, exist_ok=True)
        profiler.dump_stats(str(dump))
    stats = pstats.Stats(profiler).stats
    mine = {k for k in stats if k[0] == __file__ or "disable" in k[2] and "Profiler" in k[2]}
    for k in mine:
        stats.pop(k, None)
    entry = {
        "wall_s": round(wall, 3),
        "cpu_s": round(cpu, 3),
        "loadavg": [round(load0, 2), round(os.getloadavg()[0], 2)],
        "timer": timer,
        **group_by_stage(stats, top),
    }
    return value, entry


@contextlib.contextmanager
def fresh_cache(shared: Path | None = None) -> Iterator[Path]:
    """``GOALBAYES_CACHE_DIR`` pointed at a new empty directory (or ``shared``)."""
    old = os.environ.get("GOALBAYES_CACHE_DIR")
    with tempfile.TemporaryDirectory(prefix="goalbayes-cache-") as tmp:
        root = shared if shared is not None else Path(tmp)
        os.environ["GOALBAYES_CACHE_DIR"] = str(root)
        try:
            yield root
        finally:
            if old is None:
                os.environ.pop("GOALBAYES_CACHE_DIR", None)
            else:
                os.environ["GOALBAYES_CACHE_DIR"] = old


def profile_experiment(
    name: str,
    smoke: bool,
    top: int,
    shared: Path | None = None,
    dump: Path | None = None,
    timer: str = "wall",
) -> dict[str, Any]:
    """One experiment as ``goalbayes reproduce`` runs it (serial executor, no progress bar),
    into a temporary run directory with an empty cache."""
    from goalbayes.experiments import load
    from goalbayes.workflow.cache import Cache
    from goalbayes.workflow.executors import make_executor
    from goalbayes.workflow.runner import execute

    module = load(name)
    cfg = module.Config().smoke() if smoke else module.Config()
    with (
        fresh_cache(shared) as cache_dir,
        tempfile.TemporaryDirectory(prefix=f"profile-{name}-") as out,
        make_executor("serial") as executor,
    ):
        _, entry = profile(
            lambda: execute(
                module.NAME,
                module.main,
                cfg,
                Path(out) / name,
                executor=executor,
                cache=Cache(cache_dir),
                progress=False,
            ),
            top,
            None if dump is None else dump / f"{name}.prof",
            timer,
        )
    return entry


def profile_infer_goal(
    smoke: bool, top: int, dump: Path | None = None, timer: str = "wall"
) -> dict[str, Any]:
    """``infer_goal`` on ``goalbayes demo``'s demonstration: cold, warm, the job's table,
    and a call reusing it (see the module docstring)."""
    result: dict[str, Any] = {}
    with fresh_cache():
        t0 = time.perf_counter()
        from goalbayes.experiments import goal_posterior as job
        from goalbayes.models.goal import infer_goal
        from goalbayes.workflow import child_seed

        result["import_s"] = round(time.perf_counter() - t0, 3)
        cfg = job.Config().smoke() if smoke else job.Config()
        t0 = time.perf_counter()
        demo = job.load_demonstration(cfg)  # the numba kernels load (or compile) here
        result["demonstration_s"] = round(time.perf_counter() - t0, 3)
        seed = child_seed(cfg.seed, "candidates")
        body = demo.body.replace(mass=cfg.imitator_mass, length=cfg.imitator_length)
        options = {
            "method": cfg.method(),
            "duration": cfg.candidate_duration,
            "transient": cfg.transient,
            "tempering": cfg.tempering,
        }

        def full() -> Any:
            return infer_goal(demo, body=body, grid={"G": cfg.goals}, seed=seed, **options)

        for phase in ("cold", "warm"):
            print(f"== infer_goal {phase}", file=sys.stderr, flush=True)
            _, result[phase] = profile(full, top, _file(dump, phase), timer)
        print("== infer_goal table", file=sys.stderr, flush=True)
        table, result["table"] = profile(
            lambda: cfg.likelihood_table(demo, seed, body=body), top, _file(dump, "table"), timer
        )
        print("== infer_goal with_table", file=sys.stderr, flush=True)
        _, result["with_table"] = profile(
            lambda: infer_goal(demo, table=table, seed=cfg.seed),
            top,
            _file(dump, "with_table"),
            timer,
        )
    return result


def _file(dump: Path | None, phase: str) -> Path | None:
    return None if dump is None else dump / f"infer_goal_{phase}.prof"


def format_entry(title: str, entry: Mapping[str, Any], top: int) -> str:
    """The printed block of one profile: wall, CPU, stage shares, top functions."""
    wall = entry["wall_s"]
    lines = [
        f"{title}: wall {wall:.2f} s, CPU {entry['cpu_s']:.2f} s "
        f"(load {entry['loadavg'][0]:.1f} -> {entry['loadavg'][1]:.1f}; "
        f"stages in {entry.get('timer', 'wall')} seconds)"
    ]
    total = sum(entry["stages"].values()) or 1.0
    for stage, secs in entry["stages"].items():
        lines.append(f"  {stage:<26} {secs:8.2f} s  {100 * secs / total:5.1f} %")
        for row in entry["top"].get(stage, [])[:top]:
            lines.append(
                f"      {row['cumtime_s']:8.2f} cum {row['tottime_s']:8.2f} self "
                f"{row['ncalls']:>8}x  {row['module']}: {row['function']}"
            )
    return "\n".join(lines)


def entries(result: Mapping[str, Any]) -> dict[str, Mapping[str, Any]]:
    """``title -> entry`` of a result: the experiments, then ``infer_goal <phase>``."""
    out = dict(result.get("experiments", {}))
    for phase, entry in result.get("infer_goal", {}).items():
        if isinstance(entry, Mapping):
            out[f"infer_goal {phase}"] = entry
    return out


def compare(result: Mapping[str, Any], baseline: Mapping[str, Any]) -> list[str]:
    """One line per profile in both: this run's wall, CPU and stage seconds over the
    baseline's (``x1.50`` is 50 % slower; stages under 0.05 s in both are left out)."""
    old = entries(baseline)
    lines = []
    for title, new in entries(result).items():
        if title not in old:
            continue
        base = old[title]
        parts = [
            f"wall x{new['wall_s'] / max(base['wall_s'], 1e-9):.2f}",
            f"CPU x{new['cpu_s'] / max(base['cpu_s'], 1e-9):.2f}",
        ]
        for stage in STAGES:
            a, b = new["stages"].get(stage, 0.0), base["stages"].get(stage, 0.0)
            if max(a, b) >= 0.05:
                parts.append(f"{stage} {a:.2f}/{b:.2f} s")
        lines.append(f"{title}: " + ", ".join(parts))
    return lines


def main(argv: list[str] | None = None) -> dict[str, Any]:
    """Profile, print, write the JSON; returns the result."""
    from goalbayes.experiments import REPRODUCE
    from goalbayes.workflow import atomic_write_json

    known = (*REPRODUCE, "infer_goal")
    parser = argparse.ArgumentParser(prog="python -m benchmarks.profile_reproduce")
    parser.add_argument("--smoke", action="store_true", help="smoke configs (seconds each)")
    parser.add_argument("--only", nargs="+", metavar="NAME", choices=known, help="subset")
    parser.add_argument("--top", type=int, default=6, help="functions listed per stage")
    parser.add_argument("--out", default="runs/bench/profile_reproduce.json", help="JSON file")
    parser.add_argument(
        "--shared-cache", action="store_true", help="one cache for all (like `reproduce`)"
    )
    parser.add_argument(
        "--pstats", metavar="DIR", help="also write each raw profile to DIR/NAME.prof"
    )
    parser.add_argument(
        "--timer", choices=sorted(TIMERS), default="wall", help="cProfile's clock (wall)"
    )
    parser.add_argument(
        "--baseline", metavar="FILE.json", help="an earlier run's JSON: print the ratios to it"
    )
    args = parser.parse_args(argv)
    baseline = None
    if args.baseline:
        import json

        try:
            baseline = json.loads(Path(args.baseline).read_text(encoding="utf-8"))
        except (OSError, ValueError) as exc:
            parser.error(f"cannot read --baseline {args.baseline}: {exc}")
    dump = Path(args.pstats) if args.pstats else None
    if args.top < 1:
        parser.error(f"--top must be >= 1, got {args.top}")
    names = [n for n in known if args.only is None or n in args.only]
    result: dict[str, Any] = {
        "smoke": args.smoke,
        "machine": {
            "cpus": os.cpu_count(),
            "python": platform.python_version(),
            "loadavg_start": list(os.getloadavg()),
            "started_utc": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
        },
        "experiments": {},
    }
    with contextlib.ExitStack() as stack:
        shared = None
        if args.shared_cache:
            shared = Path(stack.enter_context(tempfile.TemporaryDirectory(prefix="cache-")))
        for name in names:
            if name == "infer_goal":
                continue
            print(f"== {name}", file=sys.stderr, flush=True)
            entry = profile_experiment(name, args.smoke, args.top, shared, dump, args.timer)
            result["experiments"][name] = entry
            print(format_entry(name, entry, args.top), flush=True)
            atomic_write_json(Path(args.out), result)  # a long run stopped keeps what is done
    if "infer_goal" in names:
        result["infer_goal"] = ig = profile_infer_goal(args.smoke, args.top, dump, args.timer)
        print(
            f"infer_goal: import {ig['import_s']:.2f} s, demonstration (numba load) "
            f"{ig['demonstration_s']:.2f} s"
        )
        for phase in ("cold", "warm", "table", "with_table"):
            print(format_entry(f"infer_goal {phase}", ig[phase], args.top), flush=True)
    if baseline is not None:
        print(f"against {args.baseline} (load then {baseline['machine']['loadavg_start'][0]:.1f}):")
        print("\n".join(compare(result, baseline)))
    atomic_write_json(Path(args.out), result)
    print(f"profile: {args.out}")
    return result


if __name__ == "__main__":
    main()
