"""
Checkpoints for exact resume: the model (with its observation statistics and optimiser states), the
multi-policy replay buffer, the random number generators and, when it can be pickled, the VecEnv itself.

A checkpoint is a folder, written under a temporary name and renamed when complete::

    {save_path}/{name_prefix}_{num_timesteps}_steps/
        model.zip            TRPOReplay.save()
        replay_buffer.pkl    TRPOReplay.save_replay_buffer()
        rng.pkl              torch, numpy and random generator states
        env.pkl              the VecEnv (cloudpickle), when it pickles (a DummyVecEnv does; a SubprocVecEnv does
                             not), and its VecEnvWrappers (VecNormalize with its statistics and running returns)
        env_state.pkl        the simulator state of MuJoCo envs, which do not pickle it themselves, and the
                             Monitor files (path and length at the checkpoint) to append to on resume
        meta.json            num_timesteps, whether env.pkl is there, versions

Checkpoints are taken between iterations (after ``train()``, before the next collection), the only point where
no partial segment exists, so that ``learn(..., reset_num_timesteps=False)`` on a loaded checkpoint continues
the run as if it had never stopped.
"""

import inspect
import json
import pathlib
import random
import re
import shutil
import warnings
from typing import Any

import cloudpickle
import gymnasium as gym
import numpy as np
import torch as th
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.monitor import Monitor, ResultsWriter
from stable_baselines3.common.save_util import load_from_pkl, save_to_pkl
from stable_baselines3.common.vec_env import VecEnv, VecEnvWrapper, VecNormalize

from sb3_trpo_replay.atomic import atomic_path
from sb3_trpo_replay.trpo_replay import TRPOReplay

MODEL_FILE, BUFFER_FILE, RNG_FILE, META_FILE = "model.zip", "replay_buffer.pkl", "rng.pkl", "meta.json"
ENV_FILE, ENV_STATE_FILE = "env.pkl", "env_state.pkl"
_CHECKPOINT_RE = re.compile(r"^(?P<prefix>.+)_(?P<steps>\d+)_steps$")


def get_rng_state() -> dict[str, Any]:
    """The states of every random number generator training draws from."""
    state: dict[str, Any] = {"torch": th.get_rng_state(), "numpy": np.random.get_state(), "random": random.getstate()}
    if th.cuda.is_available():
        state["cuda"] = th.cuda.get_rng_state_all()
    return state


def set_rng_state(state: dict[str, Any]) -> None:
    th.set_rng_state(state["torch"])
    np.random.set_state(state["numpy"])
    random.setstate(state["random"])
    if "cuda" in state and th.cuda.is_available():
        th.cuda.set_rng_state_all(state["cuda"])


def _mujoco_envs(env: VecEnv) -> list[Any]:
    """The unwrapped MuJoCo envs of a DummyVecEnv (``None`` for the others), in env order."""
    envs = getattr(env.unwrapped, "envs", [])
    return [e.unwrapped if hasattr(e.unwrapped, "set_state") and hasattr(e.unwrapped, "data") else None for e in envs]


def get_mujoco_states(env: VecEnv) -> list[dict[str, Any] | None]:
    """
    MuJoCo envs pickle as their constructor arguments (``EzPickle``): a pickled copy restarts the simulation.
    This captures what continues it exactly: ``qpos``, ``qvel``, actuator activations and controls, the
    solver's warm start, time and ``np_random``.
    """
    states: list[dict[str, Any] | None] = []
    for mujoco_env in _mujoco_envs(env):
        if mujoco_env is None:
            states.append(None)
            continue
        data = mujoco_env.data
        states.append(
            dict(
                qpos=data.qpos.copy(),
                qvel=data.qvel.copy(),
                act=data.act.copy(),
                ctrl=data.ctrl.copy(),
                qacc_warmstart=data.qacc_warmstart.copy(),
                time=float(data.time),
                np_random=mujoco_env.np_random,
            )
        )
    return states


