"""
Hyper-parameter files of the RL-Zoo format (``hyperparams/trpo_replay.yml``, the benchmark's suite file) and the
values in them: the algorithm's zoo name, loading and looking up entries, Python expressions (``policy_kwargs``),
``1e6``-style integers, schedule strings and variant overrides.

Light on purpose: torch and the zoo are imported only by the functions that need them, so that the command
line's ``--help`` stays fast. Errors in a file or a value are :class:`ConfigError` (the command line reports them
without a traceback, exit status 2).
"""

from __future__ import annotations

import copy
import inspect
import math
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

__all__ = [
    "ALGO_NAME",
    "DICT_KWARGS",
    "HYPERPARAMS_FILE_NAME",
    "ConfigError",
    "TrainConfig",
    "as_int",
    "check_algo_kwargs",
    "default_hyperparams_file",
    "eval_expression",
    "get_env_hyperparams",
    "linear_schedule",
    "load_hyperparams_file",
    "merge_overrides",
    "prepare_hyperparams",
    "split_hyperparams",
]

#: The algorithm's name in the zoo: ``--algo``, ``logs/<name>/``, ``hyperparams/<name>.yml``
ALGO_NAME = "trpo_replay"
#: Name of the hyperparameter file under ``hyperparams/``
HYPERPARAMS_FILE_NAME = f"{ALGO_NAME}.yml"

#: Keys of an RL-Zoo entry that are not ``TRPOReplay`` arguments
ZOO_KEYS = ("n_timesteps", "policy", "n_envs")
#: Keys whose string values are Python expressions, evaluated like the zoo evaluates ``policy_kwargs``
EVAL_KEYS = ("policy_kwargs", "kfac_kwargs")
#: RL-Zoo keys that :func:`split_hyperparams` does not implement
UNSUPPORTED_ZOO_KEYS = (
    "normalize",
    "normalize_kwargs",
    "env_wrapper",
    "vec_env_wrapper",
    "frame_stack",
    "callback",
)
#: ``TRPOReplay`` arguments that are set by the run (command line, suite), not by the YAML file
RESERVED_KWARGS = {
    "env": "the --env option",
    "seed": "the --seed option",
    "verbose": "the -v/--verbose option",
    "device": "the --device option",
    "tensorboard_log": "the --tensorboard-log option",
}
#: Hyper-parameters given as dicts (or as Python expressions in strings) that variants merge into, key by key
DICT_KWARGS = ("policy_kwargs", "kfac_kwargs", "env_kwargs", "normalize_kwargs", "replay_buffer_kwargs")


class ConfigError(ValueError):
    """A mistake in a hyper-parameter or suite file, or in a value given for one: reported without traceback."""


@dataclass
class TrainConfig:
    """
    What a run takes out of a hyperparameter entry.

    :param n_timesteps: total number of environment steps
    :param policy: policy name or class, passed to ``TRPOReplay``
    :param n_envs: number of environment copies in the ``VecEnv``
    :param algo_kwargs: keyword arguments of ``TRPOReplay`` (string expressions already evaluated)
    """

    n_timesteps: int
    policy: Any
    n_envs: int
    algo_kwargs: dict[str, Any] = field(default_factory=dict)


