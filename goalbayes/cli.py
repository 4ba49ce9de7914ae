"""The ``goalbayes`` command line.

Bad input (unknown experiment, malformed config, unwritable output) ends with a one-line
``error: ...`` on stderr and exit code 2, never a traceback.
"""

from __future__ import annotations

import argparse
import json
import sys

from goalbayes.runs import ConfigError, _jsonable, execute, load_config

DEMO_EXPERIMENT = "fig04_demonstrations"


def _cmd_list(args: argparse.Namespace) -> int:
    from goalbayes.experiments import EXPERIMENTS

    width = max(map(len, EXPERIMENTS))
    for name, desc in sorted(EXPERIMENTS.items()):
        print(f"{name:<{width}}  {desc}")
    return 0


def _run(name: str, args: argparse.Namespace) -> int:
    from goalbayes.experiments import load

    module = load(name)
    cfg = load_config(module.Config, args.config) if args.config else module.Config()
    if args.smoke:
        cfg = cfg.smoke()
    if args.seed is not None:
        cfg = cfg.replace(seed=args.seed)
    run, summary = execute(module.NAME, module.main, cfg, args.out)
    print(json.dumps(_jsonable(summary), indent=2, sort_keys=True))
    print(f"run directory: {run.path}")
    return 0


def _cmd_run(args: argparse.Namespace) -> int:
    return _run(args.experiment, args)


def _cmd_demo(args: argparse.Namespace) -> int:
    return _run(DEMO_EXPERIMENT, args)


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="goalbayes",
        description="Infer the goal behind an observed (possibly failed) action.",
    )
    sub = parser.add_subparsers(dest="command", required=True)

    def run_options(p: argparse.ArgumentParser) -> None:
        p.add_argument("--config", help="TOML config file (unknown keys are rejected)")
        p.add_argument("--out", help="run directory (default: runs/NAME-TIMESTAMP)")
        p.add_argument("--seed", type=int, help="override the config's seed")
        p.add_argument("--smoke", action="store_true", help="the seconds-long CI variant")

    p = sub.add_parser("demo", help="run the built-in default job and write a run directory")
    run_options(p)
    p.set_defaults(func=_cmd_demo)
    p = sub.add_parser("list", help="list the experiments, one line each")
    p.set_defaults(func=_cmd_list)
    p = sub.add_parser("run", help="run one experiment")
    p.add_argument("experiment", help="experiment name (see `goalbayes list`)")
    run_options(p)
    p.set_defaults(func=_cmd_run)
    return parser


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return int(args.func(args))
    except (ConfigError, ValueError, OSError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