def set_mujoco_states(env: VecEnv, states: list[dict[str, Any] | None]) -> None:
    for mujoco_env, state in zip(_mujoco_envs(env), states, strict=True):
        if mujoco_env is None or state is None:
            continue
        mujoco_env.set_state(state["qpos"], state["qvel"])
        mujoco_env.data.act[:] = state["act"]
        mujoco_env.data.ctrl[:] = state["ctrl"]
        mujoco_env.data.qacc_warmstart[:] = state["qacc_warmstart"]
        mujoco_env.data.time = state["time"]
        mujoco_env.np_random = state["np_random"]


def _monitors(env: VecEnv) -> list[Monitor | None]:
    """The Monitor wrapper of each env of a DummyVecEnv (``None`` where there is none)."""
    found: list[Monitor | None] = []
    for sub_env in getattr(env.unwrapped, "envs", []):
        monitor = None
        while isinstance(sub_env, gym.Wrapper):
            if isinstance(sub_env, Monitor):
                monitor = sub_env
                break
            sub_env = sub_env.env
        found.append(monitor)
    return found


def _pickle_env(env: VecEnv) -> tuple[bytes, list[dict[str, Any] | None]]:
    """
    Pickle a VecEnv: the innermost one and its VecEnvWrappers apart (``VecNormalize`` pickles without the env it
    wraps and without its running returns, so both are kept here); Monitor log files (open file handles) are
    detached for it and described instead: path, extra keys and length at this moment, so a resume appends to them
    from this point.
    """
    layers, inner = [], env
    while isinstance(inner, VecEnvWrapper):
        layers.append(inner)
        inner = inner.venv
    returns = [layer.returns.copy() if isinstance(layer, VecNormalize) else None for layer in layers]
    detached: list[tuple[Monitor, ResultsWriter]] = []
    files: list[dict[str, Any] | None] = []
    for monitor in _monitors(env):
        writer = None if monitor is None else monitor.results_writer
        if monitor is None or writer is None:
            files.append(None)
            continue
        writer.file_handler.flush()
        name = writer.file_handler.name
        files.append(
            dict(path=name, size=pathlib.Path(name).stat().st_size, extra_keys=tuple(list(writer.logger.fieldnames)[3:]))
        )
        detached.append((monitor, writer))
        monitor.results_writer = None
    # (VecNormalize pickles without its env; any other wrapper as its class and attributes, without its env and its
    # class's members, which do not pickle: a VecEnvWrapper itself does not unpickle, its __getattr__ recurses)
    wrappers = [
        layer if isinstance(layer, VecNormalize) else (type(layer), {**vars(layer), "venv": None, "class_attributes": {}})
        for layer in layers
    ]
    try:
        return cloudpickle.dumps({"venv": inner, "wrappers": wrappers, "returns": returns}), files
    finally:
        for monitor, writer in detached:
            monitor.results_writer = writer


def _unpickle_env(payload: bytes) -> VecEnv:
    """The VecEnv of :func:`_pickle_env` (or of a checkpoint written before it kept the wrappers apart)."""
    data = cloudpickle.loads(payload)
    if not isinstance(data, dict):
        if isinstance(data, VecEnvWrapper) and data.venv is None:  # (a VecNormalize of such a checkpoint lost its env)
            raise ValueError("this checkpoint's VecNormalize was saved without its env: pass env=... to load_checkpoint()")
        return data  # type: ignore[no-any-return]
    env: VecEnv = data["venv"]
    for layer, returns in reversed(list(zip(data["wrappers"], data["returns"], strict=True))):
        if isinstance(layer, VecNormalize):
            layer.set_venv(env)
            layer.returns = returns
        else:
            cls, state = layer
            layer = cls.__new__(cls)
            # (the class's members as VecEnvWrapper.__init__ collects them)
            layer.__dict__.update(state, venv=env, class_attributes=dict(inspect.getmembers(cls)))
        env = layer
    return env


