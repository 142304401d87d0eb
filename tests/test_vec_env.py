"""SharedMemoryVecEnv: SubprocVecEnv's semantics (the reference, side by side), its errors, and training with it."""

from __future__ import annotations

import pickle
import sys
import time
from functools import partial
from typing import Any

import gymnasium as gym
import numpy as np
import pytest
import torch as th
from gymnasium import spaces
from stable_baselines3.common.env_util import make_vec_env
from stable_baselines3.common.monitor import Monitor
from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv

import sb3_trpo_replay
from sb3_trpo_replay import TRPOReplay
from sb3_trpo_replay import vec_env as vec_env_module
from sb3_trpo_replay.vec_env import DEFAULT_SPIN_S, VEC_ENV_CLASSES, SharedMemoryVecEnv, dumps

# "fork" starts the subprocesses in milliseconds; one test uses the default start method (forkserver)
FORK = "fork" if sys.platform.startswith("linux") else None


class DictEnv(gym.Env):
    """Dict observations of two dtypes, an int reward, termination by chance and truncation at 7 steps."""

    observation_space = spaces.Dict(
        {"pos": spaces.Box(-10.0, 10.0, (3,), np.float32), "count": spaces.Box(0, 100, (1,), np.int64)}
    )
    action_space = spaces.Discrete(3)

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None) -> tuple[Any, dict[str, Any]]:
        super().reset(seed=seed)
        self.t = 0
        self.offset = float((options or {}).get("offset", 0.0))
        return self._obs(), {"seeded": seed, "offset": self.offset}

    def _obs(self) -> dict[str, np.ndarray]:
        pos = self.np_random.normal(size=3).astype(np.float64) + self.offset  # float64: stored as the space's float32
        return {"pos": pos, "count": np.array([self.t])}

    def step(self, action: int) -> tuple[Any, int, bool, bool, dict[str, Any]]:
        self.t += 1
        terminated = bool(self.np_random.random() < 0.1)
        info = {"t": np.int64(self.t), "x": np.float32(self.np_random.random()), "flag": np.bool_(action == 1)}
        return self._obs(), int(action) - 1, terminated, self.t >= 7, info


class FailingEnv(gym.Env):
    """Fails at its step ``fail_at`` (and when rendered)."""

    observation_space = spaces.Box(-1.0, 1.0, (2,), np.float32)
    action_space = spaces.Box(-1.0, 1.0, (1,), np.float32)

    def __init__(self, fail_at: int | None = 3) -> None:
        self.fail_at = fail_at

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None) -> tuple[Any, dict[str, Any]]:
        super().reset(seed=seed)
        self.t = 0
        return np.zeros(2, np.float32), {}

    def step(self, action: np.ndarray) -> tuple[Any, float, bool, bool, dict[str, Any]]:
        self.t += 1
        if self.t == self.fail_at:
            raise ValueError(f"the env broke at step {self.t}")
        return np.full(2, self.t / 10, np.float32), 0.0, False, False, {}

    def render(self) -> None:
        raise RuntimeError("no screen")


