"""
The entry point of the command line, ``python -m sb3_trpo_replay SUBCOMMAND ...`` (or ``trpo-replay``): parses the
subcommand and runs it. A new subcommand is a :class:`~sb3_trpo_replay.cli.base.Subcommand` (heavy imports inside
its ``run``) appended in :func:`get_subcommands`. The run folders of ``train`` are described in ``docs/zoo.md``.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable, Sequence

from sb3_trpo_replay import __version__
from sb3_trpo_replay.cli.base import Subcommand, prog_name
from sb3_trpo_replay.cli.benchmark import BENCHMARK
from sb3_trpo_replay.cli.resume import RESUME
from sb3_trpo_replay.cli.zoo import TRAIN, ZOO
from sb3_trpo_replay.hyperparams import ConfigError


def get_subcommands() -> list[Subcommand]:
    """The available subcommands, in ``--help`` order."""
    return [TRAIN, RESUME, ZOO, BENCHMARK]


def build_parser() -> argparse.ArgumentParser:
    """The command line parser, with one sub-parser per subcommand."""
    parser = argparse.ArgumentParser(
        prog=prog_name(), description="TRPOReplay (trust region policy optimisation with replay buffers) for Stable-Baselines3"
    )
    parser.add_argument("--version", action="version", version=f"%(prog)s {__version__}")
    subparsers = parser.add_subparsers(dest="command", metavar="COMMAND")
    for subcommand in get_subcommands():
        subparser = subparsers.add_parser(
            subcommand.name, help=subcommand.help, description=subcommand.help, add_help=not subcommand.pass_unknown_args
        )
        subcommand.add_arguments(subparser)
        subparser.set_defaults(_run=subcommand.run, _pass_unknown_args=subcommand.pass_unknown_args)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line with ``argv`` (default: ``sys.argv[1:]``); returns the exit status (2: usage error)."""
    parser = build_parser()
    args, extra_args = parser.parse_known_args(argv)
    if extra_args and not getattr(args, "_pass_unknown_args", False):
        parser.error(f"unrecognized arguments: {' '.join(extra_args)}")
    args.extra_args = extra_args
    run: Callable[[argparse.Namespace], int] | None = getattr(args, "_run", None)
    if run is None:
        parser.print_help(sys.stderr)
        return 2
    try:
        return int(run(args))
    except ConfigError as e:
        print(f"{parser.prog} {args.command}: error: {e}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"{parser.prog} {args.command}: interrupted", file=sys.stderr)
        return 130
