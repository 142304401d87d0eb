"""
``SharedMemoryVecEnv``: envs in subprocesses that pay on a machine with few cores.

SB3's ``SubprocVecEnv`` talks to its workers through pipes, and its main process waits while they step. On some
machines (virtual ones in particular: the 2-core one this package's benchmarks run on) a pipe message costs tens of
microseconds to wake the other side, and every step pickles the observation, the reward, the done flag, the info
and the reset info; with a MuJoCo step of ~0.2 ms two envs in subprocesses then collect more slowly than one env in
the main process. This vectorised env lays the same work out differently:

- the first env steps in the main process while the others step in subprocesses, so that the main process works
  instead of waiting (``first_env_in_process=False`` puts every env in a subprocess);
- each subprocess answers through a shared buffer and two semaphores per direction instead of a pipe, with a short
  busy wait before sleeping when every process that steps an env has a core of its own;
- a step's action (of the action space's dtype and shape) and its answer's observation travel as raw bytes; the
  reward, done flag and info are packed with ``struct`` once both sides know their layout (the reward's type and
  the info's keys and value types, taken from the last answer that went whole), else pickled (NumPy scalars and
  plain arrays with fast reducers); the reset info only travels when the env was reset.

The semantics are ``SubprocVecEnv``'s: each step returns ``(obs, rewards, dones, infos)`` with
``infos[i]["TimeLimit.truncated"]`` and, at the end of an episode, ``infos[i]["terminal_observation"]`` and the
next episode's first observation; ``reset_infos`` holds each env's latest reset info; the seeds and options of
``seed()`` / ``set_options()`` apply at the next ``reset()``; ``get_attr``, ``set_attr``, ``env_method``,
``env_is_wrapped``, ``has_attr`` and ``render`` reach the envs by index. Observations are stored in the space's
dtype (as ``DummyVecEnv`` does), rewards keep the envs' own type (as ``SubprocVecEnv``: Python floats give
float64, where ``DummyVecEnv`` rounds to float32). An exception in a subprocess env is raised again in the main
process with the subprocess's traceback, and the subprocess goes on serving.
"""

from __future__ import annotations

import copy
import copyreg
import ctypes
import io
import math
import multiprocessing as mp
import os
import pickle
import struct
import time
import traceback
import warnings
from collections.abc import Callable, Sequence
from functools import partial
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv, VecEnv
from stable_baselines3.common.vec_env.base_vec_env import CloudpickleWrapper, VecEnvIndices, VecEnvObs, VecEnvStepReturn
from stable_baselines3.common.vec_env.patch_gym import _patch_env
from stable_baselines3.common.vec_env.util import dict_to_obs, obs_space_info

__all__ = ["DEFAULT_SPIN_S", "VEC_ENV_CLASSES", "SharedMemoryVecEnv", "dumps"]

#: How long a waiting side sleeps before it checks that the other side is still alive
_LIVENESS_POLL_S = 0.2
#: The busy wait before sleeping when every process that steps an env has a core of its own (``spin_seconds=None``)
DEFAULT_SPIN_S = 1e-3
#: How long ``close()`` waits for a subprocess to exit before it terminates it
_JOIN_TIMEOUT_S = 10.0

# --- pickling: NumPy's own reducers cost several microseconds per scalar or small array ---

_FAST_SCALARS: dict[type, Callable[[Any], Any]] = {
    np.float64: float,
    np.float32: float,  # a float32 survives float64 and back unchanged
    np.int64: int,
    np.int32: int,
    np.bool_: bool,
}


def _scalar_reducer(convert: Callable[[Any], Any]) -> Callable[[Any], tuple[Any, tuple[Any]]]:
    def reduce(value: Any) -> tuple[Any, tuple[Any]]:
        return type(value), (convert(value),)

    return reduce


def _rebuild_array(data: bytes, dtype: str, shape: tuple[int, ...]) -> np.ndarray:
    return np.frombuffer(data, dtype).reshape(shape).copy()


