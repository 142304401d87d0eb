"""CnnPolicy: TRPOReplay on image observations (NatureCNN features), uint8 images in the buffer, save/load."""

import shutil
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
import torch as th
from conftest import edit_model_data
from gymnasium import spaces
from stable_baselines3.common.envs import FakeImageEnv
from stable_baselines3.common.evaluation import evaluate_policy
from stable_baselines3.common.torch_layers import BaseFeaturesExtractor, NatureCNN

from sb3_trpo_replay import TRPOReplay
from sb3_trpo_replay.policies import CnnTRPOReplayPolicy

SMALL = dict(n_steps=64, n_vf_updates=3, vf_batch_size=32, n_policy_updates=2)
#: The settings that learn SideImageEnv (docs/benchmarks/logits/measure.py uses them too)
IMAGE_TASK = dict(n_steps=200, n_vf_updates=10, vf_batch_size=200)


class SideImageEnv(gym.Env):
    """A bright square on the left or the right half of a 36x36 image; the action names the side (reward 1)."""

    observation_space = spaces.Box(0, 255, (36, 36, 1), np.uint8)
    action_space = spaces.Discrete(2)

    def __init__(self, ep_length: int = 20):
        self.ep_length = ep_length

    def _obs(self) -> np.ndarray:
        self.side = int(self.np_random.integers(2))
        image = np.zeros((36, 36, 1), np.uint8)
        row, col = int(self.np_random.integers(0, 26)), int(self.np_random.integers(0, 8)) + 18 * self.side
        image[row : row + 10, col : col + 10] = 255
        return image

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self.t = 0
        return self._obs(), {}

    def step(self, action):
        reward = float(int(action) == self.side)
        self.t += 1
        return self._obs(), reward, False, self.t >= self.ep_length, {}


class TinyCNN(BaseFeaturesExtractor):
    """One strided convolution and a linear layer: NatureCNN's shape, a fraction of its cost."""

    def __init__(self, observation_space: spaces.Box, features_dim: int = 32):
        super().__init__(observation_space, features_dim)
        n_channels = observation_space.shape[0]
        self.cnn = th.nn.Sequential(th.nn.Conv2d(n_channels, 8, kernel_size=4, stride=4), th.nn.ReLU(), th.nn.Flatten())
        with th.no_grad():
            n_flatten = self.cnn(th.as_tensor(observation_space.sample()[None]).float()).shape[1]
        self.linear = th.nn.Sequential(th.nn.Linear(n_flatten, features_dim), th.nn.ReLU())

    def forward(self, observations: th.Tensor) -> th.Tensor:
        return self.linear(self.cnn(observations))


def test_cnn_policy_uses_nature_cnn_by_default():
    model = TRPOReplay("CnnPolicy", SideImageEnv(), seed=0, **SMALL)
    assert isinstance(model.policy, CnnTRPOReplayPolicy)
    assert isinstance(model.policy.pi_features_extractor, NatureCNN)
    assert model.policy.pi_features_extractor is not model.policy.vf_features_extractor


def test_cnn_policy_learns_an_image_task():
    model = TRPOReplay("CnnPolicy", SideImageEnv(), seed=0, policy_kwargs=dict(features_extractor_class=TinyCNN), **IMAGE_TASK)
    before, _ = evaluate_policy(model, model.get_env(), n_eval_episodes=10, deterministic=True)
    model.learn(3000)
    after, _ = evaluate_policy(model, model.get_env(), n_eval_episodes=10, deterministic=True)
    assert before < 15 and after >= 17  # out of 20; chance is 10


def test_images_stay_uint8_in_the_buffer():
    env = FakeImageEnv(screen_height=36, screen_width=36, n_channels=3, discrete=True)
    model = TRPOReplay("CnnPolicy", env, seed=0, **SMALL)
    buffer = model.rollout_buffer
    assert buffer.observations.dtype == np.uint8 and buffer.terminal_observations.dtype == np.uint8
    n_slots = model.replay_segments + 1
    assert buffer.observations.nbytes == n_slots * 64 * 1 * 3 * 36 * 36  # one byte per pixel (channels first)
    model.learn(64 * 2)
    assert buffer.observations[buffer.segment_slots[-1]].max() > 1  # raw pixels, not scaled to [0, 1]


@pytest.mark.parametrize("discrete", [True, False])
def test_cnn_policy_save_load(tmp_path, discrete):
    env = FakeImageEnv(screen_height=36, screen_width=36, n_channels=1, discrete=discrete)
    model = TRPOReplay("CnnPolicy", env, seed=0, **SMALL)
    model.learn(64 * 2)
    obs = model.env.reset()
    expected, _ = model.predict(obs, deterministic=True)
    model.save(tmp_path / "cnn")
    loaded = TRPOReplay.load(tmp_path / "cnn", env=model.get_env())
    got, _ = loaded.predict(obs, deterministic=True)
    np.testing.assert_array_equal(got, expected)
    for key, value in model.actor_optimizer.state_dict()["state"].items():
        for name, tensor in value.items():
            if isinstance(tensor, th.Tensor):
                assert th.equal(loaded.actor_optimizer.state_dict()["state"][key][name], tensor)
    loaded.learn(64, reset_num_timesteps=False)


def _convs(model) -> list[th.nn.Conv2d]:
    return [layer for layer in model.actor_optimizer.layers if isinstance(layer, th.nn.Conv2d)]