def _reattach_monitor_files(env: VecEnv, files: list[dict[str, Any] | None]) -> None:
    """Cut each Monitor file back to its length at the checkpoint (episodes after it will be run again) and append."""
    for monitor, file in zip(_monitors(env), files, strict=True):
        if monitor is None or file is None:
            continue
        path = pathlib.Path(file["path"])
        if path.exists() and path.stat().st_size > file["size"]:
            with open(path, "r+b") as handle:
                handle.truncate(file["size"])
        monitor.results_writer = ResultsWriter(str(path), extra_keys=file["extra_keys"], override_existing=False)


def save_checkpoint(model: TRPOReplay, path: str | pathlib.Path, save_env: bool = True) -> pathlib.Path:
    """
    Save everything an exact resume needs into the folder ``path`` (crash-safe: all or nothing).

    :param model: The model, between two iterations (e.g. after ``learn()`` returned, or at a rollout start)
    :param path: The checkpoint folder to write
    :param save_env: Also pickle the VecEnv (skipped with a warning when it does not pickle, e.g.
        ``SubprocVecEnv``; a resume then starts fresh episodes)
    :return: The checkpoint folder
    """
    path = pathlib.Path(path)
    env_saved = False
    with atomic_path(path) as tmp:
        tmp.mkdir()
        model.save(tmp / MODEL_FILE)
        model.save_replay_buffer(tmp / BUFFER_FILE)
        save_to_pkl(tmp / RNG_FILE, get_rng_state())
        env = model.get_env()
        if save_env and env is not None:
            try:
                payload, monitor_files = _pickle_env(env)
            except Exception as error:  # e.g. SubprocVecEnv: pipes and processes do not pickle
                warnings.warn(f"The VecEnv was not saved with the checkpoint ({error!r}); a resume starts fresh episodes")
            else:
                (tmp / ENV_FILE).write_bytes(payload)
                save_to_pkl(tmp / ENV_STATE_FILE, dict(mujoco=get_mujoco_states(env), monitor_files=monitor_files))
                env_saved = True
        meta = {"num_timesteps": model.num_timesteps, "env_saved": env_saved, "n_updates": model._n_updates}
        (tmp / META_FILE).write_text(json.dumps(meta, indent=2))
    return path


def load_checkpoint(path: str | pathlib.Path, env: VecEnv | None = None, device: th.device | str = "auto") -> TRPOReplay:
    """
    Load a checkpoint written by :func:`save_checkpoint`; continue with ``learn(..., reset_num_timesteps=False)``.

    :param path: The checkpoint folder
    :param env: The env to continue on. ``None``: the checkpoint's pickled VecEnv, whose state continues
        exactly. A new env starts fresh episodes (the rest of the state is restored all the same).
    :param device: Device of the loaded model
    """
    path = pathlib.Path(path)
    if not (path / META_FILE).is_file():
        raise FileNotFoundError(f"{path} is not a complete TRPOReplay checkpoint (no {META_FILE})")
    continue_episodes = env is None
    if env is None:
        if not (path / ENV_FILE).is_file():
            raise ValueError(f"{path} holds no pickled env (see its {META_FILE}): pass env=... to load_checkpoint()")
        env = _unpickle_env((path / ENV_FILE).read_bytes())
        env_state = load_from_pkl(path / ENV_STATE_FILE)
        set_mujoco_states(env, env_state["mujoco"])  # type: ignore[arg-type]
        _reattach_monitor_files(env, env_state["monitor_files"])  # type: ignore[arg-type]
    # Loading without an env and setting it afterwards keeps the env's state: load() would reseed the env.
    model = TRPOReplay.load(path / MODEL_FILE, env=None, device=device)
    model.set_env(env, force_reset=not continue_episodes)  # type: ignore[arg-type]
    model.load_replay_buffer(path / BUFFER_FILE)
    set_rng_state(load_from_pkl(path / RNG_FILE))
    return model