def _reduce_array(array: np.ndarray) -> Any:
    # a plain C-contiguous array of numbers as its bytes; anything else by NumPy's reducer
    if type(array) is not np.ndarray or array.dtype.kind not in "biufc" or not array.flags.c_contiguous:
        return array.__reduce_ex__(pickle.HIGHEST_PROTOCOL)
    return _rebuild_array, (array.tobytes(), array.dtype.str, array.shape)


class _Pickler(pickle.Pickler):
    dispatch_table = {
        **copyreg.dispatch_table,
        np.ndarray: _reduce_array,
        **{kind: _scalar_reducer(convert) for kind, convert in _FAST_SCALARS.items()},
    }


def dumps(obj: Any) -> bytes:
    """``pickle.dumps`` with fast reducers for NumPy scalars and arrays of numbers (``pickle.loads`` reads it back
    to objects of the same types and values)."""
    buffer = io.BytesIO()
    _Pickler(buffer, protocol=pickle.HIGHEST_PROTOCOL).dump(obj)
    return buffer.getvalue()


# --- the observation layout, shared by the main process and the subprocesses ---


class _ObsLayout:
    """Where each part of an observation (``obs_space_info``'s keys) lies in a buffer, in the space's dtype."""

    def __init__(self, space: spaces.Space) -> None:
        self.space = space
        self.keys, self.shapes, self.dtypes = obs_space_info(space)
        self.offsets: dict[Any, int] = {}
        offset = 0
        for key in self.keys:
            self.offsets[key] = offset
            size = int(np.prod(self.shapes[key], dtype=np.int64)) * np.dtype(self.dtypes[key]).itemsize
            offset += 16 * math.ceil(size / 16)  # aligned parts
        self.nbytes = offset

    def views(self, buffer: Any, start: int) -> dict[Any, np.ndarray]:
        """Arrays over ``buffer`` (writable shared memory) from byte ``start`` on, one per part."""
        return {
            key: np.frombuffer(
                buffer, self.dtypes[key], int(np.prod(self.shapes[key], dtype=np.int64)), start + self.offsets[key]
            ).reshape(self.shapes[key])
            for key in self.keys
        }

    def empty(self, n_envs: int) -> dict[Any, np.ndarray]:
        return {key: np.empty((n_envs, *self.shapes[key]), dtype=self.dtypes[key]) for key in self.keys}

    def write(self, arrays: dict[Any, np.ndarray], index: int | None, obs: Any) -> None:
        """Store ``obs`` in ``arrays`` (at ``index``, or the arrays themselves for None), as DummyVecEnv does."""
        for key in self.keys:
            target = arrays[key] if index is None else arrays[key][index]
            target[...] = obs if key is None else obs[key]

    def read(self, arrays: dict[Any, np.ndarray]) -> VecEnvObs:
        return dict_to_obs(self.space, arrays)


# --- what an env does with a command, in the main process as in a subprocess ---


def _step(env: gym.Env, action: Any) -> tuple[Any, Any, bool, dict[str, Any], dict[str, Any] | None]:
    """One step in SB3's VecEnv convention; the reset info is None unless the episode ended (and was reset)."""
    obs, reward, terminated, truncated, info = env.step(action)
    done = bool(terminated or truncated)
    info = dict(info)  # the env's own dict stays as the env left it
    info["TimeLimit.truncated"] = bool(truncated and not terminated)
    reset_info = None
    if done:
        info["terminal_observation"] = copy.deepcopy(obs)
        obs, reset_info = env.reset()
    return obs, reward, done, info, reset_info


def _run_command(env: gym.Env, command: str, data: Any) -> Any:
    """The answer to every command but ``step`` and ``close`` (SB3's ``SubprocVecEnv`` worker's commands)."""
    if command == "reset":
        seed, options = data
        return env.reset(seed=seed, **({"options": options} if options else {}))
    if command == "render":
        return env.render()
    if command == "get_spaces":
        return env.observation_space, env.action_space
    if command == "env_method":
        name, args, kwargs = data
        return env.get_wrapper_attr(name)(*args, **kwargs)
    if command == "get_attr":
        return env.get_wrapper_attr(data)
    if command == "has_attr":
        try:
            env.get_wrapper_attr(data)
        except AttributeError:
            return False
        return True
    if command == "set_attr":
        setattr(env, data[0], data[1])
        return None
    if command == "is_wrapped":
        from stable_baselines3.common.env_util import is_wrapped

        return is_wrapped(env, data)
    raise NotImplementedError(f"`{command}` is not implemented in the worker")


