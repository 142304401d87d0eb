"""MinAtar as SB3 image tasks: the observation wrapper, MinAtar's network, the registration, TRPOReplay's
CnnPolicy on a MinAtar game (uint8 storage, save / load) and ``zoo train`` on the hyperparameter file's entry."""

from __future__ import annotations

import subprocess
import sys

import gymnasium as gym
import numpy as np
import pytest
import torch as th
from conftest import MINATAR_ENVS, REPO_ROOT, subprocess_env
from gymnasium import spaces

pytest.importorskip("minatar")

from stable_baselines3.common.env_util import make_vec_env
from stable_baselines3.common.preprocessing import is_image_space

from sb3_trpo_replay import TRPOReplay
from sb3_trpo_replay.minatar import (
    MAX_EPISODE_STEPS,
    MinAtarCNN,
    MinAtarImage,
    register_minatar_envs,
)


def test_wrapper_makes_a_channel_first_uint8_image_of_the_grid():
    raw = gym.make("MinAtar/Breakout-v1")
    env = MinAtarImage(gym.make("MinAtar/Breakout-v1"))
    assert env.observation_space == spaces.Box(0, 255, (4, 10, 10), np.uint8)
    assert is_image_space(env.observation_space)
    grid, _ = raw.reset(seed=3)
    image, _ = env.reset(seed=3)
    assert image.dtype == np.uint8 and set(np.unique(image)) <= {0, 255}
    for channel in range(4):
        assert np.array_equal(image[channel] == 255, grid[..., channel])
    with pytest.raises(TypeError, match="height, width, channels"):
        MinAtarImage(gym.make("CartPole-v1"))


def test_minatar_cnn():
    space = spaces.Box(0, 255, (6, 10, 10), np.uint8)
    extractor = MinAtarCNN(space)
    assert extractor(th.zeros(5, 6, 10, 10)).shape == (5, 128)
    assert isinstance(extractor.cnn[0], th.nn.Conv2d) and extractor.cnn[0].kernel_size == (3, 3)
    with pytest.raises(ValueError, match="at least 3x3"):
        MinAtarCNN(spaces.Box(0, 255, (6, 2, 2), np.uint8))


def test_registration_is_idempotent_with_a_time_limit():
    assert register_minatar_envs() == []  # done at import
    for env_id in MINATAR_ENVS:
        assert gym.spec(env_id).max_episode_steps == MAX_EPISODE_STEPS
    assert gym.make("MinAtar/Breakout-v1").action_space == spaces.Discrete(3)  # minimal action set
    assert gym.make("MinAtar/Breakout-v0").action_space == spaces.Discrete(6)


def test_trpo_replay_cnn_policy_on_minatar(tmp_path):
    env = make_vec_env("MinAtar/SpaceInvaders-v1", n_envs=2, seed=0, wrapper_class=MinAtarImage)
    model = TRPOReplay(
        "CnnPolicy",
        env,
        n_steps=50,
        n_vf_updates=2,
        vf_batch_size=64,
        n_policy_updates=2,
        seed=0,
        policy_kwargs=dict(features_extractor_class=MinAtarCNN),
    )
    model.learn(300)
    buffer = model.rollout_buffer
    assert buffer.observations.dtype == np.uint8 and buffer.n_segments == 3
    obs = env.reset()
    actions, _ = model.predict(obs, deterministic=True)
    model.save(tmp_path / "model.zip")
    loaded = TRPOReplay.load(tmp_path / "model.zip", device="cpu")
    assert isinstance(loaded.policy.features_extractor, MinAtarCNN)
    assert np.array_equal(loaded.predict(obs, deterministic=True)[0], actions)


