"""
Command line interface of sb3-trpo-replay.

Run as ``python -m sb3_trpo_replay SUBCOMMAND ...`` or, once installed, ``trpo-replay SUBCOMMAND ...``.
``zoo SCRIPT ...`` runs an RL-Zoo script (``train``, ``enjoy``, ``record_video``, the plots) with
TRPOReplay registered, and ``train ...`` is ``zoo train --algo trpo_replay`` with this project's defaults
(see :mod:`sb3_trpo_replay.zoo_cli` and ``docs/zoo.md``). Runs land in the RL-Zoo folder layout::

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

Adding a subcommand (``benchmark``, ``zoo``, ...): write a module exposing a :class:`Subcommand`
(keep its heavy imports inside ``run`` so that ``--help`` stays fast) and append it in
:func:`get_subcommands`.
"""

from __future__ import annotations

import argparse
import importlib
import os
import sys
from collections.abc import Callable, Sequence
from dataclasses import dataclass

from sb3_trpo_replay.hyperparams import ConfigError

__all__ = ["Subcommand", "build_parser", "check_env_id", "get_subcommands", "main"]


@dataclass(frozen=True)
class Subcommand:
    """
    One subcommand of the command line interface.

    :param name: name on the command line (``train``)
    :param help: one line description, shown by ``--help``
    :param add_arguments: adds the subcommand's options to its (sub)parser
    :param run: runs the subcommand with the parsed arguments, returns the exit status
    :param pass_unknown_args: the subcommand takes options it does not declare (it hands them to another
        parser, e.g. the RL-Zoo's): they are passed in ``args.extra_args`` instead of being refused, and
        its parser has no ``-h`` of its own
    """

    name: str
    help: str
    add_arguments: Callable[[argparse.ArgumentParser], None]
    run: Callable[[argparse.Namespace], int]
    pass_unknown_args: bool = False


def check_env_id(env_id: str) -> None:
    """
    Check that Gymnasium knows an environment id (importing ``module`` first for ``module:EnvId``).

    :param env_id: the environment id
    :raises ConfigError: with Gymnasium's explanation when it does not
    """
    import gymnasium as gym

    module, _, name = env_id.rpartition(":")
    if module:
        try:
            importlib.import_module(module)
        except ImportError as e:
            raise ConfigError(f"could not import {module!r} to register {env_id!r}: {e}") from e
    try:
        gym.spec(name)
    except gym.error.Error as e:
        raise ConfigError(f"unknown Gymnasium environment {env_id!r}: {e}") from e


# ---------------------------------------------------------------------------------------------
# Entry point
# ---------------------------------------------------------------------------------------------


def get_subcommands() -> list[Subcommand]:
    """
    The available subcommands; new ones (``benchmark``, ``zoo``) are imported and appended here.

    :return: the subcommands, in ``--help`` order
    """
    from sb3_trpo_replay.benchmark.cli import BENCHMARK
    from sb3_trpo_replay.resume_cli import RESUME
    from sb3_trpo_replay.zoo_cli import TRAIN, ZOO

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


def _prog_name() -> str:
    """
    :return: the program name for usage messages (``python -m sb3_trpo_replay`` or the script's name)
    """
    argv0 = sys.argv[0] if sys.argv and sys.argv[0] else ""
    if not argv0 or os.path.basename(argv0) == "__main__.py":
        return "python -m sb3_trpo_replay"
    return os.path.basename(argv0)


def build_parser() -> argparse.ArgumentParser:
    """
    The command line parser, with one sub-parser per subcommand.

    :return: the parser
    """
    parser = argparse.ArgumentParser(
        prog=_prog_name(),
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