def as_int(name: str, value: Any, minimum: int = 1) -> int:
    """
    Convert ``1e6``-style numbers (and strings such as ``"1e6"``) to ``int``, refusing booleans, fractions and
    values below ``minimum``.

    :param name: the value's name (for the error message)
    :param value: the value
    :param minimum: the smallest value allowed
    :return: the value as an ``int``
    :raises ConfigError: when it is not an integer of at least ``minimum``
    """
    try:
        number = float(value) if isinstance(value, str) else value
        as_integer = int(number)
        ok = not isinstance(value, bool) and math.isfinite(float(number)) and as_integer == number and as_integer >= minimum
    except (TypeError, ValueError, OverflowError):
        ok = False
    if not ok:
        raise ConfigError(f"{name} must be an integer >= {minimum}, got {value!r}")
    return as_integer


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
    :raises ConfigError: when the file is missing, is not valid YAML or does not have that shape
    """
    path = Path(path)
    if not path.is_file():
        raise ConfigError(f"hyperparameter file not found: {path}")
    try:
        with path.open() as file:
            content = yaml.safe_load(file)
    except yaml.YAMLError as e:
        raise ConfigError(f"could not parse {path}: {e}") from e
    if content is None:
        content = {}
    if not isinstance(content, dict):
        raise ConfigError(f"{path} must map environment ids to hyperparameters, got a {type(content).__name__}")
    entries: dict[str, dict[str, Any]] = {}
    for env_id, entry in content.items():
        if entry is None:
            entry = {}
        if not isinstance(entry, dict):
            raise ConfigError(f"{path}: the entry of {env_id!r} must be a mapping, got {entry!r}")
        entries[str(env_id)] = dict(entry)
    return entries


def get_env_hyperparams(entries: dict[str, dict[str, Any]], env_id: str, path: str | os.PathLike[str]) -> dict[str, Any]:
    """
    The entry of one environment id.

    :param entries: all entries of the file (see :func:`load_hyperparams_file`)
    :param env_id: the environment id
    :param path: the file they come from (for the error message)
    :return: a copy of the entry
    :raises ConfigError: listing the known ids, when there is no entry for ``env_id``
    """
    if env_id not in entries:
        known = ", ".join(sorted(entries)) or "(none)"
        raise ConfigError(f"no hyperparameters for environment {env_id!r} in {path}. Known environment ids: {known}")
    return dict(entries[env_id])


def prepare_hyperparams(
    entry: dict[str, Any],
    overrides: dict[str, Any] | None = None,
    n_timesteps: int | None = None,
    n_envs: int | None = None,
) -> dict[str, Any]:
    """
    Merge an entry with a run's settings: ``overrides`` replace the file's values, and ``n_timesteps`` /
    ``n_envs`` replace both.

    :param entry: the environment's entry of the hyperparameter file
    :param overrides: values replacing the entry's
    :param n_timesteps: the budget (``None``: keep the file's)
    :param n_envs: the number of envs (``None``: keep the file's, default 1)
    :return: the merged hyperparameters, sorted by key, with ``n_timesteps``, ``policy`` and ``n_envs`` set
    :raises ConfigError: when ``n_timesteps`` is given nowhere
    """
    hyperparams = {**entry, **(overrides or {})}
    if n_timesteps is not None:
        hyperparams["n_timesteps"] = n_timesteps
    if n_envs is not None:
        hyperparams["n_envs"] = n_envs
    hyperparams.setdefault("n_envs", 1)
    hyperparams.setdefault("policy", "MlpPolicy")
    if "n_timesteps" not in hyperparams:
        raise ConfigError("n_timesteps is set neither in the hyperparameter file nor with --n-timesteps")
    return dict(sorted(hyperparams.items()))


def eval_expression(name: str, expression: str) -> Any:
    """
    Evaluate a hyperparameter given as a Python expression (as the RL-Zoo does for
    ``policy_kwargs``), with only ``dict``, ``nn`` (``torch.nn``) and ``th`` (``torch``) in scope
    and no builtins.

    :param name: the hyperparameter's name (for the error message)
    :param expression: e.g. ``"dict(net_arch=dict(pi=[64, 64], vf=[64, 64]), activation_fn=nn.Tanh)"``
    :return: the value of the expression
    :raises ConfigError: when it cannot be evaluated
    """
    import torch as th
    from torch import nn

    namespace: dict[str, Any] = {"__builtins__": {}, "dict": dict, "nn": nn, "th": th}
    try:
        return eval(expression, namespace)
    except Exception as e:
        raise ConfigError(f"could not evaluate {name}={expression!r}: {type(e).__name__}: {e}") from e


def linear_schedule(name: str, value: str) -> Any:
    """
    RL-Zoo's schedule string ``lin_<initial>`` as the zoo's ``ExperimentManager`` reads it (a linear decay from
    ``<initial>`` to 0 over the training budget).

    :param name: the hyperparameter's name (for the error message)
    :param value: the string
    :return: ``rl_zoo3.utils.SimpleLinearSchedule(initial)``
    :raises ConfigError: for any other string
    """
    from rl_zoo3.utils import SimpleLinearSchedule

    schedule, _, initial = value.partition("_")
    try:
        initial_value = float(initial)
    except ValueError:
        initial_value = float("nan")
    if schedule != "lin" or not initial_value > 0:
        raise ConfigError(f"{name}={value!r}: a schedule string must be lin_<initial value > 0> (as RL-Zoo's), e.g. lin_1e-2")
    return SimpleLinearSchedule(initial_value)


def split_hyperparams(hyperparams: dict[str, Any]) -> TrainConfig:
    """
    Take the zoo keys out of merged hyperparameters and evaluate string expressions and schedule strings;
    what is left are ``TRPOReplay`` keyword arguments.

    :param hyperparams: the output of :func:`prepare_hyperparams`
    :return: the training configuration
    :raises ConfigError: for unsupported zoo keys, reserved arguments or invalid values
    """
    algo_kwargs = dict(hyperparams)
    unsupported = sorted(set(algo_kwargs) & set(UNSUPPORTED_ZOO_KEYS))
    if unsupported:
        raise ConfigError(
            f"RL-Zoo key(s) {', '.join(unsupported)} not supported for {ALGO_NAME} runs of the benchmark "
            "(observations are normalised inside the policy: `normalize_observations` policy kwarg)"
        )
    reserved = sorted(set(algo_kwargs) & set(RESERVED_KWARGS))
    if reserved:
        raise ConfigError(
            "hyperparameter(s) "
            + ", ".join(f"{key} (use {RESERVED_KWARGS[key]})" for key in reserved)
            + " cannot be set in the hyperparameter file or with --hyperparams"
        )
    n_timesteps = as_int("n_timesteps", algo_kwargs.pop("n_timesteps"))
    n_envs = as_int("n_envs", algo_kwargs.pop("n_envs", 1))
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
    :raises ConfigError: listing the unknown names and the valid ones
    """
    parameters = inspect.signature(algo_class).parameters
    if any(p.kind is inspect.Parameter.VAR_KEYWORD for p in parameters.values()):
        return
    valid = {name for name in parameters if not name.startswith("_")} - {"policy"} - set(RESERVED_KWARGS)
    unknown = sorted(set(algo_kwargs) - valid)
    if unknown:
        raise ConfigError(
            f"unknown {algo_class.__name__} argument(s): {', '.join(unknown)}. Valid ones: {', '.join(sorted(valid))}"
        )


def merge_overrides(base: dict[str, Any], overrides: dict[str, Any]) -> dict[str, Any]:
    """
    Apply a variant's hyper-parameters to an entry. Dict-valued keyword arguments (``policy_kwargs``, ...) are
    merged key by key, so that ``{policy_kwargs: {state_dependent_std: false}}`` keeps the entry's network;
    an entry's string expression (``"dict(net_arch=...)"``) is evaluated first (as RL-Zoo and ``train`` do).

    :param base: the entry (not modified)
    :param overrides: the variant's values
    :return: the merged hyper-parameters
    """
    merged = copy.deepcopy(base)
    for key, value in overrides.items():
        if key in DICT_KWARGS and isinstance(value, dict) and key in merged and merged[key] is not None:
            current = merged[key]
            if isinstance(current, str):
                current = eval_expression(key, current)
            if isinstance(current, dict):
                merged[key] = {**current, **copy.deepcopy(value)}
                continue
        merged[key] = copy.deepcopy(value)
    return merged