def test_zoo_train_on_the_minatar_entry(tmp_path):
    command = [sys.executable, "-m", "sb3_trpo_replay", "zoo", "train", "--env", "MinAtar/Breakout-v1", "-n", "1000"]
    command += ["-f", str(tmp_path), "--eval-freq", "-1", "--hyperparams", "n_vf_updates:2", "n_policy_updates:1"]
    done = subprocess.run(command, cwd=REPO_ROOT, env=subprocess_env(), capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr[-3000:]
    assert (tmp_path / "trpo_replay" / "MinAtar-Breakout-v1_1" / "MinAtar-Breakout-v1.zip").is_file()


def test_baselines_get_the_zoo_atari_entry_adapted_to_minatar(tmp_path):
    import yaml

    from sb3_trpo_replay.benchmark.runner import execute_run, minatar_zoo_entry, zoo_config_file
    from sb3_trpo_replay.benchmark.suites import make_custom_suite

    atari = {
        "env_wrapper": ["AtariWrapper"],
        "frame_stack": 4,
        "policy": "CnnPolicy",
        "n_envs": 8,
        "policy_kwargs": "dict(a=1)",
    }
    entry, note = minatar_zoo_entry({"atari": atari}, 1000)
    assert "frame_stack" not in entry and entry["env_wrapper"] == ["sb3_trpo_replay.minatar.MinAtarImage"]
    assert entry["n_envs"] == 8 and entry["n_timesteps"] == 1000 and "tuned `atari` entry" in note
    assert entry["policy_kwargs"].startswith("dict(a=1, features_extractor_class=__import__(")
    entry, note = minatar_zoo_entry({}, 1000)  # sb3-contrib TRPO: no Atari entry in the zoo
    assert (
        entry["policy"] == "CnnPolicy"
        and "defaults" in note
        and eval(entry["policy_kwargs"]) == {"features_extractor_class": MinAtarCNN}
    )
    with pytest.raises(ValueError, match="policy_kwargs"):
        minatar_zoo_entry({"atari": {"policy_kwargs": "{'a': 1}"}}, 1000)

    assert "atari" in yaml.safe_load(zoo_config_file("a2c").read_text())
    suite = make_custom_suite(
        "unit",
        ["a2c"],
        ["MinAtar/Breakout-v1"],
        [0],
        320,
        {"eval_freq": 160, "n_eval_episodes": 1, "n_final_eval_episodes": 1},
    )
    (spec,) = suite.runs
    summary = execute_run(spec, spec.run_dir(tmp_path))
    assert summary["num_timesteps"] >= 320 and summary["config"]["n_envs"] == 16
    assert summary["config"]["hyperparams_entry"] == "MinAtar/Breakout-v1"
    assert "MinAtarCNN" in summary["config"]["hyperparams_entry_note"]


def test_the_command_line_s_task_check_knows_the_minatar_tasks():
    # (`benchmark speed --env MinAtar/Breakout-v1` and runs named on the command line check their tasks with it;
    # before, in a process that had not imported sb3_trpo_replay.minatar: "Namespace MinAtar not found")
    code = "from sb3_trpo_replay.cli.zoo import check_env_id; check_env_id('MinAtar/Breakout-v1'); print('known')"
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=subprocess_env(), check=False)
    assert result.returncode == 0 and "known" in result.stdout, result.stderr[-2000:]


def test_minatar_s_own_registration_gets_the_time_limit():
    # minatar.gym.register_envs() registers the tasks without a time limit; ours replaces those entries
    from minatar.gym import register_envs

    from sb3_trpo_replay.minatar import MAX_EPISODE_STEPS, register_minatar_envs

    ours = {env_id: spec for env_id, spec in gym.registry.items() if env_id.startswith("MinAtar/")}
    try:
        for env_id in ours:
            gym.registry.pop(env_id)
        register_envs()
        assert gym.spec("MinAtar/Breakout-v1").max_episode_steps is None
        assert "MinAtar/Breakout-v1" in register_minatar_envs()
        assert gym.spec("MinAtar/Breakout-v1").max_episode_steps == MAX_EPISODE_STEPS
        assert register_minatar_envs() == []  # (idempotent)
    finally:  # (the other tests of this process see the registry as it was)
        gym.registry.update(ours)
