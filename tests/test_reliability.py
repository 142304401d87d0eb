"""Exact resume, crash-safe saving, faults and numerical faults, bounded memory."""

import gc
import json
import os
import signal
import subprocess
import sys
import textwrap
import time
import tracemalloc
import zipfile

import cloudpickle
import gymnasium as gym
import numpy as np
import pytest
import torch as th
from conftest import subprocess_env
from gymnasium import spaces
from stable_baselines3 import PPO
from stable_baselines3.common.env_util import make_vec_env
from stable_baselines3.common.monitor import Monitor
from stable_baselines3.common.vec_env import DummyVecEnv, VecFrameStack, VecNormalize

from sb3_trpo_replay import TRPOReplay
from sb3_trpo_replay.checkpoint import CheckpointCallback, latest_checkpoint, load_checkpoint, save_checkpoint

SMALL = dict(n_steps=64, n_vf_updates=5, vf_batch_size=32, n_policy_updates=3)
SMALL_SRC = "dict(n_steps=64, n_vf_updates=5, vf_batch_size=32, n_policy_updates=3)"


def pendulum_env() -> DummyVecEnv:
    return DummyVecEnv([lambda: Monitor(gym.make("Pendulum-v1"))])


def run_python(code: str, cwd, timeout: float = 300) -> str:
    result = subprocess.run(
        [sys.executable, "-c", textwrap.dedent(code)],
        cwd=cwd,
        capture_output=True,
        text=True,
        timeout=timeout,
        check=False,
        env=subprocess_env(),
    )
    assert result.returncode == 0, result.stderr[-3000:]
    return result.stdout