def latest_checkpoint(save_path: str | pathlib.Path, name_prefix: str | None = None) -> pathlib.Path | None:
    """The complete checkpoint with the most steps under ``save_path`` (``None`` if there is none)."""
    best: tuple[int, pathlib.Path] | None = None
    save_path = pathlib.Path(save_path)
    if not save_path.is_dir():
        return None
    for child in save_path.iterdir():
        match = _CHECKPOINT_RE.match(child.name)
        if child.name.startswith(".") or match is None or not (child / META_FILE).is_file():
            continue  # temporary leftovers of an interrupted save, or something else
        if name_prefix is not None and match["prefix"] != name_prefix:
            continue
        steps = int(match["steps"])
        if best is None or steps > best[0]:
            best = (steps, child)
    return None if best is None else best[1]


class CheckpointCallback(BaseCallback):
    """
    Like SB3's ``CheckpointCallback``, but each checkpoint also holds the replay buffer, the RNG states and
    the VecEnv, so that a resumed run is the run that would have been (see :func:`load_checkpoint`).

    A checkpoint is taken at the first iteration boundary after every ``save_freq`` calls (steps per env,
    SB3's meaning), and at the end of training.

    :param save_freq: Save every ``save_freq`` calls of the callback (one call per ``VecEnv.step``)
    :param save_path: Folder of the checkpoints
    :param name_prefix: Prefix of the checkpoint folders
    :param save_env: Pickle the VecEnv too (see :func:`save_checkpoint`)
    :param keep_last: Keep only the newest ``keep_last`` checkpoints (``None``: keep all)
    :param save_model_zip: Also save the model alone as ``{name_prefix}_{steps}_steps.zip`` beside the folder,
        where SB3's ``CheckpointCallback`` puts it (what the RL-Zoo's ``enjoy --load-checkpoint`` reads)
    :param verbose: Verbosity level
    """

    def __init__(
        self,
        save_freq: int,
        save_path: str | pathlib.Path,
        name_prefix: str = "checkpoint",
        save_env: bool = True,
        keep_last: int | None = 2,
        save_model_zip: bool = False,
        verbose: int = 0,
    ):
        super().__init__(verbose)
        if save_freq < 1:
            raise ValueError(f"save_freq must be >= 1, got {save_freq}")
        if keep_last is not None and keep_last < 1:
            raise ValueError(f"keep_last must be >= 1 or None, got {keep_last}")
        self.save_freq = save_freq
        self.save_path = pathlib.Path(save_path)
        self.name_prefix = name_prefix
        self.save_env = save_env
        self.keep_last = keep_last
        self.save_model_zip = save_model_zip
        self._saved_calls = 0

    def _init_callback(self) -> None:
        if not isinstance(self.model, TRPOReplay):
            raise TypeError(f"{type(self).__name__} is for TRPOReplay models, got {type(self.model).__name__}")
        self.save_path.mkdir(parents=True, exist_ok=True)
        self._saved_calls = self.n_calls

    def _on_step(self) -> bool:
        return True

    def _on_rollout_start(self) -> None:
        # After train(), before this collection writes anything: a clean boundary.
        if self.n_calls // self.save_freq > self._saved_calls // self.save_freq:
            self.save()

    def _on_training_end(self) -> None:
        if self.n_calls > self._saved_calls:
            self.save()

    def save(self) -> pathlib.Path:
        """Write a checkpoint now (call it only between iterations) and prune old ones."""
        assert isinstance(self.model, TRPOReplay)
        path = save_checkpoint(self.model, self.save_path / f"{self.name_prefix}_{self.num_timesteps}_steps", self.save_env)
        if self.save_model_zip:
            self.model.save(self.save_path / f"{path.name}.zip")
        self._saved_calls = self.n_calls
        if self.verbose >= 1:
            print(f"Saving checkpoint to {path}")
        self._prune()
        return path

    def _prune(self) -> None:
        if self.keep_last is None:
            return
        found = []
        for child in self.save_path.iterdir():
            match = _CHECKPOINT_RE.match(child.name)
            if match is not None and match["prefix"] == self.name_prefix and (child / META_FILE).is_file():
                found.append((int(match["steps"]), child))
        for _, child in sorted(found)[: -self.keep_last]:
            shutil.rmtree(child, ignore_errors=True)
            child.with_name(f"{child.name}.zip").unlink(missing_ok=True)
