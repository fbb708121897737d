"""The ``qcar`` command: ``qcar benchmark | reproduce | train | search | sweep | identify | plot ...``.

Each subcommand lives in its own module exposing ``add_arguments(parser)`` and ``run(args)``.
"""

from __future__ import annotations

import argparse
import importlib
import sys

#: subcommand -> (module, one-line help)
COMMANDS: dict[str, tuple[str, str]] = {
    "benchmark": ("agents.benchmark", "compare controllers against the passive suspension on seeded roads"),
    "reproduce": ("agents.reproduce", "reproduce the paper's figures 10-19 and check each of its claims"),
    "train": ("agents.train", "train an RL agent (PPO, SAC; TQC, CrossQ, RecurrentPPO of sb3-contrib) on a qcar env"),
    "search": ("agents.search", "Optuna search of an RL algorithm's hyperparameters on the validation roads"),
    "sweep": ("agents.sweep", "Ray Tune sweep of qcar train: an Optuna space and training seeds from configs/sweep"),
    "identify": ("agents.identify", "fit a damper model's parameters to force records (CSV or a config)"),
    "plot": ("agents.plot", "draw a benchmark folder's figures or a qcar train run's learning curves again"),
    "warmup": ("agents.warmup", "compile the simulation kernels ahead of use (numba caches them; timed per group)"),
}


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="qcar", description="Quarter-car MR-damper suspension: benchmarks, "
                                     "paper reproduction and RL training.")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name, (module, help_text) in COMMANDS.items():
        p = sub.add_parser(name, help=help_text, description=help_text)
        try:
            mod = importlib.import_module(module)
        except ModuleNotFoundError as exc:
            if exc.name != module:
                raise
            p.set_defaults(_missing=module)
            continue
        mod.add_arguments(p)
        p.set_defaults(_run=mod.run)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if args.command is None:
        parser.print_help()
        return 2
    if getattr(args, "_missing", None):
        parser.error(f"'{args.command}' is not available in this installation")
    try:
        return int(args._run(args) or 0)
    except ValueError as exc:
        print(f"qcar {args.command}: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
