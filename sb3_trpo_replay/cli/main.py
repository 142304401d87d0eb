"""
The entry point of the command line: ``main`` parses the subcommand and runs it.

Run as ``python -m sb3_trpo_replay SUBCOMMAND ...`` or, once installed, ``trpo-replay SUBCOMMAND ...``.
``zoo SCRIPT ...`` runs an RL-Zoo script (``train``, ``enjoy``, ``record_video``, the plots) with
TRPOReplay registered, and ``train ...`` is ``zoo train --algo trpo_replay`` with this project's defaults
(see :mod:`sb3_trpo_replay.cli.zoo` and ``docs/zoo.md``). Runs land in the RL-Zoo folder layout::

    {log_folder}/trpo_replay/{ENV}_{N}/
        {ENV}.zip              the trained agent
        0.monitor.csv, ...     episode statistics, one file per environment copy
        evaluations.npz        evaluation results (--eval-freq), with best_model.zip
        learning_curve.png     episode return vs environment steps (`train` only)
        {ENV}/config.yml       hyperparameters used (before evaluation of string values)
        {ENV}/args.yml         command line arguments
        {ENV}/command.txt      the command line itself

The hyper-parameter files are read by :mod:`sb3_trpo_replay.hyperparams`; a :class:`ConfigError` raised by a
subcommand is reported without a traceback, with exit status 2.

Adding a subcommand: write a module of this package exposing a :class:`~sb3_trpo_replay.cli.base.Subcommand`
(keep its heavy imports inside ``run`` so that ``--help`` stays fast) and append it in
:func:`get_subcommands`.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable, Sequence

from sb3_trpo_replay.cli.base import Subcommand, prog_name
from sb3_trpo_replay.cli.benchmark import BENCHMARK
from sb3_trpo_replay.cli.resume import RESUME
from sb3_trpo_replay.cli.zoo import TRAIN, ZOO
from sb3_trpo_replay.hyperparams import ConfigError

__all__ = ["build_parser", "get_subcommands", "main"]


def get_subcommands() -> list[Subcommand]:
    """
    The available subcommands; a new one is imported and appended here.

    :return: the subcommands, in ``--help`` order
    """
    return [TRAIN, RESUME, ZOO, BENCHMARK]


def _version() -> str:
    """
    :return: the package version, without failing when the package cannot be imported fully
    """
    try:
        from sb3_trpo_replay import __version__

        return str(__version__)
    except ImportError:
        from importlib.metadata import PackageNotFoundError, version

        try:
            return version("sb3-trpo-replay")
        except PackageNotFoundError:
            return "unknown"


def build_parser() -> argparse.ArgumentParser:
    """
    The command line parser, with one sub-parser per subcommand.

    :return: the parser
    """
    parser = argparse.ArgumentParser(
        prog=prog_name(),
        description="TRPOReplay (trust region policy optimisation with replay buffers) for Stable-Baselines3",
    )
    parser.add_argument("--version", action="version", version=f"%(prog)s {_version()}")
    subparsers = parser.add_subparsers(dest="command", metavar="COMMAND")
    for subcommand in get_subcommands():
        subparser = subparsers.add_parser(
            subcommand.name,
            help=subcommand.help,
            description=subcommand.help,
            add_help=not subcommand.pass_unknown_args,
        )
        subcommand.add_arguments(subparser)
        subparser.set_defaults(_run=subcommand.run, _pass_unknown_args=subcommand.pass_unknown_args)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """
    Run the command line interface.

    :param argv: the arguments (default: ``sys.argv[1:]``)
    :return: exit status (2 for a usage or configuration error)
    """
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
