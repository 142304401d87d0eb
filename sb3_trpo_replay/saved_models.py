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
from collections.abc import Callable, Iterable
from typing import Any, ClassVar, TypeVar

import torch as th
from gymnasium import spaces
from stable_baselines3.common.base_class import BaseAlgorithm
from stable_baselines3.common.save_util import json_to_data, load_from_pkl, save_to_pkl
from stable_baselines3.common.type_aliases import GymEnv

from sb3_trpo_replay.atomic import atomic_path
from sb3_trpo_replay.buffers import MultiPolicyRolloutBuffer
from sb3_trpo_replay.kfac import KFACOptimizer
from sb3_trpo_replay.retired import RETIRED_OPTIONS, RETIRED_VALUES, drop_retired

#: Attributes whose constructor default is not the paper's value: a model file saved without one (before the
#: option existed) was trained with the paper's value.
CHANGED_ATTRIBUTES = ("importance_weighting", "advantage_estimator", "scale_rewards", "kfac_kwargs")
#: Saved with every model since the defaults live in the signatures. A file without it comes from 0.2.0 or earlier,
#: whose policy and K-FAC signatures held the paper's values (TRPOReplay injected the corrections into the kwargs,
#: so such a file omits one only where it was trained with the paper's value). Version 2: K-FAC preconditions
#: convolutions by default (a file of version 1 or earlier that omits ``precondition_conv`` was trained without).
DEFAULTS_VERSION = 2
#: The policy settings whose signature default was the paper's value until 0.2.0
POLICY_DEFAULTS_MOVED = ("std_parametrization", "state_dependent_std", "std_init")
#: Constructor arguments until 0.2.0 that are keyword arguments of the buffer since (V-trace's truncations, 1 if not given)
MOVED_TO_BUFFER = ("vtrace_rho_bar", "vtrace_c_bar")
#: The ``custom_objects`` that RL-Zoo's enjoy and SB3's docs pass at 0 to load a model for prediction only
ZERO_PLACEHOLDERS = ("learning_rate", "lr_schedule", "clip_range")


SelfModelFiles = TypeVar("SelfModelFiles", bound="ModelFiles")


class ModelFiles(BaseAlgorithm):
    """
    TRPOReplay's files: ``save()`` and ``load()``, SB3's, crash-safe, with a clear error for a bad file and a file of
    an older version loading as it was trained (:func:`load_model`, with ``_paper_kwargs`` for what it omits), and
    the replay buffer's (SB3's off-policy names).
    """

    #: The values an older file that omits an option was trained with (``PAPER_KWARGS``)
    _paper_kwargs: ClassVar[dict[str, Any]]
    #: Whether :meth:`load_replay_buffer` gave the model a buffer that the next ``learn()`` keeps (not saved)
    _buffer_loaded: bool = False
    rollout_buffer: Any
    n_steps: int
    replay_segments: int
    actor_optimizer: th.optim.Optimizer

    def save(
        self,
        path: str | pathlib.Path | io.BufferedIOBase,
        exclude: Iterable[str] | None = None,
        include: Iterable[str] | None = None,
    ) -> None:
        """SB3's ``save()``, crash-safe: a process killed while saving leaves the previous file intact."""
        save_atomically(lambda file: super(ModelFiles, self).save(file, exclude=exclude, include=include), path, ".zip")

    @classmethod
    def load(  # type: ignore[override]
        cls: type[SelfModelFiles],
        path: str | pathlib.Path | io.BufferedIOBase,
        env: GymEnv | None = None,
        device: th.device | str = "auto",
        custom_objects: dict[str, Any] | None = None,
        print_system_info: bool = False,
        force_reset: bool = True,
        **kwargs: Any,
    ) -> SelfModelFiles:
        """
        SB3's ``load()`` for the files of every version (:func:`load_model`). SB3's zero placeholders in
        ``custom_objects`` (``learning_rate``, ``lr_schedule`` and ``clip_range`` at 0, for a model loaded to predict)
        are left out: TRPOReplay's rates must be positive, so the file's stay.
        """
        if custom_objects:
            custom_objects = {
                key: value for key, value in custom_objects.items() if not (key in ZERO_PLACEHOLDERS and _is_zero(value))
            }
        arguments = (env, device, custom_objects, print_system_info, force_reset, kwargs)
        return load_model(super().load, path, cls._paper_kwargs, *arguments)

    def set_parameters(
        self,
        load_path_or_dict: str | dict[str, th.Tensor],
        exact_match: bool = True,
        device: th.device | str = "auto",
    ) -> None:
        """
        SB3's, which also restores the saved optimiser's settings, K-FAC's ``initial_lr`` (the step size its clip
        uses) among them: that one is set back to this model's ``learning_rate``, as a new model has it.
        """
        super().set_parameters(load_path_or_dict, exact_match, device)
        for group in self.actor_optimizer.param_groups:
            if "initial_lr" in group:  # (state saved before it existed clips at the current rate, as then)
                group["initial_lr"] = float(self.lr_schedule(1.0))

    @property
    def replay_buffer(self) -> MultiPolicyRolloutBuffer:
        """The multi-policy buffer, under SB3's off-policy name (SB3's ``CheckpointCallback(save_replay_buffer=True)``)."""
        return self.rollout_buffer

    def save_replay_buffer(self, path: str | pathlib.Path) -> None:
        """
        Save the multi-policy buffer, crash-safe, so that a resumed run replays the same segments. ``.pkl`` is added
        to a path without suffix.
        """
        save_buffer(self.rollout_buffer, path, self.verbose)

    def load_replay_buffer(self, path: str | pathlib.Path) -> None:
        """Load a buffer saved by :meth:`save_replay_buffer`; it must fit this model's spaces and sizes."""
        expected = (self.n_steps, self.n_envs, self.replay_segments, self.observation_space, self.action_space)
        buffer = load_buffer(path, expected, self.verbose)
        buffer.device = self.device
        # (the V-trace truncations are the model's hyper-parameters: its own buffer's)
        buffer.vtrace_rho_bar, buffer.vtrace_c_bar = self.rollout_buffer.vtrace_rho_bar, self.rollout_buffer.vtrace_c_bar
        self.rollout_buffer = buffer
        self._buffer_loaded = True  # the next learn() replays it, also with reset_num_timesteps=True (`zoo train -i`)

    def _excluded_save_params(self) -> list[str]:
        return [*super()._excluded_save_params(), "_buffer_loaded"]


