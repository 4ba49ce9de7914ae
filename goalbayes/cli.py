"""The ``goalbayes`` command line.

Commands (``goalbayes COMMAND --help`` for each):

- ``demo``: the built-in default job (:data:`DEMO_EXPERIMENT`) into a run directory.
- ``infer PATH``: the goal posterior of an observed angle series (CSV or NPZ).
- ``list``: the experiments, one line each.
- ``run EXPERIMENT``: one experiment; its grid cells run serially, on a local process pool
  or on a Dask cluster; a killed run started again with the same command resumes.
- ``config EXPERIMENT``: print an experiment's default config as TOML.
- ``reproduce``: every paper figure, then ``report.md`` (our numbers beside the paper's).
- ``compare RUN_DIR...``: the arviz comparison table of saved runs' InferenceData.

Bad input (unknown experiment, missing or malformed config or data file, unwritable
output) ends with a one-line ``error: ...`` on stderr and exit code 2, never a traceback.
"""

from __future__ import annotations

import argparse
import dataclasses
import importlib
import json
import os
import sys
from pathlib import Path
from typing import Any

from goalbayes.workflow.runs import ConfigError, _jsonable, execute, load_config, toml_from_config

#: The experiment ``goalbayes demo`` runs.
DEMO_EXPERIMENT = "goal_posterior"
#: The module ``goalbayes infer`` runs (an experiment with an observation-path field).
INFER_MODULE = "goalbayes.experiments.goal_posterior"
#: Config fields of :data:`INFER_MODULE` that ``infer``'s options set (first match wins).
INFER_PATH_FIELDS = ("observed_path", "observation_path", "data_path", "path")

_DEFAULT_CACHE = "runs/.cache"


class CliError(Exception):
    """A user error: printed as one line, exit code 2."""


