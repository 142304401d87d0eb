"""
Hyper-parameter files of the RL-Zoo format (``hyperparams/trpo_replay.yml``, the benchmark's suite file): loading
and looking up entries, Python expressions (``policy_kwargs``), ``1e6``-style integers and variant overrides.

Light on purpose (torch is imported only where needed) so that the command line's ``--help`` stays fast; errors
are :class:`ConfigError`, which the command line reports without a traceback.
"""

from __future__ import annotations

import copy
import importlib.resources
import math
import os
from pathlib import Path
from typing import Any

import yaml

#: The algorithm's name in the zoo: ``--algo``, ``logs/<name>/``, ``hyperparams/<name>.yml``
ALGO_NAME = "trpo_replay"
HYPERPARAMS_FILE_NAME = f"{ALGO_NAME}.yml"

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
#: Hyper-parameters given as dicts (or as Python expressions in strings) that variants merge into, key by key
DICT_KWARGS = ("policy_kwargs", "kfac_kwargs", "env_kwargs", "normalize_kwargs", "replay_buffer_kwargs")


class ConfigError(ValueError):
    """A mistake in a hyper-parameter or suite file, or in a value given for one: reported without traceback."""


def as_int(name: str, value: Any, minimum: int = 1) -> int:
    """``value`` (``1e6``, ``"1e6"``, ``1000000``) as an ``int`` of at least ``minimum``, else a :class:`ConfigError`."""
    try:
        number = float(value) if isinstance(value, str) else value
        as_integer = int(number)
        ok = not isinstance(value, bool) and math.isfinite(float(number)) and as_integer == number and as_integer >= minimum
    except (TypeError, ValueError, OverflowError):
        ok = False
    if not ok:
        raise ConfigError(f"{name} must be an integer >= {minimum}, got {value!r}")
    return as_integer


def data_file(name: str) -> Path:
    """
    A file of the ``hyperparams/`` folder: a clone's own (``hyperparams/`` next to the package folder, the place to
    edit them), else the copy an installed wheel ships as package data (``sb3_trpo_replay/data/``).
    """
    clone = Path(__file__).resolve().parent.parent / "hyperparams" / name
    if clone.is_file():
        return clone
    packaged = Path(str(importlib.resources.files("sb3_trpo_replay") / "data" / name))
    return packaged if packaged.is_file() else clone


def default_hyperparams_file() -> Path:
    """TRPOReplay's RL-Zoo hyper-parameter file, ``hyperparams/trpo_replay.yml`` (see :func:`data_file`)."""
    return data_file(HYPERPARAMS_FILE_NAME)


def load_hyperparams_file(path: str | os.PathLike[str]) -> dict[str, dict[str, Any]]:
    """The entries (environment id -> hyperparameters) of an RL-Zoo style hyperparameter file."""
    path = Path(path)
    if not path.is_file():
        raise ConfigError(f"hyperparameter file not found: {path}")
    try:
        with path.open() as file:
            content = yaml.safe_load(file)
    except yaml.YAMLError as e:
        raise ConfigError(f"could not parse {path}: {e}") from e
    if not isinstance(content, dict | None):
        raise ConfigError(f"{path} must map environment ids to hyperparameters, got a {type(content).__name__}")
    entries: dict[str, dict[str, Any]] = {}
    for env_id, entry in (content or {}).items():
        if not isinstance(entry, dict | None):
            raise ConfigError(f"{path}: the entry of {env_id!r} must be a mapping, got {entry!r}")
        entries[str(env_id)] = dict(entry or {})
    return entries


def get_env_hyperparams(entries: dict[str, dict[str, Any]], env_id: str, path: str | os.PathLike[str]) -> dict[str, Any]:
    """A copy of the entry of ``env_id`` in ``entries`` (read from ``path``); the error lists the known ids."""
    if env_id not in entries:
        known = ", ".join(sorted(entries)) or "(none)"
        raise ConfigError(f"no hyperparameters for environment {env_id!r} in {path}. Known environment ids: {known}")
    return dict(entries[env_id])


def eval_expression(name: str, expression: str) -> Any:
    """
    Evaluate a hyperparameter written as a Python expression, as RL-Zoo does, with only ``dict``, ``nn``, ``th``,
    ``np``, ``RMSpropTFLike`` (RL-Zoo's a2c.yml names it) and ``__import__`` (``__import__('pkg.module',
    fromlist=['Cls']).Cls`` names a class, as the MinAtar entries do).
    """
    import numpy as np
    import torch as th
    from stable_baselines3.common.sb2_compat.rmsprop_tf_like import RMSpropTFLike
    from torch import nn

    namespace: dict[str, Any] = {"__builtins__": {"__import__": __import__}, "dict": dict, "nn": nn, "th": th, "np": np}
    namespace["RMSpropTFLike"] = RMSpropTFLike
    try:
        return eval(expression, namespace)
    except Exception as e:
        raise ConfigError(f"could not evaluate {name}={expression!r}: {type(e).__name__}: {e}") from e


def merge_overrides(base: dict[str, Any], overrides: dict[str, Any]) -> dict[str, Any]:
    """
    A copy of ``base`` with a variant's hyper-parameters applied; :data:`DICT_KWARGS` are merged key by key (an
    entry's string expression is evaluated first), so that ``{policy_kwargs: {state_dependent_std: false}}`` keeps the network.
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
