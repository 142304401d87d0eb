"""What a subcommand of the command line is, and the program's name in its messages."""

from __future__ import annotations

import argparse
import os
import sys
from collections.abc import Callable
from dataclasses import dataclass


@dataclass(frozen=True)
class Subcommand:
    """
    One subcommand: its name, ``--help`` line, options and ``run`` (returns the exit status; a ``ConfigError`` it
    raises is reported without traceback, exit status 2).

    :param pass_unknown_args: the options it does not declare are handed on (to the RL-Zoo's parser) in
        ``args.extra_args`` instead of being refused, and its parser has no ``-h`` of its own
    """

    name: str
    help: str
    add_arguments: Callable[[argparse.ArgumentParser], None]
    run: Callable[[argparse.Namespace], int]
    pass_unknown_args: bool = False


def prog_name() -> str:
    """The program name for usage messages (``python -m sb3_trpo_replay`` or the script's name)."""
    argv0 = sys.argv[0] if sys.argv and sys.argv[0] else ""
    if not argv0 or os.path.basename(argv0) == "__main__.py":
        return "python -m sb3_trpo_replay"
    return os.path.basename(argv0)