# --- the channel between the main process and one subprocess ---

_HEADER = struct.Struct("<qq")  # (kind, length of the pickled or packed part)
# a pickled message; a step answer with the rest pickled (and the same rest's layout to be packed from now on, or
# not); an error; a step answer with the rest packed; an action as raw bytes
_PICKLE, _STEP_RESULT, _STEP_RESULT_NEW_LAYOUT, _ERROR, _STEP_PACKED, _ACTION = range(6)
_STEP_KINDS = (_STEP_RESULT, _STEP_RESULT_NEW_LAYOUT, _STEP_PACKED)

#: The scalar types that a step answer's reward and info values may have to travel packed: their struct code, and
#: what rebuilds them from what ``struct`` unpacks (None: nothing to do). float32 and int32 survive float64 and int64.
_PACKED_SCALARS: dict[type, tuple[str, Callable[[Any], Any] | None]] = {
    float: ("d", None),
    np.float64: ("d", np.float64),
    np.float32: ("d", np.float32),
    int: ("q", None),
    np.int64: ("q", np.int64),
    np.int32: ("q", np.int32),
    bool: ("?", None),
    np.bool_: ("?", np.bool_),
}


class _PackedLayout:
    """
    A step answer's reward, done flag and info packed with ``struct`` instead of pickled: the layout is the reward's
    type and the info's keys and value types, which stay the same from step to step in most envs. Each side derives
    it from the same answer (a pickled one, whose types pickling keeps), so only the values travel afterwards.
    """

    def __init__(self, reward: Any, info: dict[Any, Any], max_bytes: int) -> None:
        self.reward_type = type(reward)
        self.keys = tuple(info)
        self.types = tuple(map(type, info.values()))
        kinds = [_PACKED_SCALARS.get(kind) for kind in (self.reward_type, *self.types)]
        self.struct: struct.Struct | None = None
        self.reward_rebuild: Callable[[Any], Any] | None = None
        self.rebuilds: tuple[Callable[[Any], Any] | None, ...] = ()
        known = [kind for kind in kinds if kind is not None]
        if len(known) == len(kinds):
            codes = [code for code, _ in known]
            packed = struct.Struct("<" + codes[0] + "?" + "".join(codes[1:]))
            if packed.size <= max_bytes:
                self.struct = packed
                self.reward_rebuild = known[0][1]
                self.rebuilds = tuple(rebuild for _, rebuild in known[1:])

    def fits(self, reward: Any, info: dict[Any, Any]) -> bool:
        """Whether this answer can travel packed in this layout."""
        return (
            self.struct is not None
            and type(reward) is self.reward_type
            and tuple(info) == self.keys
            and tuple(map(type, info.values())) == self.types
        )

    def unpack(self, buffer: Any, offset: int) -> tuple[Any, bool, dict[Any, Any]]:
        values = self.struct.unpack_from(buffer, offset)  # type: ignore[union-attr]
        reward = values[0] if self.reward_rebuild is None else self.reward_rebuild(values[0])
        info = {
            key: value if rebuild is None else rebuild(value)
            for key, rebuild, value in zip(self.keys, self.rebuilds, values[2:], strict=True)
        }
        return reward, values[1], info


#: A layout that no answer fits
_NO_LAYOUT = _PackedLayout(None, {}, 0)


class _Slot:
    """One direction: a shared buffer (a header, then up to ``capacity`` bytes) and its two semaphores."""

    def __init__(self, ctx: Any, capacity: int) -> None:
        self.capacity = capacity
        self.buffer = ctx.RawArray(ctypes.c_char, _HEADER.size + capacity)
        self.full = ctx.Semaphore(0)
        self.empty = ctx.Semaphore(1)


def _always_alive() -> bool:
    return True


