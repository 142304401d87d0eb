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

The functions that read ``hyperparams/trpo_replay.yml`` in-process (:func:`load_hyperparams_file`,
:func:`prepare_hyperparams`, :func:`split_hyperparams`, ...) build the same ``TRPOReplay`` as the zoo does
from an entry of the file.

Adding a subcommand (``benchmark``, ``zoo``, ...): write a module exposing a :class:`Subcommand`
(keep its heavy imports inside ``run`` so that ``--help`` stays fast) and append it in
:func:`get_subcommands`.
"""

from __future__ import annotations

import argparse
import ast
import importlib
import importlib.util
import inspect
import os
import re
import sys
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

__all__ = [
    "CLIError",
    "Subcommand",
    "build_parser",
    "default_hyperparams_file",
    "get_latest_run_id",
    "get_subcommands",
    "load_hyperparams_file",
    "main",
    "parse_hyperparams_overrides",
    "parse_value",
    "prepare_hyperparams",
]

#: Sub-folder of ``--log-folder`` for this algorithm (RL-Zoo convention: the algorithm's zoo name)
ALGO_NAME = "trpo_replay"
#: Name of the hyperparameter file under ``hyperparams/``
HYPERPARAMS_FILE_NAME = "trpo_replay.yml"

#: Keys of an RL-Zoo entry that the ``train`` command consumes itself (not ``TRPOReplay`` arguments)
ZOO_KEYS = ("n_timesteps", "policy", "n_envs")
#: Keys whose string values are Python expressions, evaluated like the zoo evaluates ``policy_kwargs``
EVAL_KEYS = ("policy_kwargs", "kfac_kwargs")
#: RL-Zoo keys that this command does not implement
UNSUPPORTED_ZOO_KEYS = (
    "normalize",
    "normalize_kwargs",
    "env_wrapper",
    "vec_env_wrapper",
    "frame_stack",
    "callback",
)
#: ``TRPOReplay`` arguments that are set from dedicated command line options, not from the YAML file
RESERVED_KWARGS = {
    "env": "the --env option",
    "seed": "the --seed option",
    "verbose": "the -v/--verbose option",
    "device": "the --device option",
    "tensorboard_log": "the --tensorboard-log option",
}


class CLIError(Exception):
    """A user error (bad environment id, missing hyperparameters, ...): reported without traceback."""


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


@dataclass
class TrainConfig:
    """
    What the ``train`` command takes out of a hyperparameter entry.

    :param n_timesteps: total number of environment steps
    :param policy: policy name or class, passed to ``TRPOReplay``
    :param n_envs: number of environment copies in the ``VecEnv``
    :param algo_kwargs: keyword arguments of ``TRPOReplay`` (string expressions already evaluated)
    """

    n_timesteps: int
    policy: Any
    n_envs: int
    algo_kwargs: dict[str, Any] = field(default_factory=dict)


# ---------------------------------------------------------------------------------------------
# Hyperparameters
# ---------------------------------------------------------------------------------------------


def parse_value(text: str) -> Any:
    """
    Parse one command line value: a Python literal (``ast.literal_eval``) when it is one,
    the string itself otherwise (``adam`` -> ``"adam"``, ``dict(a=1)`` -> ``"dict(a=1)"``).

    :param text: the value as typed
    :return: the parsed value
    """
    try:
        return ast.literal_eval(text)
    except (ValueError, SyntaxError, TypeError, MemoryError, RecursionError):
        return text


def parse_hyperparams_overrides(items: Sequence[str]) -> dict[str, Any]:
    """
    Parse ``key=value`` items (as given to ``--hyperparams``), values with :func:`parse_value`.
    Only the first ``=`` separates key and value. Later items win over earlier ones.

    :param items: the ``key=value`` strings
    :return: the overrides, as a dict
    :raises ValueError: for an item without ``=`` or whose key is not a valid identifier
    """
    overrides: dict[str, Any] = {}
    for item in items:
        key, sep, value = item.partition("=")
        key = key.strip()
        if not sep:
            raise ValueError(f"expected key=value, got {item!r}")
        if not key.isidentifier():
            raise ValueError(f"invalid hyperparameter name {key!r} in {item!r}")
        overrides[key] = parse_value(value)
    return overrides


class StoreKeyValues(argparse.Action):
    """``argparse`` action storing ``key=value ...`` items as a dict (see :func:`parse_hyperparams_overrides`)."""

    def __call__(
        self,
        parser: argparse.ArgumentParser,
        namespace: argparse.Namespace,
        values: str | Sequence[Any] | None,
        option_string: str | None = None,
    ) -> None:
        items = [values] if isinstance(values, str) else list(values or [])
        try:
            parsed = parse_hyperparams_overrides(items)
        except ValueError as e:
            raise argparse.ArgumentError(self, str(e)) from e
        # Repeated options accumulate, later values win
        current = getattr(namespace, self.dest, None) or {}
        setattr(namespace, self.dest, {**current, **parsed})


def default_hyperparams_file() -> Path:
    """
    Where ``hyperparams/trpo_replay.yml`` is: next to the package folder (the repository root for an
    editable install or a checkout), else under the current directory.

    :return: the first candidate that exists, or the first candidate when none does
    """
    candidates = [
        Path(__file__).resolve().parent.parent / "hyperparams" / HYPERPARAMS_FILE_NAME,
        Path.cwd() / "hyperparams" / HYPERPARAMS_FILE_NAME,
    ]
    for candidate in candidates:
        if candidate.is_file():
            return candidate
    return candidates[0]


def load_hyperparams_file(path: str | os.PathLike[str]) -> dict[str, dict[str, Any]]:
    """
    Load an RL-Zoo style hyperparameter file: a mapping from environment id to a mapping of
    hyperparameters (anchors and merge keys allowed).

    :param path: the YAML file
    :return: the entries, by environment id
    :raises CLIError: when the file is missing, is not valid YAML or does not have that shape
    """
    path = Path(path)
    if not path.is_file():
        raise CLIError(f"hyperparameter file not found: {path}")
    try:
        with path.open() as file:
            content = yaml.safe_load(file)
    except yaml.YAMLError as e:
        raise CLIError(f"could not parse {path}: {e}") from e
    if content is None:
        content = {}
    if not isinstance(content, dict):
        raise CLIError(f"{path} must map environment ids to hyperparameters, got a {type(content).__name__}")
    entries: dict[str, dict[str, Any]] = {}
    for env_id, entry in content.items():
        if entry is None:
            entry = {}
        if not isinstance(entry, dict):
            raise CLIError(f"{path}: the entry of {env_id!r} must be a mapping, got {entry!r}")
        entries[str(env_id)] = dict(entry)
    return entries


def get_env_hyperparams(entries: dict[str, dict[str, Any]], env_id: str, path: str | os.PathLike[str]) -> dict[str, Any]:
    """
    The entry of one environment id.

    :param entries: all entries of the file (see :func:`load_hyperparams_file`)
    :param env_id: the environment id
    :param path: the file they come from (for the error message)
    :return: a copy of the entry
    :raises CLIError: listing the known ids, when there is no entry for ``env_id``
    """
    if env_id not in entries:
        known = ", ".join(sorted(entries)) or "(none)"
        raise CLIError(f"no hyperparameters for environment {env_id!r} in {path}. Known environment ids: {known}")
    return dict(entries[env_id])


def prepare_hyperparams(
    entry: dict[str, Any],
    overrides: dict[str, Any] | None = None,
    n_timesteps: int | None = None,
    n_envs: int | None = None,
) -> dict[str, Any]:
    """
    Merge an entry with the command line: ``--hyperparams`` overrides the file, and
    ``--n-timesteps`` / ``--n-envs`` override both. The result is what gets saved as ``config.yml``.

    :param entry: the environment's entry of the hyperparameter file
    :param overrides: ``--hyperparams`` values
    :param n_timesteps: ``--n-timesteps`` (``None``: keep the file's)
    :param n_envs: ``--n-envs`` (``None``: keep the file's, default 1)
    :return: the merged hyperparameters, sorted by key, with ``n_timesteps``, ``policy`` and ``n_envs`` set
    :raises CLIError: when ``n_timesteps`` is given nowhere
    """
    hyperparams = {**entry, **(overrides or {})}
    if n_timesteps is not None:
        hyperparams["n_timesteps"] = n_timesteps
    if n_envs is not None:
        hyperparams["n_envs"] = n_envs
    hyperparams.setdefault("n_envs", 1)
    hyperparams.setdefault("policy", "MlpPolicy")
    if "n_timesteps" not in hyperparams:
        raise CLIError("n_timesteps is set neither in the hyperparameter file nor with --n-timesteps")
    return dict(sorted(hyperparams.items()))


def _as_positive_int(name: str, value: Any) -> int:
    """
    Convert ``1e6``-style numbers to ``int``, refusing anything that is not a positive integer.

    :param name: the hyperparameter's name (for the error message)
    :param value: its value
    :return: the value as an int
    :raises CLIError: when it is not a positive integer
    """
    try:
        as_int = int(value)
        ok = as_int == value and as_int > 0 and not isinstance(value, bool)
    except (TypeError, ValueError):
        ok = False
    if not ok:
        raise CLIError(f"{name} must be a positive integer, got {value!r}")
    return as_int


def eval_expression(name: str, expression: str) -> Any:
    """
    Evaluate a hyperparameter given as a Python expression (as the RL-Zoo does for
    ``policy_kwargs``), with only ``dict``, ``nn`` (``torch.nn``) and ``th`` (``torch``) in scope
    and no builtins.

    :param name: the hyperparameter's name (for the error message)
    :param expression: e.g. ``"dict(net_arch=dict(pi=[64, 64], vf=[64, 64]), activation_fn=nn.Tanh)"``
    :return: the value of the expression
    :raises CLIError: when it cannot be evaluated
    """
    import torch as th
    from torch import nn

    namespace: dict[str, Any] = {"__builtins__": {}, "dict": dict, "nn": nn, "th": th}
    try:
        return eval(expression, namespace)
    except Exception as e:
        raise CLIError(f"could not evaluate {name}={expression!r}: {type(e).__name__}: {e}") from e


def linear_schedule(name: str, value: str) -> Any:
    """
    RL-Zoo's schedule string ``lin_<initial>`` as the zoo's ``ExperimentManager`` reads it (a linear decay from
    ``<initial>`` to 0 over the training budget).

    :param name: the hyperparameter's name (for the error message)
    :param value: the string
    :return: ``rl_zoo3.utils.SimpleLinearSchedule(initial)``
    :raises CLIError: for any other string
    """
    from rl_zoo3.utils import SimpleLinearSchedule

    schedule, _, initial = value.partition("_")
    try:
        initial_value = float(initial)
    except ValueError:
        initial_value = float("nan")
    if schedule != "lin" or not initial_value > 0:
        raise CLIError(f"{name}={value!r}: a schedule string must be lin_<initial value > 0> (as RL-Zoo's), e.g. lin_1e-2")
    return SimpleLinearSchedule(initial_value)


def split_hyperparams(hyperparams: dict[str, Any]) -> TrainConfig:
    """
    Take the zoo keys out of merged hyperparameters and evaluate string expressions;
    what is left are ``TRPOReplay`` keyword arguments.

    :param hyperparams: the output of :func:`prepare_hyperparams`
    :return: the training configuration
    :raises CLIError: for unsupported zoo keys, reserved arguments or invalid values
    """
    algo_kwargs = dict(hyperparams)
    unsupported = sorted(set(algo_kwargs) & set(UNSUPPORTED_ZOO_KEYS))
    if unsupported:
        raise CLIError(
            f"RL-Zoo key(s) {', '.join(unsupported)} not supported by `train` "
            "(observations are normalised inside the policy: `normalize_observations` policy kwarg)"
        )
    reserved = sorted(set(algo_kwargs) & set(RESERVED_KWARGS))
    if reserved:
        raise CLIError(
            "hyperparameter(s) "
            + ", ".join(f"{key} (use {RESERVED_KWARGS[key]})" for key in reserved)
            + " cannot be set in the hyperparameter file or with --hyperparams"
        )
    n_timesteps = _as_positive_int("n_timesteps", algo_kwargs.pop("n_timesteps"))
    n_envs = _as_positive_int("n_envs", algo_kwargs.pop("n_envs", 1))
    policy = algo_kwargs.pop("policy", "MlpPolicy")
    for key in EVAL_KEYS:
        if isinstance(algo_kwargs.get(key), str):
            algo_kwargs[key] = eval_expression(key, algo_kwargs[key])
    if isinstance(algo_kwargs.get("learning_rate"), str):
        algo_kwargs["learning_rate"] = linear_schedule("learning_rate", algo_kwargs["learning_rate"])
    return TrainConfig(n_timesteps=n_timesteps, policy=policy, n_envs=n_envs, algo_kwargs=algo_kwargs)


def check_algo_kwargs(algo_class: type, algo_kwargs: dict[str, Any]) -> None:
    """
    Check that every keyword argument is a parameter of ``algo_class.__init__``, to report a typo
    in the hyperparameter file clearly instead of as a ``TypeError`` from deep inside.

    :param algo_class: the algorithm class
    :param algo_kwargs: the keyword arguments about to be passed
    :raises CLIError: listing the unknown names and the valid ones
    """
    parameters = inspect.signature(algo_class).parameters
    if any(p.kind is inspect.Parameter.VAR_KEYWORD for p in parameters.values()):
        return
    valid = {name for name in parameters if not name.startswith("_")} - {"policy"} - set(RESERVED_KWARGS)
    unknown = sorted(set(algo_kwargs) - valid)
    if unknown:
        raise CLIError(
            f"unknown {algo_class.__name__} argument(s): {', '.join(unknown)}. Valid ones: {', '.join(sorted(valid))}"
        )


# ---------------------------------------------------------------------------------------------
# Environments and run folders
# ---------------------------------------------------------------------------------------------


def env_name_for_paths(env_id: str) -> str:
    """
    Environment id as used in file names, as the RL-Zoo does (``huggingface_sb3.EnvironmentName``):
    ``/`` becomes ``-`` and a ``module:`` prefix is dropped.

    :param env_id: e.g. ``ALE/Pong-v5`` or ``my_package:MyEnv-v0``
    :return: e.g. ``ALE-Pong-v5`` or ``MyEnv-v0``
    """
    name = env_id.replace("/", "-")
    if ":" in name:
        name = name.split(":")[-1]
    return name


def check_env_id(env_id: str) -> None:
    """
    Check that Gymnasium knows an environment id (importing ``module`` first for ``module:EnvId``).

    :param env_id: the environment id
    :raises CLIError: with Gymnasium's explanation when it does not
    """
    import gymnasium as gym

    module, _, name = env_id.rpartition(":")
    if module:
        try:
            importlib.import_module(module)
        except ImportError as e:
            raise CLIError(f"could not import {module!r} to register {env_id!r}: {e}") from e
    try:
        gym.spec(name)
    except gym.error.Error as e:
        raise CLIError(f"unknown Gymnasium environment {env_id!r}: {e}") from e


def get_latest_run_id(log_path: str | os.PathLike[str], env_name: str) -> int:
    """
    Greatest ``N`` among the ``{env_name}_{N}`` folders of ``log_path`` (0 when there is none),
    as ``rl_zoo3.utils.get_latest_run_id``.

    :param log_path: the algorithm's log folder (``logs/trpo_replay``)
    :param env_name: the environment name (see :func:`env_name_for_paths`)
    :return: the latest run id
    """
    log_path = Path(log_path)
    if not log_path.is_dir():
        return 0
    pattern = re.compile(re.escape(env_name) + r"_(\d+)")
    run_ids = [int(match.group(1)) for path in log_path.iterdir() if (match := pattern.fullmatch(path.name)) and path.is_dir()]
    return max(run_ids, default=0)


def create_run_dir(log_path: str | os.PathLike[str], env_name: str) -> Path:
    """
    Create ``{log_path}/{env_name}_{N}`` with ``N`` the next free run id (latest + 1), safe against
    another run creating the same folder at the same time.

    :param log_path: the algorithm's log folder (``logs/trpo_replay``)
    :param env_name: the environment name (see :func:`env_name_for_paths`)
    :return: the new, empty folder
    """
    log_path = Path(log_path)
    log_path.mkdir(parents=True, exist_ok=True)
    run_id = get_latest_run_id(log_path, env_name) + 1
    while True:
        run_dir = log_path / f"{env_name}_{run_id}"
        try:
            run_dir.mkdir()
            return run_dir
        except FileExistsError:
            run_id += 1


def _yaml_safe(value: Any) -> Any:
    """
    Make a value representable by ``yaml.safe_dump`` (tuples become lists, paths strings).

    :param value: any value
    :return: the converted value
    """
    if isinstance(value, dict):
        return {str(key): _yaml_safe(item) for key, item in value.items()}
    if isinstance(value, list | tuple | set):
        return [_yaml_safe(item) for item in value]
    if value is None or isinstance(value, bool | int | float | str):
        return value
    return str(value)


def save_run_config(params_dir: Path, hyperparams: dict[str, Any], args: argparse.Namespace) -> dict[str, Path]:
    """
    Save ``config.yml`` (hyperparameters), ``args.yml`` (command line arguments, plus ``algo``) and
    ``command.txt`` in the run's parameter folder, like the RL-Zoo.

    :param params_dir: ``{run_dir}/{env_name}``
    :param hyperparams: the merged hyperparameters (see :func:`prepare_hyperparams`)
    :param args: the parsed command line
    :return: the written files, by kind
    """
    params_dir.mkdir(parents=True, exist_ok=True)
    config_path = params_dir / "config.yml"
    args_path = params_dir / "args.yml"
    command_path = params_dir / "command.txt"
    with config_path.open("w") as file:
        yaml.safe_dump(_yaml_safe(hyperparams), file, sort_keys=True)
    saved_args = {key: value for key, value in vars(args).items() if not key.startswith("_")}
    saved_args["algo"] = ALGO_NAME
    with args_path.open("w") as file:
        yaml.safe_dump(_yaml_safe(saved_args), file, sort_keys=True)
    command_path.write_text(" ".join(getattr(sys, "orig_argv", sys.argv)) + "\n")
    return {"config": config_path, "args": args_path, "command": command_path}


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
    except CLIError as e:
        print(f"{parser.prog} {args.command}: error: {e}", file=sys.stderr)
        return 2
