"""
Model and buffer files of TRPOReplay: crash-safe writes, a clear error for a missing, truncated, corrupt or foreign
file before SB3 reads it, and what a file saved by an older version needs to load as it was trained: the paper's
value of an option that did not exist yet, the options retired in 0.2.0 (:mod:`sb3_trpo_replay.retired`), and the
defaults that moved into the policy's and K-FAC's signatures after 0.2.0.
"""

import copy
import io
import json
import pathlib
import zipfile
from collections.abc import Callable
from typing import Any

from gymnasium import spaces
from stable_baselines3.common.save_util import json_to_data, load_from_pkl, save_to_pkl

from sb3_trpo_replay.atomic import atomic_path
from sb3_trpo_replay.buffers import MultiPolicyRolloutBuffer
from sb3_trpo_replay.retired import RETIRED_OPTIONS, RETIRED_VALUES, drop_retired

#: Attributes whose constructor default is not the paper's value: a model file saved without one (before the
#: option existed) was trained with the paper's value.
CHANGED_ATTRIBUTES = ("importance_weighting", "advantage_estimator", "scale_rewards", "kfac_kwargs")
#: Saved with every model since the defaults live in the signatures. A file without it comes from 0.2.0 or earlier,
#: whose policy and K-FAC signatures held the paper's values (TRPOReplay injected the corrections into the kwargs,
#: so such a file omits one only where it was trained with the paper's value).
DEFAULTS_VERSION = 1
#: The policy settings whose signature default was the paper's value until 0.2.0
POLICY_DEFAULTS_MOVED = ("std_parametrization", "state_dependent_std", "std_init")


def load_arguments(
    saved: dict[str, Any],
    paper_kwargs: dict[str, Any],
    where: str,
    custom_objects: dict[str, Any] | None,
    kwargs: dict[str, Any],
) -> tuple[dict[str, Any] | None, dict[str, Any]]:
    """
    The ``custom_objects`` and keyword arguments for SB3's ``load()`` with which a model file loads as it was trained.

    :param saved: the file's attributes (:func:`read_model_data`, with ``custom_objects`` in place)
    :param paper_kwargs: the paper's recipe (``PAPER_KWARGS``), the values of what an older file omits
    :param where: the start of the error message for a retired option at a value other than its neutral one
    :param custom_objects: the user's ``custom_objects`` (they win: what they name is not filled in)
    :param kwargs: the user's keyword arguments of ``load()`` (they win)
    """
    kwargs = dict(kwargs)
    custom = custom_objects or {}
    for key in CHANGED_ATTRIBUTES:
        if key not in saved:
            kwargs.setdefault(key, copy.deepcopy(paper_kwargs[key]))
    retired = {key: saved[key] for key in (*RETIRED_OPTIONS, *RETIRED_VALUES, "policy_kwargs") if key in saved}
    policy_kwargs = drop_retired(retired, where).get("policy_kwargs")
    if "_defaults_version" not in saved:
        if isinstance(saved.get("action_space"), spaces.Box) and "policy_kwargs" not in custom:
            # (the std settings act on Gaussian policies only: a discrete policy's file is left as it was)
            paper_policy = {key: paper_kwargs["policy_kwargs"][key] for key in POLICY_DEFAULTS_MOVED}
            policy_kwargs = {**paper_policy, **(policy_kwargs or {})}
            if isinstance(kwargs.get("policy_kwargs"), dict):  # SB3 checks them against the file's, as filled in
                kwargs["policy_kwargs"] = {**paper_policy, **kwargs["policy_kwargs"]}
        saved_kfac = saved.get("kfac_kwargs")
        if isinstance(saved_kfac, dict) and "kl_clip" not in saved_kfac and "kfac_kwargs" not in custom:
            kwargs.setdefault("kfac_kwargs", {**saved_kfac, "kl_clip": paper_kwargs["kfac_kwargs"]["kl_clip"]})
    if policy_kwargs != retired.get("policy_kwargs"):
        custom_objects = {"policy_kwargs": policy_kwargs, **custom}
    return custom_objects, kwargs