class _Endpoint:
    """
    One side of a channel: it sends through one :class:`_Slot` and receives through the other. A pickled message
    larger than a slot travels in pieces. Waiting raises ``EOFError`` once the other process has exited.
    """

    def __init__(self, outgoing: _Slot, incoming: _Slot, spin_seconds: float) -> None:
        self.outgoing = outgoing
        self.incoming = incoming
        self.spin_seconds = spin_seconds
        self.peer_alive: Callable[[], bool] = _always_alive
        self.peer_name = "the other process"
        self._out = memoryview(outgoing.buffer).cast("B")
        self._in = memoryview(incoming.buffer).cast("B")
        self._obs_out: dict[Any, np.ndarray] = {}
        self._obs_in: dict[Any, np.ndarray] = {}
        self._obs_nbytes = 0
        # actions as raw bytes, in views of the action space's dtype and shape (an action of another goes pickled)
        self._action_out: np.ndarray | None = None
        self._action_in: np.ndarray | None = None
        # the packed layout of the last step answer sent (or received) whole
        self._packed = _NO_LAYOUT

    def __getstate__(self) -> dict[str, Any]:  # to the subprocess, while it is being started
        return {"outgoing": self.outgoing, "incoming": self.incoming, "spin_seconds": self.spin_seconds}

    def __setstate__(self, state: dict[str, Any]) -> None:
        self.__init__(state["outgoing"], state["incoming"], state["spin_seconds"])  # type: ignore[misc]

    def set_layout(self, layout: _ObsLayout, action_space: spaces.Space) -> None:
        """Observations of step answers and the actions of steps go as raw bytes right after the header."""
        self._obs_out = layout.views(self.outgoing.buffer, _HEADER.size)
        self._obs_in = layout.views(self.incoming.buffer, _HEADER.size)
        self._obs_nbytes = layout.nbytes
        dtype, shape = action_space.dtype, action_space.shape
        if isinstance(dtype, np.dtype) and dtype.kind in "biuf" and shape is not None:
            size = int(np.prod(shape, dtype=np.int64))
            if size * dtype.itemsize <= min(self.outgoing.capacity, self.incoming.capacity):
                views = [
                    np.frombuffer(slot.buffer, dtype, size, _HEADER.size).reshape(shape)
                    for slot in (self.outgoing, self.incoming)
                ]
                self._action_out, self._action_in = views

    def _acquire(self, semaphore: Any) -> None:
        if semaphore.acquire(False):
            return
        if self.spin_seconds > 0:
            deadline = time.perf_counter() + self.spin_seconds
            while time.perf_counter() < deadline:
                for _ in range(32):
                    if semaphore.acquire(False):
                        return
        while not semaphore.acquire(timeout=_LIVENESS_POLL_S):
            if not self.peer_alive():
                raise EOFError(f"{self.peer_name} has exited")

    # sending

    def send(self, obj: Any, kind: int = _PICKLE) -> None:
        data = dumps(obj)
        slot, out, total = self.outgoing, self._out, len(data)
        offset = 0
        while True:
            self._acquire(slot.empty)
            size = min(slot.capacity, total - offset)
            _HEADER.pack_into(out, 0, kind, total)
            out[_HEADER.size : _HEADER.size + size] = data[offset : offset + size]
            offset += size
            slot.full.release()
            if offset >= total:
                return

    def send_error(self, error: BaseException) -> None:
        text = "".join(traceback.format_exception(error))
        try:
            self.send((error, text), kind=_ERROR)
        except Exception:  # an exception that does not pickle
            self.send((RuntimeError(f"{type(error).__name__}: {error}"), text), kind=_ERROR)

    def send_action(self, action: Any) -> None:
        """A step's action: as raw bytes if it is an array of the action space's dtype and shape, else pickled."""
        target = self._action_out
        if target is None or type(action) is not np.ndarray or action.dtype != target.dtype or action.shape != target.shape:
            self.send(("step", action))
            return
        slot = self.outgoing
        self._acquire(slot.empty)
        target[...] = action
        _HEADER.pack_into(self._out, 0, _ACTION, 0)
        slot.full.release()

    def send_step_result(
        self, layout: _ObsLayout, obs: Any, rest: tuple[Any, bool, dict[str, Any], dict[str, Any] | None]
    ) -> None:
        """
        The observation as raw bytes in the layout, then the reward, done flag and info packed if they fit the
        packed layout of the last answer sent whole, else ``rest`` pickled (all of it pickled if it does not fit).
        """
        reward, done, info, reset_info = rest
        start = _HEADER.size + self._obs_nbytes
        packed = self._packed
        if reset_info is None and packed.fits(reward, info):
            slot, out = self.outgoing, self._out
            self._acquire(slot.empty)
            try:
                layout.write(self._obs_out, None, obs)
                packed.struct.pack_into(out, start, reward, done, *info.values())  # type: ignore[union-attr]
            except struct.error:  # an int beyond 64 bits: this answer goes pickled
                slot.empty.release()
            except BaseException:
                slot.empty.release()
                raise
            else:
                _HEADER.pack_into(out, 0, _STEP_PACKED, packed.struct.size)  # type: ignore[union-attr]
                slot.full.release()
                return
        data = dumps(rest)
        if self._obs_nbytes + len(data) > self.outgoing.capacity:
            self.send((obs, *rest))
            return
        kind = _STEP_RESULT
        if reset_info is None:  # this answer's layout, for the next answers
            self._packed = _PackedLayout(reward, info, self.outgoing.capacity - self._obs_nbytes)
            kind = _STEP_RESULT_NEW_LAYOUT
        slot, out = self.outgoing, self._out
        self._acquire(slot.empty)
        try:
            layout.write(self._obs_out, None, obs)
        except BaseException:
            slot.empty.release()
            raise
        _HEADER.pack_into(out, 0, kind, len(data))
        out[start : start + len(data)] = data
        slot.full.release()

    # receiving

    def recv(self) -> Any:
        """The next pickled message (an error message is raised)."""
        self._acquire(self.incoming.full)
        kind, total = _HEADER.unpack_from(self._in, 0)
        if kind in _STEP_KINDS or kind == _ACTION:
            self.incoming.empty.release()
            raise RuntimeError("protocol error: a step message where another message was expected")
        return self._read_pickled(kind, total)

    def recv_command(self) -> tuple[str, Any]:
        """The next command, ``(name, data)``: a raw action is ``("step", action)``."""
        self._acquire(self.incoming.full)
        kind, total = _HEADER.unpack_from(self._in, 0)
        if kind == _ACTION:
            action = self._action_in.copy()  # type: ignore[union-attr]
            self.incoming.empty.release()
            return "step", action
        return self._read_pickled(kind, total)  # type: ignore[no-any-return]

    def _read_pickled(self, kind: int, total: int) -> Any:
        """The rest of a pickled message whose first piece is in the incoming buffer."""
        slot, incoming = self.incoming, self._in
        if total <= slot.capacity:
            try:
                message = pickle.loads(incoming[_HEADER.size : _HEADER.size + total])
            finally:
                slot.empty.release()
        else:
            pieces, received = [], 0
            while True:
                size = min(slot.capacity, total - received)
                pieces.append(bytes(incoming[_HEADER.size : _HEADER.size + size]))
                received += size
                slot.empty.release()
                if received >= total:
                    break
                self._acquire(slot.full)
            message = pickle.loads(b"".join(pieces))
        if kind == _ERROR:
            error, text = message
            error.add_note(f"raised in {self.peer_name}:\n{text}")
            raise error
        return message

    def recv_step_result(self, layout: _ObsLayout, obs_arrays: dict[Any, np.ndarray], index: int) -> tuple[Any, ...]:
        """A step answer: its observation goes into ``obs_arrays[...][index]``, the rest is returned."""
        slot, incoming = self.incoming, self._in
        self._acquire(slot.full)
        kind, total = _HEADER.unpack_from(incoming, 0)
        if kind not in _STEP_KINDS:  # pickled whole (too large for the raw layout), or an error
            obs, *rest = self._read_pickled(kind, total)
            layout.write(obs_arrays, index, obs)
            return tuple(rest)
        try:
            for key, view in self._obs_in.items():
                obs_arrays[key][index] = view
            start = _HEADER.size + self._obs_nbytes
            if kind == _STEP_PACKED:
                reward, done, info = self._packed.unpack(incoming, start)
                return reward, done, info, None
            rest = pickle.loads(incoming[start : start + total])
            if kind == _STEP_RESULT_NEW_LAYOUT:  # as the subprocess did with the same answer
                self._packed = _PackedLayout(rest[0], rest[2], slot.capacity - self._obs_nbytes)
            return rest  # type: ignore[no-any-return]
        finally:
            slot.empty.release()