def test_exact_resume_in_a_new_process(tmp_path):
    """N iterations in one go == N/2 iterations, checkpoint, new process, N/2 more: parameter for parameter."""
    n_iterations = 6
    th.set_num_threads(1)
    straight = TRPOReplay("MlpPolicy", pendulum_env(), seed=0, **SMALL)
    straight.learn(64 * n_iterations)

    first_half = TRPOReplay("MlpPolicy", pendulum_env(), seed=0, **SMALL)
    first_half.learn(64 * n_iterations // 2)
    save_checkpoint(first_half, tmp_path / "ckpt")
    del first_half

    run_python(
        f"""
        import torch as th
        th.set_num_threads(1)
        from sb3_trpo_replay.checkpoint import load_checkpoint
        model = load_checkpoint({str(tmp_path / "ckpt")!r})
        model.learn({64 * n_iterations // 2}, reset_num_timesteps=False)
        th.save([p.detach() for p in model.policy.parameters()], {str(tmp_path / "params.pt")!r})
        print(model.num_timesteps, model.rollout_buffer.n_segments)
        """,
        cwd=tmp_path,
    )
    resumed = th.load(tmp_path / "params.pt")
    for expected, got in zip(straight.policy.parameters(), resumed, strict=True):
        th.testing.assert_close(got, expected.detach(), rtol=0, atol=0)


def test_mujoco_env_state_continues_exactly(tmp_path):
    """MuJoCo envs pickle without their simulation state; the checkpoint restores qpos/qvel/np_random."""
    env = make_vec_env("Hopper-v5", n_envs=2, seed=0)
    model = TRPOReplay("MlpPolicy", env, seed=0, **SMALL)
    model.learn(64 * 2)
    save_checkpoint(model, tmp_path / "ckpt")
    restored = load_checkpoint(tmp_path / "ckpt").get_env()
    assert restored is not None
    rng = np.random.default_rng(0)
    for _ in range(1100):  # past episode ends and time limits
        action = rng.uniform(-1, 1, size=(2, 3))
        expected, got = env.step(action), restored.step(action)
        np.testing.assert_array_equal(got[0], expected[0])
        np.testing.assert_array_equal(got[1], expected[1])
        np.testing.assert_array_equal(got[2], expected[2])


def test_a_vecnormalize_env_resumes_exactly(tmp_path):
    """
    VecNormalize pickles without the env it wraps and its running returns, and no VecEnvWrapper pickles its class's
    members: the checkpoint keeps the wrappers apart and puts them back together.
    """

    def env() -> VecNormalize:
        return VecNormalize(VecFrameStack(DummyVecEnv([lambda: Monitor(gym.make("Pendulum-v1"))]), 2), norm_obs=False)

    th.set_num_threads(1)
    kwargs = dict(SMALL, scale_rewards=False)  # (VecNormalize scales the rewards)
    straight = TRPOReplay("MlpPolicy", env(), seed=0, **kwargs)
    straight.learn(64 * 4)
    half = TRPOReplay("MlpPolicy", env(), seed=0, **kwargs)
    half.learn(64 * 2)
    save_checkpoint(half, tmp_path / "ckpt")
    resumed = load_checkpoint(tmp_path / "ckpt")
    resumed.learn(64 * 2, reset_num_timesteps=False)
    for expected, got in zip(straight.policy.parameters(), resumed.policy.parameters(), strict=True):
        th.testing.assert_close(got, expected, rtol=0, atol=0)
    normalizer, expected_normalizer = resumed.get_vec_normalize_env(), straight.get_vec_normalize_env()
    assert normalizer is not None and expected_normalizer is not None
    np.testing.assert_array_equal(normalizer.ret_rms.var, expected_normalizer.ret_rms.var)
    np.testing.assert_array_equal(normalizer.returns, expected_normalizer.returns)
    assert isinstance(normalizer.venv, VecFrameStack) and normalizer.venv.class_attributes
    # a checkpoint written before the wrappers were kept apart (env.pkl: the pickled VecEnv itself) still loads
    plain = TRPOReplay("MlpPolicy", DummyVecEnv([lambda: gym.make("Pendulum-v1")]), seed=0, **SMALL)
    plain.learn(64)
    save_checkpoint(plain, tmp_path / "old")
    (tmp_path / "old" / "env.pkl").write_bytes(cloudpickle.dumps(plain.get_env()))
    load_checkpoint(tmp_path / "old").learn(64, reset_num_timesteps=False)


def test_monitor_files_continue_from_the_checkpoint(tmp_path):
    """Monitor log files are re-opened in append mode, cut back to the checkpoint: no episode is logged twice."""
    env = make_vec_env("Pendulum-v1", n_envs=1, seed=0, monitor_dir=str(tmp_path / "monitor"))
    straight = TRPOReplay("MlpPolicy", env, seed=0, **SMALL)
    straight.learn(64 * 10)
    env.close()
    expected = (tmp_path / "monitor" / "0.monitor.csv").read_text().splitlines()

    env = make_vec_env("Pendulum-v1", n_envs=1, seed=0, monitor_dir=str(tmp_path / "monitor2"))
    model = TRPOReplay("MlpPolicy", env, seed=0, **SMALL)
    model.learn(64 * 4)
    save_checkpoint(model, tmp_path / "ckpt")
    model.learn(64 * 3, reset_num_timesteps=False)  # "crashes" later: these episodes must not stay in the log
    env.close()
    resumed = load_checkpoint(tmp_path / "ckpt")
    resumed.learn(64 * 6, reset_num_timesteps=False)
    resumed.get_env().close()
    got = (tmp_path / "monitor2" / "0.monitor.csv").read_text().splitlines()
    assert len(got) == len(expected) == 2 + 64 * 10 // 200
    for got_line, expected_line in zip(got[2:], expected[2:], strict=True):  # r, l, t (wall time differs)
        assert got_line.split(",")[:2] == expected_line.split(",")[:2]


def test_checkpoint_callback_saves_prunes_and_resumes(tmp_path):
    model = TRPOReplay("MlpPolicy", pendulum_env(), seed=0, **SMALL)
    callback = CheckpointCallback(save_freq=64 * 2, save_path=tmp_path, name_prefix="run", keep_last=2)
    model.learn(64 * 7, callback=callback)
    names = sorted(p.name for p in tmp_path.iterdir())
    assert names == ["run_384_steps", "run_448_steps"]  # every 2 iterations, the final one, the newest 2 kept
    latest = latest_checkpoint(tmp_path)
    assert latest is not None and latest.name == "run_448_steps"
    meta = json.loads((latest / "meta.json").read_text())
    assert meta == {"num_timesteps": 448, "env_saved": True, "n_updates": 7}
    resumed = load_checkpoint(latest)
    assert resumed.num_timesteps == 448 and resumed.rollout_buffer.n_segments == 3
    resumed.learn(64, reset_num_timesteps=False)
    assert resumed.num_timesteps == 512
    # A fresh env instead of the pickled one: fresh episodes, everything else restored
    fresh = load_checkpoint(latest, env=pendulum_env())
    assert fresh._last_obs is None and fresh.rollout_buffer.n_segments == 3


def test_replay_buffer_save_load_and_mismatch(tmp_path):
    model = TRPOReplay("MlpPolicy", "Pendulum-v1", seed=0, **SMALL)
    model.learn(64 * 2)
    model.save_replay_buffer(tmp_path / "buffer")
    other = TRPOReplay("MlpPolicy", "Pendulum-v1", seed=1, **SMALL)
    other.load_replay_buffer(tmp_path / "buffer.pkl")
    np.testing.assert_array_equal(other.rollout_buffer.observations, model.rollout_buffer.observations)
    assert other.rollout_buffer.n_segments == 2
    with pytest.raises(ValueError, match="does not fit"):
        TRPOReplay("MlpPolicy", "Pendulum-v1", n_steps=32, n_vf_updates=1).load_replay_buffer(tmp_path / "buffer.pkl")


@pytest.mark.parametrize("kill_at", [1, 2, 3, 4, 5])
def test_killed_during_saves_leaves_the_previous_files_intact(tmp_path, kill_at):
    """
    SIGKILL a process inside an atomic write, right before its ``kill_at``-th rename of a save round (the model,
    the checkpoint's files in its temporary folder, the old checkpoint moved aside, the new one moved in): the
    newest complete files always load.
    """
    code = f"""
        import os, signal
        import torch as th
        th.set_num_threads(1)
        from sb3_trpo_replay import TRPOReplay
        from sb3_trpo_replay.checkpoint import save_checkpoint
        model = TRPOReplay("MlpPolicy", "Pendulum-v1", seed=0, **{SMALL_SRC})
        model.learn(64)

        def save_round(i):
            model.save("model.zip")
            save_checkpoint(model, "ckpt_dir/checkpoint_%d_steps" % (i % 3))

        for i in range(3):
            save_round(i)
        # The 4th round replaces existing files; the kill lands after a temporary file is complete, before it is renamed
        replace, calls = os.replace, []

        def killing_replace(source, target):
            calls.append(target)
            if len(calls) == {kill_at}:
                print("killed before", target, flush=True)
                os.kill(os.getpid(), signal.SIGKILL)
            return replace(source, target)

        os.replace = killing_replace
        save_round(3)
        print("not killed", calls)
    """
    result = subprocess.run(
        [sys.executable, "-c", textwrap.dedent(code)],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        timeout=300,
        env=subprocess_env(),
    )
    assert result.returncode == -signal.SIGKILL, result.stdout + result.stderr[-3000:]
    assert "killed before" in result.stdout
    leftovers = [path.name for path in tmp_path.rglob(".*") if ".tmp-" in path.name or ".old-" in path.name]
    assert leftovers, "the kill did not land inside an atomic write"
    TRPOReplay.load(tmp_path / "model.zip")
    latest = latest_checkpoint(tmp_path / "ckpt_dir")
    assert latest is not None and latest.name == "checkpoint_2_steps"
    load_checkpoint(latest)
    if (tmp_path / "ckpt_dir" / "checkpoint_0_steps").exists():  # gone only when killed between the two renames
        load_checkpoint(tmp_path / "ckpt_dir" / "checkpoint_0_steps")
    else:
        assert kill_at == 5


class RaisingEnv(gym.Env):
    observation_space = spaces.Box(-1, 1, (2,), np.float32)
    action_space = spaces.Box(-1, 1, (1,), np.float32)

    def __init__(self, fail_at: int):
        self.fail_at, self.t = fail_at, 0

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        return np.zeros(2, np.float32), {}

    def step(self, action):
        self.t += 1
        if self.t == self.fail_at:
            raise ConnectionError("simulator went away")
        return np.zeros(2, np.float32), 0.0, False, False, {}


def test_env_exception_names_env_and_step_and_leaves_checkpoints_intact(tmp_path):
    env = DummyVecEnv([lambda: RaisingEnv(10**9), lambda: RaisingEnv(64 * 2 + 5)])
    model = TRPOReplay("MlpPolicy", env, seed=0, **SMALL)
    callback = CheckpointCallback(save_freq=64, save_path=tmp_path, keep_last=None)
    with pytest.raises(ConnectionError, match="simulator went away") as info:
        model.learn(2 * 64 * 4, callback=callback)
    notes = "\n".join(getattr(info.value, "__notes__", []))
    assert "env index 1 at rollout step 4" in notes
    assert model.rollout_buffer.n_segments == 2
    latest = latest_checkpoint(tmp_path)
    assert latest is not None and latest.name == "checkpoint_256_steps"
    assert load_checkpoint(latest, env=DummyVecEnv([lambda: RaisingEnv(10**9)] * 2)).num_timesteps == 256


def test_load_errors(tmp_path):
    model = TRPOReplay("MlpPolicy", "Pendulum-v1", seed=0, **SMALL)
    model.save(tmp_path / "model.zip")
    data = (tmp_path / "model.zip").read_bytes()
    (tmp_path / "truncated.zip").write_bytes(data[: len(data) // 2])
    with pytest.raises(ValueError, match="truncated, corrupt or foreign"):
        TRPOReplay.load(tmp_path / "truncated.zip")
    with zipfile.ZipFile(tmp_path / "foreign.zip", "w") as archive:
        archive.writestr("hello.txt", "not a model")
    with pytest.raises(ValueError, match="truncated, corrupt or foreign"):
        TRPOReplay.load(tmp_path / "foreign.zip")
    PPO("MlpPolicy", "Pendulum-v1", n_steps=64).save(tmp_path / "ppo.zip")
    with pytest.raises(ValueError, match="saved by another algorithm"):
        TRPOReplay.load(tmp_path / "ppo.zip")
    with pytest.raises(ValueError, match="Observation spaces do not match"):
        TRPOReplay.load(tmp_path / "model.zip", env=gym.make("MountainCarContinuous-v0"))


def test_save_without_suffix_and_no_leftovers(tmp_path):
    model = TRPOReplay("MlpPolicy", "Pendulum-v1", seed=0, **SMALL)
    model.save(tmp_path / "agent")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["agent.zip"]


# --- numerical faults ---


def test_singular_and_non_finite_kfac_factors(recwarn):
    model = TRPOReplay("MlpPolicy", "Pendulum-v1", seed=0, **SMALL)
    model.learn(64 * 2)
    first = model.policy.mlp_extractor.policy_net[0]
    state = model.actor_optimizer.state[first.weight]
    state["A"].zero_()  # singular: only the damping remains
    model.learn(64, reset_num_timesteps=False)
    state = model.actor_optimizer.state[first.weight]
    state["G"][0, 0] = float("inf")
    state["QG"][0, 0] = float("nan")
    model.learn(64, reset_num_timesteps=False)
    assert any("not finite" in str(w.message) for w in recwarn)
    # (one iteration: its train() values are still in the logger) the broken factors' steps took the plain gradient
    assert model.logger.name_to_value["train/kfac_fallbacks"] >= 1
    for param in model.policy.parameters():
        assert th.isfinite(param).all()
    # the broken factor was replaced by fresh statistics
    assert th.isfinite(model.actor_optimizer.state[first.weight]["G"]).all()


def test_critic_returning_inf_stops_with_a_clear_error():
    model = TRPOReplay("MlpPolicy", "Pendulum-v1", seed=0, **SMALL)
    with th.no_grad():
        model.policy.value_net.bias.fill_(float("inf"))
    before = [p.detach().clone() for p in model.policy.actor_parameters()]
    with pytest.raises(RuntimeError, match="Non-finite critic loss"):
        model.learn(64)
    for param, old in zip(model.policy.actor_parameters(), before, strict=True):
        th.testing.assert_close(param.detach(), old)


class HugeRewardEnv(gym.Env):
    observation_space = spaces.Box(-1, 1, (3,), np.float32)
    action_space = spaces.Box(-1, 1, (1,), np.float32)

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        return self.observation_space.sample(), {}

    def step(self, action):
        return self.observation_space.sample(), 1e12 * float(action[0]), False, False, {}


def test_reward_of_1e12_trains_without_nan():
    model = TRPOReplay("MlpPolicy", DummyVecEnv([HugeRewardEnv]), seed=0, **SMALL)
    model.learn(64 * 3)
    for param in model.policy.parameters():
        assert th.isfinite(param).all()


def test_memory_is_flat_over_200_iterations():
    def live_tensors() -> int:  # (tracemalloc does not see torch's storage: count the tensors instead)
        gc.collect()
        return sum(isinstance(thing, th.Tensor) for thing in gc.get_objects())

    model = TRPOReplay("MlpPolicy", "CartPole-v1", seed=0, n_steps=8, n_vf_updates=1, vf_batch_size=8, n_policy_updates=1)
    model.learn(8 * 20)
    tracemalloc.start()
    model.learn(8 * 20, reset_num_timesteps=False)
    after_20, _ = tracemalloc.get_traced_memory()
    tensors_20 = live_tensors()
    model.learn(8 * 180, reset_num_timesteps=False)
    after_200, _ = tracemalloc.get_traced_memory()
    tensors_200 = live_tensors()
    tracemalloc.stop()
    assert model._n_updates == 220
    # 90 KB grew here (SB3's info buffers filling up); a copy of one segment per iteration kept (its arrays with
    # their headers, about 2 KB) would add about 360 KB, and one tensor kept per iteration 180 tensors
    assert after_200 - after_20 < 200_000, (after_20, after_200)
    assert tensors_200 - tensors_20 < 20, (tensors_20, tensors_200)


def test_killed_train_run_resumes_from_its_last_checkpoint(tmp_path, capsys, monkeypatch):
    """The documented workflow: `train --save-freq N`, the process dies, `resume RUN_DIR` finishes the run."""
    command = [sys.executable, "-m", "sb3_trpo_replay", "train", "--env", "Pendulum-v1", "-n", "3000", "--seed", "0"]
    command += ["-f", str(tmp_path / "logs"), "--save-freq", "400", "--no-progress-bar"]
    command += ["-params", "n_steps:200", "n_vf_updates:5", "vf_batch_size:100", "n_policy_updates:3"]
    process = subprocess.Popen(
        command, cwd=tmp_path, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=subprocess_env()
    )
    run_dir = tmp_path / "logs" / "trpo_replay" / "Pendulum-v1_1"
    deadline = time.monotonic() + 240  # a polling limit, not a speed check
    while latest_checkpoint(run_dir, "rl_model") is None and time.monotonic() < deadline and process.poll() is None:
        time.sleep(0.2)
    os.kill(process.pid, signal.SIGKILL)
    process.wait()
    checkpoint = latest_checkpoint(run_dir, "rl_model")
    assert checkpoint is not None, "no checkpoint was written"
    assert not (run_dir / "Pendulum-v1.zip").exists()
    written_by_train = sorted(path.name for path in run_dir.glob("rl_model_*_steps*"))

    resumed = subprocess.run(
        [sys.executable, "-m", "sb3_trpo_replay", "resume", str(run_dir), "--no-progress-bar"],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        timeout=300,
        check=False,
        env=subprocess_env(),
    )
    assert resumed.returncode == 0, resumed.stderr[-3000:]
    assert f"from {checkpoint.name}" in resumed.stdout
    # resume keeps train's checkpoints and writes its own as train does: all kept, each with its model alone beside
    kept = sorted(path.name for path in run_dir.glob("rl_model_*_steps*"))
    assert set(written_by_train) <= set(kept) and "rl_model_3000_steps" in kept and "rl_model_3000_steps.zip" in kept
    model = TRPOReplay.load(run_dir / "Pendulum-v1.zip")
    assert model.num_timesteps == 3000
    assert (run_dir / "learning_curve.png").is_file()
    monitor_lines = (run_dir / "0.monitor.csv").read_text().splitlines()
    assert len(monitor_lines) == 2 + 3000 // 200  # every episode once, none twice

    # resume again: nothing to train, and the run's final model stays as it is
    from sb3_trpo_replay.cli.main import main

    final = (run_dir / "Pendulum-v1.zip").read_bytes()
    assert main(["resume", str(run_dir), "-n", "2000"]) == 0
    assert "Nothing to train" in capsys.readouterr().out and (run_dir / "Pendulum-v1.zip").read_bytes() == final
    # a namespaced task id (the MinAtar entries') gets the zoo's file name, which `zoo enjoy` reads
    import sb3_trpo_replay.cli.resume as resume_command

    settings = resume_command._run_settings(run_dir)
    monkeypatch.setattr(resume_command, "_run_settings", lambda _: ("MinAtar/Breakout-v1", *settings[1:]))
    assert main(["resume", str(run_dir), "-n", "3200", "--no-progress-bar"]) == 0
    assert (run_dir / "MinAtar-Breakout-v1.zip").is_file() and not (run_dir / "MinAtar").exists()
    monkeypatch.undo()
    # bad input: one line, exit 2, nothing written
    for argv, message in (
        (["-n", "-5"], "-n/--n-timesteps must be at least 1"),
        (["--save-freq", "-3"], "--save-freq must be at least 1"),
    ):
        assert main(["resume", str(run_dir), *argv]) == 2
        assert message in capsys.readouterr().err
    newest = latest_checkpoint(run_dir, "rl_model")
    (newest / "env.pkl").rename(tmp_path / "env.pkl")
    assert main(["resume", str(run_dir)]) == 2
    assert "holds no pickled env" in capsys.readouterr().err
    (tmp_path / "env.pkl").rename(newest / "env.pkl")
    (newest / "model.zip").write_bytes((newest / "model.zip").read_bytes()[:100])
    assert main(["resume", str(run_dir)]) == 2
    assert f"cannot resume from {newest}" in capsys.readouterr().err
    assert (run_dir / "Pendulum-v1.zip").read_bytes() == final


def test_a_stale_temporary_folder_of_the_same_pid_does_not_block_a_save(tmp_path):
    # A save killed in a container restarts with the same pid: its leftover temporary name must not collide
    model = TRPOReplay("MlpPolicy", pendulum_env(), seed=0, **SMALL)
    (tmp_path / f".ckpt.tmp-{os.getpid()}").mkdir()
    (tmp_path / f".ckpt.old-{os.getpid()}").mkdir()
    (tmp_path / f".ckpt.old-{os.getpid()}" / "file").write_text("left by a killed save")
    save_checkpoint(model, tmp_path / "ckpt")
    save_checkpoint(model, tmp_path / "ckpt")  # (over the first: the old folder moved aside under a fresh name)
    assert latest_checkpoint(tmp_path) is None and load_checkpoint(tmp_path / "ckpt").num_timesteps == 0


def test_resume_of_a_vecnormalize_run_writes_its_statistics_where_the_zoo_reads_them(tmp_path, capsys):
    import pickle

    from sb3_trpo_replay.cli.main import main

    run_dir = tmp_path / "logs" / "trpo_replay" / "Pendulum-v1_1"
    train = ["train", "--env", "Pendulum-v1", "-n", "400", "-f", str(tmp_path / "logs"), "--save-freq", "200"]
    train += ["--eval-freq", "-1", "--no-progress-bar", "-params", "normalize:True", "n_steps:100", "n_vf_updates:2"]
    with pytest.warns(UserWarning):  # (normalised twice: the point here is the statistics' file)
        assert main(train) == 0
        assert main(["resume", str(run_dir), "-n", "600", "--no-progress-bar"]) == 0
    with open(run_dir / "Pendulum-v1" / "vecnormalize.pkl", "rb") as file:
        statistics = pickle.load(file)
    assert statistics.obs_rms.count > 600  # the resumed run's, not the 400 steps' that train wrote


def test_load_adds_zip_as_sb3_does(tmp_path):
    # (SB3's rule: `run.v2` -> `run.v2.zip` when `run.v2` does not exist; before, only for a path without suffix)
    TRPOReplay("MlpPolicy", "Pendulum-v1", seed=0, **SMALL).save(tmp_path / "run.v2.zip")
    assert TRPOReplay.load(tmp_path / "run.v2").n_steps == 64
