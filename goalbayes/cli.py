"""The ``goalbayes`` command line.

Commands (``goalbayes COMMAND --help`` for each):

- ``demo``: the built-in default job (:data:`DEMO_EXPERIMENT`) into a run directory.
- ``infer PATH``: the goal posterior of an observed angle series (CSV or NPZ); with
  ``--online`` the posterior after every swing as the series arrives (``-``: stdin).
- ``list``: the experiments, one line each.
- ``run EXPERIMENT``: one experiment; its grid cells run serially, on a local process pool
  or on a Dask cluster; a killed run started again with the same command resumes.
- ``config EXPERIMENT``: print an experiment's config as TOML, each key with its comment.
- ``reproduce``: every paper figure, then ``report.md`` (our numbers beside the paper's).
- ``compare RUN_DIR...``: the model comparison table of saved runs' InferenceData.

Bad input (unknown experiment, missing or malformed config or data file, unwritable
output, bad options) ends with a one-line ``error: ...`` on stderr and exit code 2, never
a traceback; Ctrl-C ends with exit code 130 and the same command resumes.

Only the standard library and the light workflow modules are imported up front; the
numerical stack (torch, Pyro, arviz) loads when a command needs it, so ``--help`` and
``list`` are quick.
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path
from typing import Any, NoReturn

from goalbayes._files import regular_file
from goalbayes._validation import check_int, check_real
from goalbayes.names import ENGINES
from goalbayes.workflow.config import MAX_SEED, ConfigError, load_config, toml_from_config
from goalbayes.workflow.files import FIGURE_FORMATS
from goalbayes.workflow.runner import HEADLINE_ROWS, execute, print_result

#: The experiment ``goalbayes demo`` runs.
DEMO_EXPERIMENT = "goal_posterior"
#: The experiment ``goalbayes infer`` runs, and its config field that the path sets.
INFER_EXPERIMENT, INFER_PATH_FIELD = "goal_posterior", "observed_path"
#: ``infer`` option -> the config field of :data:`INFER_EXPERIMENT` it sets.
INFER_OPTIONS: dict[str, str] = {
    "theta_min": "theta_min",
    "engine": "engine",
    "noise_std": "noise_std",
    "mass": "observed_mass",
    "length": "observed_length",
    "dt": "observed_dt",
    "segment": "observed_segment",
    "trial": "observed_trial",
    "model": "model",
    "prior": "prior",
    "sensor_noise": "sensor_noise",
    "quantisation": "quantisation",
}
#: The job ``goalbayes infer --online`` runs, and the ``infer`` options it takes.
ONLINE_EXPERIMENT = "online_posterior"
ONLINE_OPTIONS: dict[str, str] = {
    "theta_min": "theta_min",
    "noise_std": "noise_std",
    "mass": "observed_mass",
    "length": "observed_length",
    "dt": "observed_dt",
    "sensor_noise": "sensor_noise",
    "quantisation": "quantisation",
}
#: Columns of ``compare``'s table a user reads, in this order.
COMPARE_COLUMNS = (
    "elpd_loo", "elpd_diff", "weight", "se", "dse", "warning", "log_evidence", "p_model",
)  # fmt: skip
#: The line under ``compare``'s table.
COMPARE_NOTE = (
    "weight: LOO stacking weight (the mix that best predicts a left-out observation), not "
    "the probability that a model is true"
)

_DEFAULT_CACHE = "runs/.cache"
#: Longest error line printed.
MAX_MESSAGE = 1000


class CliError(Exception):
    """A user error: printed as one line, exit code 2."""


class _Parser(argparse.ArgumentParser):
    """An ``ArgumentParser`` whose errors are one ``error: ...`` line (exit 2)."""

    def error(self, message: str) -> NoReturn:
        text = " ".join(message.split())
        self.exit(2, f"error: {self.prog.split(' ', 1)[-1]}: {text}\n")


# --------------------------------------------------------------------------- helpers
def _argument(kind: type, check, **bounds: Any):
    """An argparse ``type``: parse the text as ``kind``, then check it with a
    :mod:`goalbayes._validation` helper (its message becomes argparse's)."""

    def parse(text: str):
        try:
            value = kind(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
        try:
            return check("value", value, **bounds)
        except ValueError as exc:
            raise argparse.ArgumentTypeError(str(exc)) from None

    return parse


_positive_int = _argument(int, check_int, min=1)
_nonnegative_int = _argument(int, check_int, min=0)
_seed = _argument(int, check_int, min=0, max=MAX_SEED)
_positive_float = _argument(float, check_real, min=0.0, closed="neither")
_nonnegative_float = _argument(float, check_real, min=0.0)


def _experiments() -> dict[str, str]:
    from goalbayes.experiments import EXPERIMENTS

    return dict(EXPERIMENTS)


def _module(name: str):
    from goalbayes.experiments import load

    return load(name)


def _config(module, args: argparse.Namespace, **overrides: Any):
    path = getattr(args, "config", None)
    cfg = load_config(module.Config, path) if path else module.Config()
    if getattr(args, "smoke", False):
        smoke = cfg.smoke()
        if path:
            _say_smoke_overrides(module.Config(), cfg, smoke, path)
        cfg = smoke
    if getattr(args, "seed", None) is not None:
        cfg = cfg.replace(seed=args.seed)
    if overrides:
        try:
            cfg = cfg.replace(**overrides)
        except TypeError as exc:
            raise ConfigError(str(exc)) from exc
    return cfg


def _say_smoke_overrides(default, loaded, smoke, path) -> None:
    """One stderr line naming the values of ``--config`` that ``--smoke`` replaced."""
    mine, theirs = loaded.to_dict(), smoke.to_dict()
    base = default.to_dict()
    changed = [k for k in mine if mine[k] != base.get(k) and theirs.get(k) != mine[k]]
    if changed:
        shown = ", ".join(f"{k} {mine[k]!r} -> {theirs[k]!r}" for k in changed[:8])
        more = f" and {len(changed) - 8} more" if len(changed) > 8 else ""
        print(
            f"note: --smoke replaced values set in {path}: {shown}{more}",
            file=sys.stderr,
        )


def _cache(args: argparse.Namespace):
    if getattr(args, "no_cache", False):
        return None
    from goalbayes.workflow.cache import Cache

    root = getattr(args, "cache_dir", None) or os.environ.get("GOALBAYES_CACHE_DIR", _DEFAULT_CACHE)
    if not str(root).strip():
        raise CliError("the cache directory must not be empty (use --no-cache)")
    return Cache(root)


def _executor(args: argparse.Namespace):
    from goalbayes.workflow.executors import make_executor

    name = getattr(args, "executor", None)
    scheduler = getattr(args, "scheduler", None)
    if scheduler and name not in (None, "dask"):
        raise CliError(f"--scheduler needs --executor dask, not {name}")
    if name is None:
        name = "dask" if scheduler else "serial"
    return make_executor(name, getattr(args, "workers", None), scheduler)


def _progress(args: argparse.Namespace) -> bool | None:
    quiet = getattr(args, "no_progress", False) or getattr(args, "quiet", False)
    return False if quiet else None


def _check_out(out: Any) -> None:
    if out is not None and not str(out).strip():
        raise CliError("--out must name a directory, not an empty string")


def _run_module(module, cfg, args: argparse.Namespace, out, executor=None) -> tuple[Any, dict]:
    _check_out(out)
    return execute(
        module.NAME,
        module.main,
        cfg,
        out,
        executor=executor,
        cache=_cache(args),
        progress=_progress(args),
        fresh=getattr(args, "fresh", False),
        force=getattr(args, "force", False),
        figure_format=getattr(args, "format", None),
        dpi=getattr(args, "dpi", None),
    )


def _print_result(run, summary: dict, module) -> None:
    """Print the run's headline numbers and where its files are (see
    :func:`goalbayes.workflow.runner.print_result`)."""
    print_result(run, summary, module, limit=HEADLINE_ROWS)


# --------------------------------------------------------------------------- commands
def _cmd_list(args: argparse.Namespace) -> int:
    experiments = _experiments()
    width = max(map(len, experiments))
    for name, desc in sorted(experiments.items()):
        print(f"{name:<{width}}  {desc}")
    return 0


def _run(name: str, args: argparse.Namespace) -> int:
    module = _module(name)
    cfg = _config(module, args)
    _check_out(args.out)
    with _executor(args) as executor:
        run, summary = _run_module(module, cfg, args, args.out, executor)
    _print_result(run, summary, module)
    return 0


def _cmd_run(args: argparse.Namespace) -> int:
    return _run(args.experiment, args)


def _cmd_demo(args: argparse.Namespace) -> int:
    return _run(DEMO_EXPERIMENT, args)


def _cmd_config(args: argparse.Namespace) -> int:
    module = _module(args.experiment)
    cfg = _config(module, args)
    if args.config:
        kind = f"Config from {args.config}" + (", smoke variant" if args.smoke else "")
    else:
        kind = "Smoke config" if args.smoke else "Default config"
    flags = " --smoke" if args.smoke else ""
    header = (
        f"{module.NAME}: {module.DESCRIPTION}\n"
        f"{kind}; regenerate with `goalbayes config {module.NAME}{flags}`."
    )
    sys.stdout.write(toml_from_config(cfg, header=header, comments=not args.bare))
    return 0


def _cmd_infer_online(args: argparse.Namespace) -> int:
    """``infer --online``: one line per swing; the sequence and its plot in the run folder."""
    module = _module(ONLINE_EXPERIMENT)
    offline = [o for o in INFER_OPTIONS if o not in ONLINE_OPTIONS and getattr(args, o) is not None]
    if offline:
        names = ", ".join("--" + o.replace("_", "-") for o in offline)
        raise CliError(f"--online takes no {names} (the causal grid posterior of the DoF model)")
    if args.path != "-":
        try:
            regular_file(Path(args.path), "data file")
        except ValueError as exc:
            raise CliError(str(exc)) from None
    overrides: dict[str, Any] = {"observed_path": args.path}
    for option, field in ONLINE_OPTIONS.items():
        if getattr(args, option) is not None:
            overrides[field] = getattr(args, option)
    cfg = _config(module, args, **overrides)
    run, summary = _run_module(module, cfg, args, args.out)
    d = summary.get("decision") or {}
    if d.get("decided"):
        print(f"decided: {d['decided']} after {d['time']:.2f} s of observation (swing "
              f"{d['swing'] + 1}); thresholds {', '.join(map(str, cfg.thresholds))}")  # fmt: skip
    else:
        print("undecided: P(G < theta_min) never reached a threshold")
    print(_answer(summary))
    print(f"sequence: {run.path / 'online.csv'}, figure: {run.path / 'online_infeasible.png'}")
    return 0


def _cmd_infer(args: argparse.Namespace) -> int:
    if getattr(args, "online", False):
        return _cmd_infer_online(args)
    if args.path == "-":
        raise CliError("standard input ('-') needs --online")
    module = _module(INFER_EXPERIMENT)
    path = Path(args.path)
    try:
        regular_file(path, "data file")  # a FIFO, a device, a loop: said, never opened
    except ValueError as exc:
        raise CliError(str(exc)) from None
    overrides: dict[str, Any] = {INFER_PATH_FIELD: str(path)}
    for option, field in INFER_OPTIONS.items():
        if getattr(args, option) is not None:
            overrides[field] = getattr(args, option)
    cfg = _config(module, args, **overrides)
    run, summary = _run_module(module, cfg, args, args.out)
    if not args.quiet:
        _print_result(run, summary, module)
    print(_answer(summary))
    figure, netcdf = run.path / "goal_posterior.png", run.path / "posterior.nc"
    if figure.exists():
        print(f"figure: {figure}")
    if netcdf.exists():
        print(f'posterior: az.from_netcdf("{netcdf}")')
    return 0


def _answer(summary: dict) -> str:
    """One sentence: the most likely side of the barrier and its posterior probability."""
    tm = summary.get("theta_min")
    p = summary.get("p_goal_below_theta_min")
    mean, hdi = summary.get("posterior_mean"), summary.get("hdi_94") or [None, None]
    where = "" if mean is None else f" (posterior mean G = {mean:.3f} rad"
    if where and None not in hdi:
        where += f", 94 % HDI [{hdi[0]:.3f}, {hdi[1]:.3f}]"
    where += ")" if where else ""
    if p is None or tm is None:
        return f"The goal's posterior is in the summary{where}."
    if tm <= 0:
        return f"The body has no barrier (theta_min = 0): every goal is feasible{where}."
    if p >= 0.5:
        return (
            f"The goal was most likely infeasible (beyond the barrier, theta_min = {tm:.3f}): "
            f"P(G < theta_min) = {p:.3f}{where}."
        )
    return (
        f"The goal was most likely feasible (G >= theta_min = {tm:.3f}): "
        f"P(G >= theta_min) = {1 - p:.3f}{where}."
    )


def _cmd_reproduce(args: argparse.Namespace) -> int:
    from goalbayes.experiments import REPRODUCE
    from goalbayes.workflow.report import write_report

    names = list(REPRODUCE)
    if args.only:
        wanted = [n.strip() for n in args.only.split(",") if n.strip()]
        unknown = sorted(set(wanted) - set(names))
        if unknown:
            raise CliError(
                f"unknown paper experiment(s) {', '.join(unknown)}; known: {', '.join(names)}"
            )
        names = [n for n in names if n in wanted]
    _check_out(args.out)
    out = Path(args.out or ("runs/reproduce-smoke" if args.smoke else "runs/reproduce"))
    from goalbayes.experiments import REPRODUCE_IN_CELLS, reproduce_order
    from goalbayes.workflow.executors import usable_cores
    from goalbayes.workflow.runner import RunOptions, execute_many

    chosen = getattr(args, "executor", None) or getattr(args, "scheduler", None)
    if not chosen and usable_cores() >= 2:  # reproduce's default: both cores
        args.executor = "processes"
    modules = [_module(name) for name in names]
    jobs = [(m, _config(m, args), out / m.NAME) for m in modules]
    for _, _, path in jobs:
        _check_out(path)
    with _executor(args) as executor:
        record = executor.describe()
        if not chosen:
            record["executor_choice"] = (
                f"reproduce's default: {executor.name} on {executor.workers} worker(s), "
                "the usable cores (--executor serial for one process)"
            )
        cache = _cache(args)
        options = RunOptions(
            cache_root=None if cache is None else str(cache.root),
            record=record,
            progress=_progress(args),
            fresh=getattr(args, "fresh", False),
            force=getattr(args, "force", False),
            figure_format=getattr(args, "format", None),
            dpi=getattr(args, "dpi", None),
        )
        execute_many(reproduce_order(jobs), options, executor, in_cells=REPRODUCE_IN_CELLS)
    status = dict.fromkeys(names, "done")
    report = write_report(out, modules, smoke=args.smoke, status=status)
    print(f"report: {report}")
    return 0


def _compare_table(files: list[tuple[str, Path]]):
    import arviz as az

    models: dict[str, Any] = {}
    for label, f in files:
        if label in models:
            label = str(f)
        try:
            models[label] = az.from_netcdf(str(f))
        except Exception as exc:  # noqa: BLE001 - any unreadable file is a user error
            raise CliError(f"cannot read {f}: {type(exc).__name__}: {exc}") from None
    from goalbayes.diagnostics import compare

    try:  # exact LOO for grid runs; runs on different observed data are refused
        return compare(models)
    except (KeyError, TypeError, ValueError) as exc:
        raise CliError(f"cannot compare these runs: {exc}") from None


def _cmd_compare(args: argparse.Namespace) -> int:
    files: list[tuple[str, Path]] = []
    for d in args.run_dirs:
        d = Path(d)
        if not d.is_dir():
            what = "is not a directory" if d.exists() else "does not exist"
            raise CliError(f"run directory {d} {what}")
        found = sorted(d.glob("*.nc"))
        if not found:
            raise CliError(f"run directory {d} holds no saved InferenceData (*.nc)")
        for f in found:
            label = d.name if len(found) == 1 else f"{d.name}/{f.stem}"
            files.append((label, f))
    if len(files) < 2:
        raise CliError("compare needs at least two saved InferenceData (*.nc) files")
    out = Path(args.out) if args.out else None
    if out is not None:
        if not str(args.out).strip():
            raise CliError("--out must name a file, not an empty string")
        if out.is_dir():
            raise CliError(f"--out {out} is a directory; name a file such as {out / 'cmp.csv'}")
    table = _compare_table(files)
    columns = [c for c in COMPARE_COLUMNS if c in table.columns]
    print((table[columns] if columns else table).to_string())
    note = COMPARE_NOTE
    if "p_model" in table.columns:
        note += "; p_model: posterior probability at equal prior odds (exact marginal likelihoods)"
    print(note + ".")
    if "log_evidence" in table.columns and len(table) == 2:
        import math

        (a, la), (b, lb) = table["log_evidence"].items()
        diff = la - lb
        odds = f"{math.exp(diff):.4g}" if abs(diff) < 700 else f"exp({diff:.1f})"
        print(f"posterior odds {a} : {b} = {odds} (Bayes factor; log = {diff:.3f})")
    if out is not None:
        from goalbayes.workflow.files import atomic_write_text

        atomic_write_text(out, table.to_csv())
        print(f"table: {out}")
    return 0


# --------------------------------------------------------------------------- parser
def build_parser() -> argparse.ArgumentParser:
    """The ``goalbayes`` argument parser (errors are one line, exit code 2)."""
    parser = _Parser(
        prog="goalbayes",
        description=(
            "Infer the goal behind an observed (possibly failed) action; run and "
            "reproduce the experiments of Torii & Hidaka (2021)."
        ),
        epilog="Run `goalbayes COMMAND --help` for the options of one command.",
    )
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

    def run_options(p: argparse.ArgumentParser, config: bool = True) -> None:
        g = p.add_argument_group("run options")
        if config:
            g.add_argument(
                "--config",
                metavar="FILE.toml",
                help="TOML config (see experiments/configs/); unknown keys, wrong types and "
                "out-of-range values are rejected",
            )
        g.add_argument(
            "--out",
            metavar="DIR",
            help="run directory (default: runs/NAME-<config hash>, so the same command "
            "resumes the same run)",
        )
        g.add_argument("--seed", type=_seed, metavar="N", help="override the seed")
        g.add_argument("--smoke", action="store_true", help="the seconds-long CI variant")
        g.add_argument(
            "--fresh",
            action="store_true",
            help="discard the stored cells of a previous run in --out instead of resuming",
        )
        g.add_argument(
            "--force",
            action="store_true",
            help="write into an existing folder that holds other files (they are never "
            "overwritten or removed)",
        )
        g.add_argument(
            "--cache-dir",
            metavar="DIR",
            help=f"cache of fitted mixtures and simulated candidates (default: "
            f"$GOALBAYES_CACHE_DIR or {_DEFAULT_CACHE})",
        )
        g.add_argument("--no-cache", action="store_true", help="neither read nor write the cache")
        g.add_argument("--no-progress", action="store_true", help="no progress bar")
        g.add_argument(
            "--format",
            choices=FIGURE_FORMATS,
            help="figure format (default png)",
        )
        g.add_argument(
            "--dpi", type=_positive_float, metavar="N", help="raster figure resolution (120)"
        )

    def executor_options(p: argparse.ArgumentParser, *, pool_default: bool = False) -> None:
        g = p.add_argument_group("executor options (same seed, same numbers with every one)")
        where = (
            "this process, a local process pool (the default on two or more cores), or a "
            "Dask cluster"
            if pool_default
            else "this process (default), a local process pool, or a Dask cluster"
        )
        g.add_argument(
            "--executor",
            choices=("serial", "processes", "dask"),
            help=f"where grid cells run: {where}",
        )
        g.add_argument(
            "--workers", type=_positive_int, metavar="N", help="worker processes (default: cores)"
        )
        g.add_argument(
            "--scheduler",
            metavar="ADDRESS",
            help="address of a running Dask scheduler (tcp://host:8786); default with "
            "--executor dask: a LocalCluster on 127.0.0.1",
        )

    p = sub.add_parser(
        "demo",
        help="run the built-in default job",
        description=f"Run the built-in default job ({DEMO_EXPERIMENT}) into a run directory.",
    )
    run_options(p)
    executor_options(p)
    p.set_defaults(func=_cmd_demo)

    p = sub.add_parser(
        "infer",
        help="goal posterior of an observed angle series",
        description="Infer the goal G behind an observed pendulum angle series (CSV with "
        "time (s) and theta (rad) columns, or NPZ with time and theta arrays, or a file "
        "saved by Trajectory.save).",
    )
    p.add_argument(
        "path", metavar="PATH", help="the observed series (.csv or .npz; '-': stdin, --online)"
    )
    p.add_argument(
        "--online",
        action="store_true",
        help="the posterior after every swing, from the past alone (causal mode): prints "
        "P(G < theta_min), the mean and the 90 %% interval per swing; PATH '-' reads CSV "
        "rows time,theta from standard input as they arrive",
    )
    g = p.add_argument_group("the observed body")
    g.add_argument("--theta-min", type=_nonnegative_float, metavar="X", help="its bound (rad)")
    g.add_argument("--noise-std", type=_nonnegative_float, metavar="X", help="its motor noise")
    g.add_argument("--mass", type=_positive_float, metavar="KG", help="its mass")
    g.add_argument("--length", type=_positive_float, metavar="M", help="its length")
    g.add_argument(
        "--dt",
        type=_positive_float,
        metavar="S",
        help="resample the series onto this interval (s; coarser than its own)",
    )
    g.add_argument(
        "--segment",
        choices=("longest",),
        help="use the longest part between gaps too long to interpolate",
    )
    g.add_argument(
        "--trial", type=_nonnegative_int, metavar="N", help="which trial of a multi-trial file"
    )
    g = p.add_argument_group("the sensor that recorded it (default: estimated from the series)")
    g.add_argument(
        "--sensor-noise", type=_nonnegative_float, metavar="X", help="noise sd (rad, e.g. 0.002)"
    )
    g.add_argument(
        "--quantisation",
        type=_nonnegative_float,
        metavar="Q",
        help="value-grid step (rad; 0: none)",
    )
    p.add_argument("--engine", choices=ENGINES, help="inference engine (default grid)")
    p.add_argument(
        "--model",
        metavar="NAME",
        help="goal model, a name of goalbayes.models.registry.MODELS (default dof, the DoF "
        "dynamics; an unknown name lists them)",
    )
    p.add_argument(
        "--prior",
        metavar="TEXT",
        help="prior of G: uniform (default), uniform:A,B (inside the goal range) or beta:A,B "
        "(Beta(A, B) scaled to the goal range; beta:1,3 favours small goals)",
    )
    p.add_argument(
        "--quiet",
        action="store_true",
        help="no progress bars and no tables: only the answer, the figure and the posterior",
    )
    run_options(p)
    p.set_defaults(func=_cmd_infer)

    p = sub.add_parser("list", help="list the experiments, one line each")
    p.set_defaults(func=_cmd_list)

    p = sub.add_parser(
        "run",
        help="run one experiment",
        description="Run one experiment. Its grid cells are stored as they finish, so a "
        "killed run started again with the same command resumes without recomputing them.",
    )
    p.add_argument("experiment", metavar="EXPERIMENT", help="experiment name (goalbayes list)")
    run_options(p)
    executor_options(p)
    p.set_defaults(func=_cmd_run)

    p = sub.add_parser(
        "config",
        help="print an experiment's default config as TOML",
        description="Print an experiment's effective config as TOML, each key under its "
        "one-line description (a starting point for --config).",
    )
    p.add_argument("experiment", metavar="EXPERIMENT")
    p.add_argument("--smoke", action="store_true", help="the smoke variant")
    p.add_argument("--config", metavar="FILE.toml", help="start from this config")
    p.add_argument("--seed", type=_seed, metavar="N")
    p.add_argument("--bare", action="store_true", help="no comment above each key")
    p.set_defaults(func=_cmd_config)

    p = sub.add_parser(
        "reproduce",
        help="every paper figure, the model comparison, the arm, other bodies, the peers "
        "and the online posterior, then report.md",
        description="Run every experiment of the reproduction (goalbayes.experiments."
        "REPRODUCE: the paper figures, model_comparison, the arm's arm_recognition and "
        "arm_completion, goal_other_body, peer_comparison and online_decision, each at its "
        "reproduce-sized default) into OUT/NAME, then write OUT/report.md: each of our "
        "numbers beside the paper's (or the prediction's), with the figures. On two or more "
        "cores it uses the processes executor by default (Fig. 6, 10 and 11's cells on the "
        "pool, then the other experiments one per worker); manifest.json says where each ran.",
    )
    run_options(p, config=False)
    executor_options(p, pool_default=True)
    p.add_argument("--only", metavar="NAMES", help="comma-separated subset of these experiments")
    p.set_defaults(func=_cmd_reproduce)

    p = sub.add_parser(
        "compare",
        help="model comparison table of saved runs",
        description="Compare saved runs of the same observed data by their expected log "
        "predictive density (exact LOO for grid posteriors) from the InferenceData (*.nc) "
        "in each run directory.",
    )
    p.add_argument("run_dirs", nargs="+", metavar="RUN_DIR")
    p.add_argument("--out", metavar="FILE.csv", help="also write the table as CSV")
    p.set_defaults(func=_cmd_compare)
    return parser


def _os_message(exc: OSError) -> str:
    """One line for an OSError, naming the file the user gave (never a temporary)."""
    name = exc.filename2 or exc.filename
    reason = exc.strerror or str(exc)
    if isinstance(exc, IsADirectoryError):
        reason = "is a directory, not a file"
    elif isinstance(exc, NotADirectoryError):
        reason = "a part of the path is not a directory"
    elif isinstance(exc, PermissionError):
        reason = "permission denied"
    elif isinstance(exc, FileNotFoundError):
        reason = "does not exist"
    return f"{name}: {reason}" if name else reason


def main(argv: list[str] | None = None) -> int:
    """Entry point; returns the exit code (0 ok, 2 bad input, 130 interrupted, 1 for an
    unexpected error, shown as one line unless ``GOALBAYES_TRACEBACK`` is set)."""
    args = build_parser().parse_args(argv)
    try:
        return int(args.func(args))
    except KeyboardInterrupt:
        print("error: interrupted (run the same command again to resume)", file=sys.stderr)
        return 130
    except MemoryError:
        print("error: out of memory; use a smaller config (see --smoke)", file=sys.stderr)
        return 2
    except OSError as exc:
        print(f"error: {' '.join(_os_message(exc).split())}", file=sys.stderr)
        return 2
    except (CliError, ConfigError, ValueError, ImportError) as exc:
        message = " ".join(str(exc).split()) or type(exc).__name__
        if len(message) > MAX_MESSAGE:  # never echo a megabyte of the user's input back
            message = message[: MAX_MESSAGE - 30] + f"... ({len(message):,} characters)"
        print(f"error: {message}", file=sys.stderr)
        return 2
    except Exception as exc:  # a bug, not bad input: one line, exit 1
        if os.environ.get("GOALBAYES_TRACEBACK"):
            raise
        message = " ".join(str(exc).split())[:300]
        print(
            f"error: unexpected {type(exc).__name__}: {message} (set GOALBAYES_TRACEBACK=1 "
            "to see where)",
            file=sys.stderr,
        )
        return 1


if __name__ == "__main__":
    sys.exit(main())