def _worker(endpoint: _Endpoint, env_fn_wrapper: CloudpickleWrapper) -> None:
    """A subprocess: build the env, then answer commands until ``close`` or the main process exits."""
    parent = mp.parent_process()
    if parent is not None:
        endpoint.peer_alive = parent.is_alive
        endpoint.peer_name = "the main process"
    try:
        env = _patch_env(env_fn_wrapper.var())
    except Exception as error:  # the main process raises it at its first answer
        endpoint.send_error(error)
        return
    layout = _ObsLayout(env.observation_space)
    endpoint.set_layout(layout, env.action_space)
    while True:
        try:
            command, data = endpoint.recv_command()
        except (EOFError, KeyboardInterrupt):
            break
        try:
            if command == "step":
                obs, reward, done, info, reset_info = _step(env, data)
                endpoint.send_step_result(layout, obs, (reward, done, info, reset_info))
            elif command == "close":
                env.close()
                break
            else:
                endpoint.send(_run_command(env, command, data))
        except KeyboardInterrupt:
            break
        except Exception as error:
            endpoint.send_error(error)


def _usable_cores() -> int:
    if hasattr(os, "sched_getaffinity"):
        return len(os.sched_getaffinity(0))
    return os.cpu_count() or 1


class SharedMemoryVecEnv(VecEnv):
    """
    A vectorised env for envs that are cheap to step: the first env steps in the main process while the others step
    in subprocesses, which answer through shared memory instead of pipes. A drop-in for ``SubprocVecEnv``:
    ``make_vec_env(env_id, n_envs=2, vec_env_cls=SharedMemoryVecEnv)``, or ``--vec-env shm`` with ``train``.

    :param env_fns: the functions that build the envs
    :param start_method: the subprocesses' start method (as ``SubprocVecEnv``: ``forkserver`` where available,
        else ``spawn``)
    :param first_env_in_process: step the first env in the main process while the others step (False: every env in
        a subprocess, e.g. for an env that must not share the main process)
    :param spin_seconds: how long a waiting side busy-waits before it sleeps; None: ``DEFAULT_SPIN_S`` when every
        process that steps an env (the main process included) has a core of its own, else 0 (busy waiting with too
        few cores takes them from the envs)
    :param buffer_bytes: the shared buffer of each direction of each subprocess; a larger message travels in pieces
    """

    def __init__(
        self,
        env_fns: list[Callable[[], gym.Env]],
        start_method: str | None = None,
        first_env_in_process: bool = True,
        spin_seconds: float | None = None,
        buffer_bytes: int = 1 << 18,
    ) -> None:
        if not env_fns:
            raise ValueError("SharedMemoryVecEnv needs at least one env")
        if buffer_bytes < 1:
            raise ValueError(f"buffer_bytes must be positive, got {buffer_bytes}")
        n_in_process = 1 if first_env_in_process else 0
        n_processes = len(env_fns) + (1 - n_in_process)  # the main process waits, or steps the first env
        if spin_seconds is None:
            spin_seconds = DEFAULT_SPIN_S if n_processes <= _usable_cores() else 0.0
        if not spin_seconds >= 0:
            raise ValueError(f"spin_seconds must be at least 0, got {spin_seconds}")
        self.spin_seconds = float(spin_seconds)
        self.waiting = False
        self.closed = False
        self._in_process_env = _patch_env(env_fns[0]()) if n_in_process else None
        self._n_in_process = n_in_process
        self._endpoints: list[_Endpoint] = []
        self.processes: list[Any] = []
        try:
            if start_method is None:
                start_method = "forkserver" if "forkserver" in mp.get_all_start_methods() else "spawn"
            ctx = mp.get_context(start_method)
            for index, env_fn in enumerate(env_fns[n_in_process:], start=n_in_process):
                to_worker, to_main = _Slot(ctx, buffer_bytes), _Slot(ctx, buffer_bytes)
                endpoint = _Endpoint(to_worker, to_main, self.spin_seconds)
                # daemon=True: if the main process crashes, the subprocesses do not outlive it
                process = ctx.Process(  # type: ignore[attr-defined]
                    target=_worker,
                    args=(_Endpoint(to_main, to_worker, self.spin_seconds), CloudpickleWrapper(env_fn)),
                    daemon=True,
                )
                process.start()
                endpoint.peer_alive = process.is_alive
                endpoint.peer_name = f"the subprocess of env {index} (pid {process.pid})"
                self._endpoints.append(endpoint)
                self.processes.append(process)
            # every env must have the same spaces: the observations travel in the first env's layout
            for endpoint in self._endpoints:
                endpoint.send(("get_spaces", None))
            env_spaces = [endpoint.recv() for endpoint in self._endpoints]
            if self._in_process_env is not None:
                env_spaces.insert(0, (self._in_process_env.observation_space, self._in_process_env.action_space))
            observation_space, action_space = env_spaces[0]
            for index, (obs_space, act_space) in enumerate(env_spaces):
                if obs_space != observation_space or act_space != action_space:
                    raise ValueError(
                        f"env {index} has the spaces {obs_space}, {act_space}; env 0 has {observation_space}, "
                        f"{action_space}: a vectorised env needs the same spaces for all its envs"
                    )
            self._layout = _ObsLayout(observation_space)
            for endpoint in self._endpoints:
                endpoint.set_layout(self._layout, action_space)
            self._actions: np.ndarray | None = None
            super().__init__(len(env_fns), observation_space, action_space)
        except BaseException:
            self._terminate()
            raise

    def _terminate(self) -> None:
        """Stop the subprocesses at once (a failed start)."""
        self.closed = True
        for process in self.processes:
            process.terminate()
            process.join()
        if self._in_process_env is not None:
            self._in_process_env.close()

    # --- stepping ---

    def step_async(self, actions: np.ndarray) -> None:
        # the subprocesses first: they step while the main process steps its env in step_wait
        for endpoint, action in zip(self._endpoints, actions[self._n_in_process :], strict=True):
            endpoint.send_action(action)
        self._actions = actions
        self.waiting = True

    def step_wait(self) -> VecEnvStepReturn:
        assert self._actions is not None, "step_async() first"
        obs_arrays = self._layout.empty(self.num_envs)

        def step_in_process() -> tuple[Any, ...]:
            obs, *rest = _step(self._in_process_env, self._actions[0])  # type: ignore[arg-type, index]
            self._layout.write(obs_arrays, 0, obs)
            return tuple(rest)

        try:
            results = self._gather(
                step_in_process if self._in_process_env is not None else None,
                [
                    partial(endpoint.recv_step_result, self._layout, obs_arrays, index)
                    for index, endpoint in self._indexed_endpoints()
                ],
            )
        finally:  # every answer was received, errors included
            self.waiting = False
            self._actions = None
        rewards, dones, infos, reset_infos = zip(*results, strict=True)
        for index, reset_info in enumerate(reset_infos):
            if reset_info is not None:
                self.reset_infos[index] = reset_info
        return self._layout.read(obs_arrays), np.stack(rewards), np.stack(dones), list(infos)

    def _indexed_endpoints(self) -> list[tuple[int, _Endpoint]]:
        return list(enumerate(self._endpoints, start=self._n_in_process))

    def _gather(self, in_process: Callable[[], Any] | None, receives: Sequence[Callable[[], Any]]) -> list[Any]:
        """
        The in-process env's answer (``in_process``, run while the subprocesses work), then each subprocess's: every
        answer is collected before the first error is raised, so that no answer is left in a buffer.
        """
        answers: list[Any] = []
        error: BaseException | None = None
        for receive in ([in_process] if in_process is not None else []) + list(receives):
            try:
                answers.append(receive())
            except Exception as exc:  # the rest must still be received
                error = error or exc
                answers.append(None)
        if error is not None:
            raise error
        return answers

    def reset(self) -> VecEnvObs:
        commands = [("reset", (self._seeds[index], self._options[index])) for index in range(self.num_envs)]
        for index, endpoint in self._indexed_endpoints():
            endpoint.send(commands[index])
        in_process_env = self._in_process_env
        answers = self._gather(
            (lambda: _run_command(in_process_env, *commands[0])) if in_process_env is not None else None,
            [endpoint.recv for endpoint in self._endpoints],
        )
        obs_arrays = self._layout.empty(self.num_envs)
        for index, (obs, reset_info) in enumerate(answers):
            self._layout.write(obs_arrays, index, obs)
            self.reset_infos[index] = reset_info
        self._reset_seeds()
        self._reset_options()
        return self._layout.read(obs_arrays)

    def close(self) -> None:
        if self.closed:
            return
        self.closed = True
        if self.waiting:  # collect the answers of the steps in flight
            for endpoint in self._endpoints:
                try:
                    endpoint.recv_step_result(self._layout, self._layout.empty(self.num_envs), 0)
                except Exception:  # closing: a failed step does not matter any more
                    pass
        for endpoint, process in zip(self._endpoints, self.processes, strict=True):
            if process.is_alive():
                endpoint.send(("close", None))
        for process in self.processes:
            process.join(_JOIN_TIMEOUT_S)
            if process.is_alive():
                process.terminate()
                process.join()
        if self._in_process_env is not None:
            self._in_process_env.close()

    # --- the envs, by index ---

    def _call(self, command: str, data: Any, indices: VecEnvIndices) -> list[Any]:
        """``command`` on each env of ``indices`` (the subprocesses' first, so that they work in parallel)."""
        targets = list(self._get_indices(indices))
        local = [position for position, index in enumerate(targets) if index < self._n_in_process]
        remote = [
            (position, self._endpoints[index - self._n_in_process])
            for position, index in enumerate(targets)
            if index >= self._n_in_process
        ]
        for _, endpoint in remote:
            endpoint.send((command, data))
        in_process = (lambda: _run_command(self._in_process_env, command, data)) if local else None  # type: ignore[arg-type]
        answers = self._gather(in_process, [endpoint.recv for _, endpoint in remote])
        ordered: list[Any] = [None] * len(targets)
        for position, answer in zip(local + [position for position, _ in remote], answers, strict=True):
            ordered[position] = answer
        return ordered

    def get_images(self) -> Sequence[np.ndarray | None]:
        if self.render_mode != "rgb_array":
            warnings.warn(
                f"The render mode is {self.render_mode}, but this method assumes it is `rgb_array` to obtain images."
            )
            return [None for _ in range(self.num_envs)]
        return self._call("render", None, None)

    def get_attr(self, attr_name: str, indices: VecEnvIndices = None) -> list[Any]:
        return self._call("get_attr", attr_name, indices)

    def set_attr(self, attr_name: str, value: Any, indices: VecEnvIndices = None) -> None:
        self._call("set_attr", (attr_name, value), indices)

    def env_method(
        self, method_name: str, *method_args: Any, indices: VecEnvIndices = None, **method_kwargs: Any
    ) -> list[Any]:
        return self._call("env_method", (method_name, method_args, method_kwargs), indices)

    def env_is_wrapped(self, wrapper_class: type[gym.Wrapper], indices: VecEnvIndices = None) -> list[bool]:
        return self._call("is_wrapped", wrapper_class, indices)

    def has_attr(self, attr_name: str) -> bool:
        return all(self._call("has_attr", attr_name, None))


#: The VecEnv classes by the names of ``train --vec-env`` and the benchmark suites' ``vec_env`` setting
VEC_ENV_CLASSES: dict[str, type[VecEnv]] = {"dummy": DummyVecEnv, "subproc": SubprocVecEnv, "shm": SharedMemoryVecEnv}