def test_convolutions_preconditioned_by_default():
    env = FakeImageEnv(screen_height=36, screen_width=36, n_channels=1, discrete=True)
    off = TRPOReplay("CnnPolicy", env, seed=0, kfac_kwargs=dict(precondition_conv=False), **SMALL)
    assert not _convs(off)
    model = TRPOReplay("CnnPolicy", env, seed=0, **SMALL)
    convs = _convs(model)
    assert len(convs) == 3  # NatureCNN's
    model.learn(64 * 3)
    assert all("A" in model.actor_optimizer.state[conv.weight] for conv in convs)
    assert all(th.isfinite(p).all() for p in model.policy.parameters())


class ImageAndVectorEnv(gym.Env):
    """Dict observations with an image key and a vector key, any action space (reward: the image's mean)."""

    observation_space = spaces.Dict(
        {"img": spaces.Box(0, 255, (1, 36, 36), np.uint8), "vec": spaces.Box(-1.0, 1.0, (3,), np.float32)}
    )

    def __init__(self, action_space: spaces.Space):
        self.action_space = action_space

    def _obs(self):
        return self.observation_space.sample()

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self.observation_space.seed(seed)
        self.t = 0
        return self._obs(), {}

    def step(self, action):
        self.t += 1
        obs = self._obs()
        return obs, float(obs["img"].mean() / 255), False, self.t >= 10, {}


@pytest.mark.parametrize(
    "action_space",
    [spaces.Box(-1, 1, (2,)), spaces.Discrete(3), spaces.MultiDiscrete([2, 3]), spaces.MultiBinary(3)],
    ids=["Box", "Discrete", "MultiDiscrete", "MultiBinary"],
)
def test_multi_input_policy_with_an_image_key(tmp_path, action_space):
    model = TRPOReplay("MultiInputPolicy", ImageAndVectorEnv(action_space), seed=0, **{**SMALL, "n_steps": 32})
    model.learn(32 * 2)
    buffer = model.rollout_buffer
    assert buffer.observations["img"].dtype == np.uint8 and buffer.observations["vec"].dtype == np.float32
    obs = model.env.reset()
    expected, _ = model.predict(obs, deterministic=True)
    model.save(tmp_path / "multi")
    loaded = TRPOReplay.load(tmp_path / "multi", env=model.get_env())
    np.testing.assert_array_equal(loaded.predict(obs, deterministic=True)[0], expected)


def test_save_load_with_preconditioned_convolutions(tmp_path):
    """The K-FAC state of the convolutions (their Kronecker factors and eigenbases) is saved and loaded."""
    env = FakeImageEnv(screen_height=36, screen_width=36, n_channels=1, discrete=True)
    model = TRPOReplay(
        "CnnPolicy",
        env,
        seed=0,
        kfac_kwargs=dict(precondition_conv=True),
        policy_kwargs=dict(features_extractor_class=TinyCNN),
        **SMALL,
    )
    model.learn(64 * 2)
    conv = next(module for module in model.policy.pi_features_extractor.modules() if isinstance(module, th.nn.Conv2d))
    state = model.actor_optimizer.state[conv.weight]
    assert {"A", "G", "QA", "QG"} <= set(state)
    model.save(tmp_path / "cnn")
    loaded = TRPOReplay.load(tmp_path / "cnn", env=model.get_env())
    loaded_conv = next(m for m in loaded.policy.pi_features_extractor.modules() if isinstance(m, th.nn.Conv2d))
    for name in ("A", "G", "QA", "QG"):
        assert th.equal(loaded.actor_optimizer.state[loaded_conv.weight][name], state[name])
    loaded.learn(64, reset_num_timesteps=False)


def _with_defaults_version(source: Path, target: Path, version: int | None) -> None:
    """A copy of a model file as an older version wrote it: the same, but its ``_defaults_version``."""
    shutil.copy(source, target)

    def older(data: dict) -> None:
        data.pop("_defaults_version")
        if version is not None:
            data["_defaults_version"] = version

    edit_model_data(target, older)


@pytest.mark.parametrize("version", [1, None])
def test_files_saved_before_conv_kfac_was_the_default_load_without_it(tmp_path, version):
    env = FakeImageEnv(screen_height=36, screen_width=36, n_channels=1, discrete=True)
    kwargs = dict(policy_kwargs=dict(features_extractor_class=TinyCNN), **SMALL)
    old = TRPOReplay("CnnPolicy", env, seed=0, kfac_kwargs=dict(precondition_conv=False), **kwargs)
    old.learn(64 * 2)
    old.kfac_kwargs = {}  # (as a file of version 1 saved them: the conv setting was the default's, unnamed)
    old.save(tmp_path / "new.zip")
    _with_defaults_version(tmp_path / "new.zip", tmp_path / "old.zip", version)
    loaded = TRPOReplay.load(tmp_path / "old.zip", env=old.get_env())
    assert not _convs(loaded) and loaded.kfac_kwargs["precondition_conv"] is False
    loaded.learn(64, reset_num_timesteps=False)
    assert _convs(TRPOReplay.load(tmp_path / "new.zip", env=old.get_env()))  # (today's file: the default)
    # the user's K-FAC settings win as given (here: today's defaults), and a file saved again keeps what it ran
    for given in (dict(custom_objects={"kfac_kwargs": {}}), dict(kfac_kwargs={})):
        kept = TRPOReplay.load(tmp_path / "old.zip", env=old.get_env(), **given)
        assert _convs(kept)
        kept.learn(64, reset_num_timesteps=False)
        kept.save(tmp_path / "again.zip")
        assert _convs(TRPOReplay.load(tmp_path / "again.zip"))