# --------------------------------------------------------------------------- helpers
def _positive_int(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a positive integer, got {text!r}") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"expected a positive integer, got {value}")
    return value


def _nonnegative_int(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected an integer >= 0, got {text!r}") from None
    if value < 0:
        raise argparse.ArgumentTypeError(f"expected an integer >= 0, got {value}")
    return value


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
        cfg = cfg.smoke()
    if getattr(args, "seed", None) is not None:
        cfg = cfg.replace(seed=args.seed)
    if overrides:
        try:
            cfg = cfg.replace(**overrides)
        except TypeError as exc:
            raise ConfigError(str(exc)) from exc
    return cfg


def _cache(args: argparse.Namespace):
    if getattr(args, "no_cache", False):
        return None
    from goalbayes.workflow.cache import Cache

    root = getattr(args, "cache_dir", None) or os.environ.get("GOALBAYES_CACHE_DIR", _DEFAULT_CACHE)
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
    return False if getattr(args, "no_progress", False) else None


def _run_module(module, cfg, args: argparse.Namespace, out, executor=None) -> tuple[Any, dict]:
    return execute(
        module.NAME,
        module.main,
        cfg,
        out,
        executor=executor,
        cache=_cache(args),
        progress=_progress(args),
        fresh=getattr(args, "fresh", False),
    )


def _print_result(run, summary: dict) -> None:
    """Print the run's human-readable tables when it wrote any, else its summary JSON."""
    tables = [run.path / n for n in ("summary_table.txt", "compare.txt")]
    tables = [p for p in tables if p.exists()]
    if tables:
        for p in tables:
            print(p.read_text(encoding="utf-8").rstrip() + "\n")
        print(f"summary: {run.path / 'summary.json'}")
    else:
        print(json.dumps(_jsonable(summary), indent=2, sort_keys=True))
    print(f"run directory: {run.path}")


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
    with _executor(args) as executor:
        run, summary = _run_module(module, cfg, args, args.out, executor)
    _print_result(run, summary)
    return 0


def _cmd_run(args: argparse.Namespace) -> int:
    return _run(args.experiment, args)


def _cmd_demo(args: argparse.Namespace) -> int:
    return _run(DEMO_EXPERIMENT, args)


def _cmd_config(args: argparse.Namespace) -> int:
    module = _module(args.experiment)
    cfg = _config(module, args)
    header = (
        f"{module.NAME}: {module.DESCRIPTION}\n"
        f"Default config; regenerate with `goalbayes config {module.NAME}`."
    )
    sys.stdout.write(toml_from_config(cfg, header=header))
    return 0


def _cmd_infer(args: argparse.Namespace) -> int:
    try:
        module = importlib.import_module(INFER_MODULE)
    except ModuleNotFoundError as exc:
        if exc.name and INFER_MODULE.startswith(exc.name):
            raise CliError(
                f"goalbayes infer needs {INFER_MODULE}, which is not available yet"
            ) from None
        raise
    path = Path(args.path)
    if not path.is_file():
        raise CliError(f"data file {path} does not exist")
    fields = {f.name for f in dataclasses.fields(module.Config)}
    path_field = next((f for f in INFER_PATH_FIELDS if f in fields), None)
    if path_field is None:
        raise CliError(f"{INFER_MODULE}.Config has no observation-path field")
    overrides: dict[str, Any] = {path_field: str(path)}
    for option, field in (("theta_min", "theta_min"), ("engine", "engine")):
        value = getattr(args, option)
        if value is not None:
            if field not in fields:
                raise CliError(f"{INFER_MODULE}.Config has no field {field!r}")
            overrides[field] = value
    cfg = _config(module, args, **overrides)
    run, summary = _run_module(module, cfg, args, args.out)
    _print_result(run, summary)
    return 0


def _cmd_reproduce(args: argparse.Namespace) -> int:
    from goalbayes.workflow.report import paper_experiments, write_report

    names = paper_experiments(_experiments())
    if args.only:
        wanted = [n.strip() for n in args.only.split(",") if n.strip()]
        unknown = sorted(set(wanted) - set(names))
        if unknown:
            raise CliError(
                f"unknown paper experiment(s) {', '.join(unknown)}; known: {', '.join(names)}"
            )
        names = [n for n in names if n in wanted]
    out = Path(args.out or ("runs/reproduce-smoke" if args.smoke else "runs/reproduce"))
    status: dict[str, str] = {}
    with _executor(args) as executor:
        for name in names:
            print(f"== {name}", file=sys.stderr, flush=True)
            module = _module(name)
            cfg = _config(module, args)
            run, _ = _run_module(module, cfg, args, out / name, executor)
            status[name] = "done"
    report = write_report(out, names, smoke=args.smoke, status=status)
    print(f"report: {report}")
    return 0


def _cmd_compare(args: argparse.Namespace) -> int:
    models: dict[str, Any] = {}
    files: list[tuple[str, Path]] = []
    for d in args.run_dirs:
        d = Path(d)
        if not d.is_dir():
            raise CliError(f"run directory {d} does not exist")
        found = sorted(d.glob("*.nc"))
        if not found:
            raise CliError(f"run directory {d} holds no saved InferenceData (*.nc)")
        for f in found:
            label = d.name if len(found) == 1 else f"{d.name}/{f.stem}"
            files.append((label, f))
    if len(files) < 2:
        raise CliError("compare needs at least two saved InferenceData (*.nc) files")
    try:
        import arviz as az
    except ImportError:
        raise CliError("goalbayes compare needs arviz (pip install arviz)") from None
    for label, f in files:
        if label in models:
            label = str(f)
        try:
            models[label] = az.from_netcdf(str(f))
        except Exception as exc:  # noqa: BLE001 - any unreadable file is a user error
            raise CliError(f"cannot read {f}: {type(exc).__name__}: {exc}") from None
    try:
        from goalbayes.diagnostics import compare
    except ImportError:
        compare = None
    try:
        if compare is not None:
            table = compare(models)
        else:  # pragma: no cover - diagnostics.py exists
            table = az.compare(models, ic="loo")
    except (KeyError, TypeError, ValueError) as exc:
        raise CliError(f"cannot compare these runs: {exc}") from None
    import pandas as pd

    with pd.option_context("display.width", 160, "display.max_columns", 20):
        print(table.to_string())
    if args.out:
        from goalbayes.workflow.runs import atomic_write_text

        atomic_write_text(args.out, table.to_csv())
        print(f"table: {args.out}")
    return 0


# --------------------------------------------------------------------------- parser
def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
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
        g.add_argument("--seed", type=_nonnegative_int, metavar="N", help="override the seed")
        g.add_argument("--smoke", action="store_true", help="the seconds-long CI variant")
        g.add_argument(
            "--fresh",
            action="store_true",
            help="discard the stored cells of a previous run in --out instead of resuming",
        )
        g.add_argument(
            "--cache-dir",
            metavar="DIR",
            help=f"cache of fitted mixtures and simulated candidates (default: "
            f"$GOALBAYES_CACHE_DIR or {_DEFAULT_CACHE})",
        )
        g.add_argument("--no-cache", action="store_true", help="neither read nor write the cache")
        g.add_argument("--no-progress", action="store_true", help="no progress bar")

    def executor_options(p: argparse.ArgumentParser) -> None:
        g = p.add_argument_group("executor options (same seed, same numbers with every one)")
        g.add_argument(
            "--executor",
            choices=("serial", "processes", "dask"),
            help="where grid cells run: this process (default), a local process pool, or "
            "a Dask cluster",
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
        "time and theta columns, or NPZ with time and theta arrays).",
    )
    p.add_argument("path", metavar="PATH", help="the observed series (.csv or .npz)")
    p.add_argument("--theta-min", type=float, metavar="X", help="the actor's bound (rad)")
    p.add_argument(
        "--engine", choices=("grid", "svi", "importance"), help="inference engine (default grid)"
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
        description="Print an experiment's effective config as TOML (a starting point for "
        "--config; experiments/configs/NAME.toml is this output).",
    )
    p.add_argument("experiment", metavar="EXPERIMENT")
    p.add_argument("--smoke", action="store_true", help="the smoke variant")
    p.add_argument("--config", metavar="FILE.toml", help="start from this config")
    p.add_argument("--seed", type=_nonnegative_int, metavar="N")
    p.set_defaults(func=_cmd_config)

    p = sub.add_parser(
        "reproduce",
        help="every paper figure, then report.md",
        description="Run every paper-figure experiment (names starting with 'fig') into "
        "OUT/NAME, then write OUT/report.md: each of our numbers beside the paper's, with "
        "the figures.",
    )
    run_options(p, config=False)
    executor_options(p)
    p.add_argument("--only", metavar="NAMES", help="comma-separated subset of the figures")
    p.set_defaults(func=_cmd_reproduce)

    p = sub.add_parser(
        "compare",
        help="arviz comparison table of saved runs",
        description="Compare saved runs by PSIS-LOO (arviz.compare) from the InferenceData "
        "(*.nc) in each run directory.",
    )
    p.add_argument("run_dirs", nargs="+", metavar="RUN_DIR")
    p.add_argument("--out", metavar="FILE.csv", help="also write the table as CSV")
    p.set_defaults(func=_cmd_compare)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Entry point; returns the exit code (0 ok, 2 bad input, 130 interrupted)."""
    args = build_parser().parse_args(argv)
    try:
        return int(args.func(args))
    except KeyboardInterrupt:
        print("error: interrupted (run the same command again to resume)", file=sys.stderr)
        return 130
    except (CliError, ConfigError, ValueError, OSError, ImportError) as exc:
        message = " ".join(str(exc).split()) or type(exc).__name__
        print(f"error: {message}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