class InfoEnv(gym.Env):
    """
    Rewards and info values of every scalar type that travels packed, with the layout (the reward's type, the info's
    keys and types) changing now and then: an int too large for 64 bits, a string, the dtype of the action received.
    """

    observation_space = spaces.Box(-1.0, 1.0, (3,), np.float32)
    action_space = spaces.Box(-1.0, 1.0, (2,), np.float32)

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None) -> tuple[Any, dict[str, Any]]:
        super().reset(seed=seed)
        self.t = 0
        return self.np_random.uniform(-1, 1, 3).astype(np.float32), {"seeded": seed}

    def step(self, action: np.ndarray) -> tuple[Any, Any, bool, bool, dict[str, Any]]:
        self.t += 1
        t, x = self.t, float(self.np_random.normal())
        rewards = [x, np.float32(x), np.float64(-x), t]
        info: dict[str, Any] = {
            "f": x / 7,
            "f32": np.float32(x / 3),
            "f64": np.float64(np.pi * x) if t % 13 else np.float64("nan"),
            "i": -(2**62) if t % 5 == 0 else t,
            "i64": np.int64(-t),
            "i32": np.int32(t),
            "b": t % 2 == 0,
            "nb": np.bool_(t % 3 == 0),
            "big": 2**70 if t % 9 == 0 else t,  # beyond 64 bits: this answer goes pickled
            "action_itemsize": action.dtype.itemsize,
            "action_sum": float(action.sum()),
        }
        if t % 11 == 0:
            info["note"] = "a string"  # a layout that does not pack
        obs = self.np_random.uniform(-1, 1, 3).astype(np.float32)
        return obs, rewards[(t // 4) % 4], False, t >= 30, info


class BigArrayEnv(FailingEnv):
    def big(self, n: int) -> np.ndarray:
        return np.arange(n, dtype=np.float64)


def _make(env_id: str, **kwargs: Any) -> gym.Env:
    return Monitor(gym.make(env_id, **kwargs))


def assert_same(ours: Any, reference: Any, where: str = "") -> None:
    """Equal values of the same types, recursively (arrays: dtype, shape and values)."""
    if isinstance(reference, dict):  # (DummyVecEnv's Dict observations are OrderedDicts, SubprocVecEnv's and ours dicts)
        assert isinstance(ours, dict), where
    else:
        assert type(ours) is type(reference), f"{where}: {type(ours)} != {type(reference)}"
    if isinstance(reference, dict):
        assert list(ours) == list(reference), where
        for key in reference:
            if key == "t" and where.endswith("['episode']"):
                continue  # Monitor's wall-clock time
            assert_same(ours[key], reference[key], f"{where}[{key!r}]")
    elif isinstance(reference, (list, tuple)):
        assert len(ours) == len(reference), where
        for i, (a, b) in enumerate(zip(ours, reference, strict=True)):
            assert_same(a, b, f"{where}[{i}]")
    elif isinstance(reference, np.ndarray):
        assert ours.dtype == reference.dtype and ours.shape == reference.shape, where
        np.testing.assert_array_equal(ours, reference, err_msg=where)
    else:
        assert ours == reference or (ours != ours and reference != reference), f"{where}: {ours!r} != {reference!r}"


def run_side_by_side(make_ours: Any, make_reference: Any, n_steps: int, seed: int = 3, actions_at: Any = None) -> None:
    """Step both ``n_steps`` times with the same actions (``actions_at(step)``, else sampled), resets with options."""
    ours, reference = make_ours(), make_reference()
    try:
        rng = np.random.default_rng(seed)
        for env in (ours, reference):
            env.seed(seed)
            env.action_space.seed(seed)
        assert_same(ours.reset(), reference.reset(), "reset")
        # (SubprocVecEnv's infos and reset_infos are tuples, VecEnv's declared type and ours lists)
        assert_same(ours.reset_infos, list(reference.reset_infos), "reset_infos")
        for step in range(n_steps):
            if actions_at is None:
                actions = np.stack([reference.action_space.sample() for _ in range(reference.num_envs)])
            else:
                actions = actions_at(step)
            if rng.random() < 0.05:  # a reset in the middle, with options
                options = {"offset": float(step)}
                ours.set_options(options)
                reference.set_options(options)
                assert_same(ours.reset(), reference.reset(), f"reset at {step}")
            obs, rewards, dones, infos = reference.step(actions)
            assert_same(ours.step(actions), (obs, rewards, dones, list(infos)), f"step {step}")
            assert_same(ours.reset_infos, list(reference.reset_infos), f"reset_infos at {step}")
    finally:
        ours.close()
        reference.close()


@pytest.mark.parametrize("first_env_in_process", [True, False])
@pytest.mark.parametrize("env_id", ["CartPole-v1", "Pendulum-v1"])
def test_steps_like_subproc_vec_env(env_id: str, first_env_in_process: bool) -> None:
    """Observations, rewards (their dtype too), dones, infos with terminal observations and time-outs, reset infos."""
    env_fns = [partial(_make, env_id) for _ in range(3)]
    run_side_by_side(
        lambda: SharedMemoryVecEnv(env_fns, start_method=FORK, first_env_in_process=first_env_in_process),
        lambda: SubprocVecEnv(env_fns, start_method=FORK),
        n_steps=450,  # Pendulum's episodes end at 200 steps, CartPole's at random
    )


def test_dict_observations_in_the_space_dtype_like_dummy_vec_env() -> None:
    # DummyVecEnv also stores observations in the space's dtype (the env's pos is float64, the space's float32);
    # its rewards are float32 (ours keep the env's int, as SubprocVecEnv): compare them apart
    env_fns: list[Any] = [DictEnv for _ in range(3)]
    ours, reference = SharedMemoryVecEnv(env_fns, start_method=FORK), DummyVecEnv(env_fns)
    try:
        for env in (ours, reference):
            env.seed(11)
        assert_same(ours.reset(), reference.reset())
        ends = {"terminated": 0, "truncated": 0}
        for _ in range(60):
            actions = np.array([0, 1, 2])
            obs, rewards, dones, infos = ours.step(actions)
            ref_obs, ref_rewards, ref_dones, ref_infos = reference.step(actions)
            assert_same(obs, ref_obs)
            assert obs["pos"].dtype == np.float32 and rewards.dtype == np.int64
            np.testing.assert_array_equal(rewards, ref_rewards)
            assert_same(dones, ref_dones)
            assert_same(infos, ref_infos)
            assert_same(ours.reset_infos, reference.reset_infos)
            for done, info in zip(dones, infos, strict=True):
                if done:
                    ends["truncated" if info["TimeLimit.truncated"] else "terminated"] += 1
                    assert info["terminal_observation"]["pos"].dtype == np.float64  # the env's own observation
        assert ends["terminated"] > 0 and ends["truncated"] > 0  # both kinds of episode end were compared
    finally:
        ours.close()
        reference.close()


def test_messages_larger_than_the_buffer_travel_in_pieces() -> None:
    # 64 bytes cannot hold a Pendulum step's answer, nor a 10000-float array
    env_fns = [partial(_make, "Pendulum-v1") for _ in range(2)]
    run_side_by_side(
        lambda: SharedMemoryVecEnv(env_fns, start_method=FORK, buffer_bytes=64),
        lambda: DummyVecEnv(env_fns),
        n_steps=0,
    )
    env = SharedMemoryVecEnv([BigArrayEnv, BigArrayEnv], start_method=FORK, buffer_bytes=64)
    try:
        env.reset()
        small, big = env.env_method("big", 5), env.env_method("big", n=10_000, indices=[1])
        assert_same(small, [np.arange(5.0), np.arange(5.0)])
        assert_same(big, [np.arange(10_000.0)])
        obs, *_ = env.step(np.zeros((2, 1), np.float32))
        assert_same(obs, np.full((2, 2), 0.1, np.float32))
    finally:
        env.close()


@pytest.mark.parametrize("first_env_in_process", [True, False])
def test_packed_answers_and_raw_actions_keep_types_and_values(
    first_env_in_process: bool, monkeypatch: pytest.MonkeyPatch
) -> None:
    """
    Step answers whose reward and info travel packed, and actions as raw bytes (those of the action space's dtype;
    float64 ones go pickled), give what SubprocVecEnv gives: types, values, NaNs, and the layout changing.
    """
    unpacked, pickled_actions = [], []
    unpack, send = vec_env_module._PackedLayout.unpack, vec_env_module._Endpoint.send

    def counting_unpack(self: Any, *args: Any) -> Any:
        unpacked.append(1)
        return unpack(self, *args)

    def counting_send(self: Any, obj: Any, *args: Any, **kwargs: Any) -> None:
        if isinstance(obj, tuple) and isinstance(obj[0], str) and obj[0] == "step":
            pickled_actions.append(obj[1].dtype)
        send(self, obj, *args, **kwargs)

    # (the main process unpacks the answers and sends the actions; the subprocesses pack and receive them)
    monkeypatch.setattr(vec_env_module._PackedLayout, "unpack", counting_unpack)
    monkeypatch.setattr(vec_env_module._Endpoint, "send", counting_send)
    n_steps, rng, float64_steps = 100, np.random.default_rng(0), []

    def actions_at(step: int) -> np.ndarray:
        actions = rng.uniform(-1, 1, (3, 2)).astype(np.float32)
        if step % 3 == 0:
            float64_steps.append(step)
            return actions.astype(np.float64)  # not the space's dtype
        return actions

    run_side_by_side(
        lambda: SharedMemoryVecEnv([InfoEnv] * 3, start_method=FORK, first_env_in_process=first_env_in_process),
        lambda: SubprocVecEnv([InfoEnv] * 3, start_method=FORK),
        n_steps=n_steps,
        seed=5,
        actions_at=actions_at,
    )
    n_subprocesses = 3 - int(first_env_in_process)
    assert pickled_actions == [np.dtype(np.float64)] * (len(float64_steps) * n_subprocesses)
    assert len(unpacked) > n_steps  # most answers travelled packed


def test_packed_layout_round_trip() -> None:
    """Every packable scalar type comes back with its type and value; other types make a layout that packs nothing."""
    info = {"f": 0.1, "f64": np.float64(-2.5), "f32": np.float32(1 / 3), "i": -7, "i64": np.int64(2**62)}
    info.update({"i32": np.int32(-3), "b": True, "nb": np.bool_(False), "nan": float("nan")})
    layout = vec_env_module._PackedLayout(np.float32(0.25), info, 1024)
    assert layout.fits(np.float32(0.5), dict(info)) and not layout.fits(0.5, info)
    assert not layout.fits(np.float32(0.5), {**info, "extra": 1})
    assert not layout.fits(np.float32(0.5), {**info, "i": np.int64(1)})
    buffer = bytearray(1024)
    assert layout.struct is not None
    layout.struct.pack_into(buffer, 8, np.float32(0.5), True, *info.values())
    assert_same(layout.unpack(buffer, 8), (np.float32(0.5), True, info))
    for unpackable in ({"s": "text"}, {"a": np.zeros(2)}, {"h": np.float16(1.0)}):
        assert not vec_env_module._PackedLayout(1.0, unpackable, 1024).fits(1.0, unpackable)
    assert not vec_env_module._PackedLayout(1.0, info, 8).fits(1.0, info)  # larger than the buffer


def test_attributes_and_methods_by_index() -> None:
    env = SharedMemoryVecEnv([partial(_make, "CartPole-v1") for _ in range(3)], start_method=FORK)
    try:
        assert env.get_attr("spec", indices=[2, 0])[0].id == "CartPole-v1"
        env.set_attr("marker", "b", indices=[1, 2])
        env.set_attr("marker", "a", indices=0)
        assert env.get_attr("marker") == ["a", "b", "b"]
        assert env.get_attr("marker", indices=[2, 0, 1]) == ["b", "a", "b"]
        assert env.env_method("get_wrapper_attr", "marker", indices=[1]) == ["b"]
        assert env.env_is_wrapped(Monitor) == [True, True, True]
        assert env.env_is_wrapped(gym.wrappers.RecordVideo, indices=[0, 2]) == [False, False]
        assert env.has_attr("marker") and not env.has_attr("no_such_attribute")
        with pytest.raises(AttributeError):
            env.get_attr("no_such_attribute", indices=[2])
        assert env.get_attr("marker") == ["a", "b", "b"]  # nothing left behind in a buffer
        assert env.render_mode is None
    finally:
        env.close()


@pytest.mark.parametrize("failing_index", [0, 1])
def test_an_env_error_is_raised_with_its_traceback_and_nothing_is_lost(failing_index: int) -> None:
    env_fns: list[Any] = [partial(FailingEnv, None) for _ in range(3)]
    env_fns[failing_index] = FailingEnv
    env = SharedMemoryVecEnv(env_fns, start_method=FORK)
    try:
        env.reset()
        actions = np.zeros((3, 1), np.float32)
        env.step(actions)
        env.step(actions)
        with pytest.raises(ValueError, match="the env broke at step 3") as caught:
            env.step(actions)
        if failing_index > 0:
            assert any("raised in the subprocess of env 1" in note for note in caught.value.__notes__)
            assert any("test_vec_env.py" in note and "in step" in note for note in caught.value.__notes__)
        # every other env's answer was collected: the next commands get their own answers
        assert env.get_attr("render_mode") == [None, None, None]
        obs, *_ = env.step(actions)  # the failed env goes on (its 4th step)
        assert obs.shape == (3, 2) and obs.dtype == np.float32
    finally:
        env.close()


def test_failing_env_constructor_is_raised() -> None:
    def broken() -> gym.Env:
        raise gym.error.NameNotFound("no such env in the subprocess")

    with pytest.raises(gym.error.NameNotFound, match="no such env"):
        SharedMemoryVecEnv([partial(_make, "CartPole-v1"), broken], start_method=FORK)


def test_spaces_must_match() -> None:
    with pytest.raises(ValueError, match="the same spaces"):
        SharedMemoryVecEnv([partial(_make, "CartPole-v1"), partial(_make, "Pendulum-v1")], start_method=FORK)


def test_an_exited_subprocess_gives_eof_error_not_a_hang() -> None:
    env = SharedMemoryVecEnv([partial(_make, "CartPole-v1") for _ in range(2)], start_method=FORK, spin_seconds=0)
    try:
        env.reset()
        env.processes[0].kill()
        env.processes[0].join()
        start = time.monotonic()
        with pytest.raises(EOFError, match="subprocess of env 1"):
            env.step(np.zeros(2, dtype=np.int64))
        assert time.monotonic() - start < 5
    finally:
        env.close()
    assert not any(process.is_alive() for process in env.processes)


def test_default_start_method_close_and_arguments(monkeypatch: pytest.MonkeyPatch) -> None:
    # the default start method (forkserver on Linux) pickles the channel to the subprocess
    env = make_vec_env("CartPole-v1", n_envs=2, seed=0, vec_env_cls=SharedMemoryVecEnv)
    reference = make_vec_env("CartPole-v1", n_envs=2, seed=0, vec_env_cls=DummyVecEnv)
    assert_same(env.reset(), reference.reset())
    for _ in range(30):
        ours, ref = env.step(np.array([0, 1])), reference.step(np.array([0, 1]))
        assert_same(ours[0], ref[0])
        assert_same(ours[3], ref[3])
    env.close()
    env.close()  # a second close does nothing
    assert not any(process.is_alive() for process in env.processes)

    one = SharedMemoryVecEnv([partial(_make, "CartPole-v1")])  # one env: no subprocess at all
    assert one.processes == [] and one.reset().shape == (1, 4)
    one.close()
    with pytest.raises(ValueError, match="at least one env"):
        SharedMemoryVecEnv([])
    with pytest.raises(ValueError, match="spin_seconds"):
        SharedMemoryVecEnv([partial(_make, "CartPole-v1")], spin_seconds=-1.0)
    with pytest.raises(ValueError, match="buffer_bytes"):
        SharedMemoryVecEnv([partial(_make, "CartPole-v1")], buffer_bytes=0)

    # busy waiting only where every process that steps an env has a core
    env_fns = [partial(_make, "CartPole-v1") for _ in range(2)]
    for cores, first_in_process, spin in [
        (2, True, DEFAULT_SPIN_S),
        (2, False, 0.0),
        (3, False, DEFAULT_SPIN_S),
        (1, True, 0.0),
    ]:
        monkeypatch.setattr(vec_env_module, "_usable_cores", lambda cores=cores: cores)
        env = SharedMemoryVecEnv(env_fns, start_method=FORK, first_env_in_process=first_in_process)
        assert env.spin_seconds == spin
        env.close()
    assert VEC_ENV_CLASSES["shm"] is SharedMemoryVecEnv and VEC_ENV_CLASSES["subproc"] is SubprocVecEnv
    assert sb3_trpo_replay.SharedMemoryVecEnv is SharedMemoryVecEnv  # a public name of the package


def test_fast_pickling_keeps_types_and_values() -> None:
    values = [
        np.float64(0.1),
        np.float32(1 / 3),
        np.float64("nan"),
        np.int64(-(2**62)),
        np.int32(7),
        np.bool_(True),
        np.float16(0.5),  # NumPy's own reducer
        np.arange(12, dtype=np.float32).reshape(3, 4),
        np.arange(12.0).reshape(3, 4)[:, ::2],  # not contiguous: NumPy's own reducer
        np.array(["a", "b"]),
        np.array([1, None], dtype=object),
        np.zeros(3, dtype=[("a", "<f4"), ("b", "<i2")]),
        np.array(5, dtype=np.uint8),
        {"nested": [np.float32(2.5), (np.int64(3), np.zeros((0, 2)))]},
    ]
    for value in values:
        back = pickle.loads(dumps(value))
        assert_same(back, value, repr(value))
    data = dumps(np.ones(3))
    array = pickle.loads(data)
    array[0] = 5.0  # writable, and its own memory
    assert_same(pickle.loads(data), np.ones(3))


def test_training_gives_the_same_agent_as_subproc_vec_env() -> None:
    """TRPOReplay on 2 envs: the same parameters after 3 segments with SharedMemoryVecEnv as with SubprocVecEnv."""

    def train(vec_env_cls: Any) -> dict[str, th.Tensor]:
        env = make_vec_env("Pendulum-v1", n_envs=2, seed=5, vec_env_cls=vec_env_cls, vec_env_kwargs={"start_method": FORK})
        model = TRPOReplay("MlpPolicy", env, n_steps=64, n_vf_updates=2, seed=5, device="cpu")
        model.learn(3 * 128)
        env.close()
        return {name: value.detach().clone() for name, value in model.policy.state_dict().items()}

    ours, reference = train(SharedMemoryVecEnv), train(SubprocVecEnv)
    assert list(ours) == list(reference)
    for name in reference:
        assert th.equal(ours[name], reference[name]), name


def test_train_with_vec_env_shm(tmp_path: Any) -> None:
    """``train --vec-env shm``: the zoo trains on a SharedMemoryVecEnv (its parser knows only dummy and subproc)."""
    import subprocess

    from conftest import subprocess_env

    from sb3_trpo_replay.cli.zoo import _pop_extra_vec_env

    assert _pop_extra_vec_env(["--env", "E", "--vec-env", "shm", "-n", "5"]) == (["--env", "E", "-n", "5"], "shm")
    assert _pop_extra_vec_env(["--vec-env=shm"]) == ([], "shm")
    assert _pop_extra_vec_env(["--vec-env", "subproc"]) == (["--vec-env", "subproc"], None)
    command = [sys.executable, "-m", "sb3_trpo_replay", "train", "--env", "CartPole-v1", "-n", "500", "--vec-env", "shm"]
    command += ["-f", str(tmp_path / "logs"), "--num-threads", "1", "--no-progress-bar"]
    command += ["-params", "n_envs:2", "n_steps:125", "n_vf_updates:2"]
    done = subprocess.run(command, capture_output=True, text=True, timeout=300, cwd=tmp_path, env=subprocess_env())
    assert done.returncode == 0, done.stderr[-3000:]
    assert "--vec-env shm: the training envs are a SharedMemoryVecEnv" in done.stdout
    run_dir = tmp_path / "logs" / "trpo_replay" / "CartPole-v1_1"
    assert (run_dir / "CartPole-v1.zip").is_file()
    assert sorted(path.name for path in run_dir.glob("*.monitor.csv")) == ["0.monitor.csv", "1.monitor.csv"]


def test_checkpoint_is_saved_without_the_env_and_resumes_on_a_new_one(tmp_path: Any) -> None:
    from sb3_trpo_replay.checkpoint import load_checkpoint, save_checkpoint

    env = make_vec_env("CartPole-v1", n_envs=2, seed=1, vec_env_cls=SharedMemoryVecEnv, vec_env_kwargs={"start_method": FORK})
    model = TRPOReplay("MlpPolicy", env, n_steps=32, n_vf_updates=1, seed=1, device="cpu")
    model.learn(64)
    with pytest.warns(UserWarning, match="VecEnv was not saved"):
        save_checkpoint(model, tmp_path / "checkpoint")
    resumed = load_checkpoint(tmp_path / "checkpoint", env=env)
    resumed.learn(64, reset_num_timesteps=False)
    assert resumed.num_timesteps == 128
    env.close()
