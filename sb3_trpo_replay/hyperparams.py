"""
Hyper-parameter files of the RL-Zoo format (``hyperparams/trpo_replay.yml``, the benchmark's suite file) and the
values in them: the algorithm's zoo name, loading and looking up entries, Python expressions (``policy_kwargs``),
``1e6``-style integers and variant overrides. What an entry means (schedules, ``normalize``, wrappers, ...) is
RL-Zoo's ``ExperimentManager``'s business: ``train`` and the benchmark build every agent with it.

Light on purpose: torch and the zoo are imported only by the functions that need them, so that the command
line's ``--help`` stays fast. Errors in a file or a value are :class:`ConfigError` (the command line reports them
without a traceback, exit status 2).
"""

from __future__ import annotations

import copy
import math
import os
from pathlib import Path
from typing import Any

import yaml

__all__ = [
    "ALGO_NAME",
    "DICT_KWARGS",
    "HYPERPARAMS_FILE_NAME",
    "ConfigError",
    "as_int",
    "default_hyperparams_file",
    "eval_expression",
    "get_env_hyperparams",
    "load_hyperparams_file",
    "merge_overrides",
]

#: The algorithm's name in the zoo: ``--algo``, ``logs/<name>/``, ``hyperparams/<name>.yml``
ALGO_NAME = "trpo_replay"
#: Name of the hyperparameter file under ``hyperparams/``
HYPERPARAMS_FILE_NAME = f"{ALGO_NAME}.yml"

#: Hyper-parameters given as dicts (or as Python expressions in strings) that variants merge into, key by key
#: Keys of an RL-Zoo entry that the zoo itself uses (the rest are keyword arguments of the algorithm)
ZOO_ENTRY_KEYS = (
    "n_timesteps",
    "policy",
    "n_envs",
    "normalize",
    "frame_stack",
    "env_wrapper",
    "vec_env_wrapper",
    "callback",
    "monitor_kwargs",
    "env_kwargs",
)
DICT_KWARGS = ("policy_kwargs", "kfac_kwargs", "env_kwargs", "normalize_kwargs", "replay_buffer_kwargs")


class ConfigError(ValueError):
    """A mistake in a hyper-parameter or suite file, or in a value given for one: reported without traceback."""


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


def eval_expression(name: str, expression: str) -> Any:
    """
    Evaluate a hyperparameter given as a Python expression (as the RL-Zoo does for
    ``policy_kwargs``), with only ``dict``, ``nn`` (``torch.nn``) and ``th`` (``torch``) in scope
    and no builtin but ``__import__`` (``__import__('pkg.module', fromlist=['Cls']).Cls`` names a class of
    another module, as the MinAtar entries do).

    :param name: the hyperparameter's name (for the error message)
    :param expression: e.g. ``"dict(net_arch=dict(pi=[64, 64], vf=[64, 64]), activation_fn=nn.Tanh)"``
    :return: the value of the expression
    :raises ConfigError: when it cannot be evaluated
    """
    import torch as th
    from torch import nn

    namespace: dict[str, Any] = {"__builtins__": {"__import__": __import__}, "dict": dict, "nn": nn, "th": th}
    try:
        return eval(expression, namespace)
    except Exception as e:
        raise ConfigError(f"could not evaluate {name}={expression!r}: {type(e).__name__}: {e}") from e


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