def _is_zero(value: Any) -> bool:
    """Whether a ``custom_objects`` value is a zero rate, a number or a schedule."""
    try:
        return float(value(1.0) if callable(value) else value) == 0.0
    except (TypeError, ValueError):
        return False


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
    kwargs = drop_retired(dict(kwargs), "load()")  # (a retired option given here fails as in the constructor)
    custom = custom_objects or {}
    if "kfac_kwargs" in kwargs and kwargs["kfac_kwargs"] is None:  # (as the constructor takes it: K-FAC's defaults)
        kwargs["kfac_kwargs"] = {}
    user_kfac = "kfac_kwargs" in kwargs or "kfac_kwargs" in custom  # (the user's K-FAC settings win as given)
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
    if saved.get("preconditioner", "kfac") != "kfac" and not user_kfac:
        # (an Adam file's K-FAC settings never acted: 0.2.0 saved its injected kl_clip, older files have none)
        kwargs["kfac_kwargs"] = {}
    # (convolutions: K-FAC's plain gradient until version 2)
    saved_kfac = kwargs.get("kfac_kwargs", saved.get("kfac_kwargs"))
    old_kfac = saved.get("_defaults_version", 0) < 2 and saved.get("preconditioner", "kfac") == "kfac"
    if old_kfac and not user_kfac and isinstance(saved_kfac, dict):
        kwargs["kfac_kwargs"] = {"precondition_conv": False, **saved_kfac}
    moved = {key: saved[key] for key in MOVED_TO_BUFFER if saved.get(key, 1.0) != 1.0}
    if moved and "rollout_buffer_kwargs" not in custom:
        kwargs.setdefault("rollout_buffer_kwargs", {**(saved.get("rollout_buffer_kwargs") or {}), **moved})
    if policy_kwargs != retired.get("policy_kwargs"):
        custom_objects = {"policy_kwargs": policy_kwargs, **custom}
    return custom_objects, kwargs


def load_model(
    load: Callable[..., Any],
    path: str | pathlib.Path | io.BufferedIOBase,
    paper_kwargs: dict[str, Any],
    env: Any,
    device: Any,
    custom_objects: dict[str, Any] | None,
    print_system_info: bool,
    force_reset: bool,
    kwargs: dict[str, Any],
) -> Any:
    """
    SB3's ``load()`` (``load``, the base class's) with a clear error for a truncated, corrupt or foreign file. A file
    saved before an option whose default is no longer the paper's existed loads with the paper's value of it (what
    it was trained with), and so does a file of 0.2.0 or earlier for the policy's std settings and K-FAC's
    ``kl_clip`` it omits; its V-trace truncations become the buffer's. ``kfac_kwargs`` given here set the K-FAC
    step's settings (not only the attribute: SB3 restores the saved optimiser's). A file saved with an option
    retired in 0.2.0 (:mod:`sb3_trpo_replay.retired`) loads if the option was at its neutral value, and fails with
    a message naming the git tag that has it otherwise.
    """
    if isinstance(path, io.BufferedIOBase) and not path.seekable():
        path = io.BytesIO(path.read())  # read once, checked and loaded from memory
    given_kfac = kwargs.get("kfac_kwargs")
    saved = read_model_data(path, custom_objects)
    if saved is not None:
        custom_objects, kwargs = load_arguments(saved, paper_kwargs, f"Cannot load {path!s}", custom_objects, kwargs)
    try:
        model = load(path, env, device, custom_objects, print_system_info, force_reset, **kwargs)
    except TypeError as error:
        if "TRPOReplayPolicy" in str(error):
            raise ValueError(f"Cannot load {path!s} as TRPOReplay: it was saved by another algorithm ({error})") from error
        raise
    for key in (*RETIRED_OPTIONS, *MOVED_TO_BUFFER):
        model.__dict__.pop(key, None)
    model._defaults_version = DEFAULTS_VERSION  # (what depended on the file's version is filled in above)
    if isinstance(given_kfac, dict) and isinstance(model.actor_optimizer, KFACOptimizer):
        # SB3 restores the saved optimiser state, its settings too: those given to load() win, as SB3's do
        for group in model.actor_optimizer.param_groups:
            group.update({key: value for key, value in given_kfac.items() if key in group})
    return model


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
        if not file.exists():
            file = pathlib.Path(f"{file}.zip")  # as SB3's load_from_zip_file does (`run.v2` -> `run.v2.zip`)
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