def read_model_data(
    source: str | pathlib.Path | io.BufferedIOBase, custom_objects: dict[str, Any] | None = None
) -> dict[str, Any] | None:
    """
    Fail clearly, before SB3 does obscurely, on a missing, truncated, corrupt or foreign model file; return the
    attributes its ``data`` member holds, deserialised as SB3 does, with ``custom_objects`` in place of the entries
    they name (``None`` where that is not a JSON object). A stream is read from its start and left there.
    """
    if isinstance(source, io.BufferedIOBase):
        source.seek(0)
        archive_source: Any = source
    else:
        file = pathlib.Path(source)
        if not file.exists() and file.suffix == "":
            file = file.with_suffix(".zip")  # as SB3's load_from_zip_file does
        if not file.is_file():
            raise FileNotFoundError(f"No model file at {source!s}")
        archive_source = file
    try:
        with zipfile.ZipFile(archive_source) as archive:
            corrupt_member = archive.testzip()
            names = archive.namelist()
            data = archive.read("data") if "data" in names and corrupt_member is None else b""
    except (zipfile.BadZipFile, EOFError, OSError) as error:
        raise ValueError(
            f"Cannot load {source!s}: not a complete model zip file (truncated, corrupt or foreign?): {error}"
        ) from error
    finally:
        if isinstance(source, io.BufferedIOBase):
            source.seek(0)
    if corrupt_member is not None:
        raise ValueError(
            f"Cannot load {source!s}: its member {corrupt_member!r} is corrupt (truncated, corrupt or foreign file?)"
        )
    if "data" not in names:
        raise ValueError(
            f"Cannot load {source!s}: not a complete model saved by Stable-Baselines3 (truncated, corrupt or foreign "
            f"file?): it has no 'data' entry, only {names[:5]}"
        )
    try:
        attributes = json.loads(data)
    except ValueError:
        return None
    if not isinstance(attributes, dict):
        return None
    return json_to_data(data.decode(), custom_objects)


def save_atomically(save: Callable[[Any], None], path: str | pathlib.Path | io.BufferedIOBase, suffix: str) -> None:
    """
    ``save(path)``, crash-safe: a path (``suffix`` added where it has none, as SB3 does) is written under a temporary
    name and renamed when complete, so a process killed while saving leaves the previous file intact.
    """
    if isinstance(path, io.BufferedIOBase):
        save(path)
        return
    target = pathlib.Path(path)
    if target.suffix == "":
        target = target.with_suffix(suffix)
    with atomic_path(target) as tmp:
        save(tmp)


def save_buffer(buffer: MultiPolicyRolloutBuffer, path: str | pathlib.Path, verbose: int) -> None:
    """The multi-policy buffer pickled as SB3 pickles a replay buffer, crash-safe (``.pkl`` added without suffix)."""
    save_atomically(lambda file: save_to_pkl(file, buffer, verbose), path, ".pkl")


def load_buffer(path: str | pathlib.Path, expected: tuple[Any, ...], verbose: int) -> MultiPolicyRolloutBuffer:
    """
    A buffer saved by :func:`save_buffer`, checked against the model's ``expected`` (n_steps, n_envs,
    replay_segments, observation space, action space).
    """
    buffer = load_from_pkl(path, verbose)
    if not isinstance(buffer, MultiPolicyRolloutBuffer):
        raise TypeError(f"{path!s} holds a {type(buffer).__name__}, not a MultiPolicyRolloutBuffer")
    found = (buffer.buffer_size, buffer.n_envs, buffer.replay_segments, buffer.observation_space, buffer.action_space)
    if found != expected:
        raise ValueError(
            f"The buffer in {path!s} does not fit this model: (n_steps, n_envs, replay_segments, observation space, "
            f"action space) are {found}, the model's are {expected}"
        )
    return buffer
