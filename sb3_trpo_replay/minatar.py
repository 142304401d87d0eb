"""
MinAtar (Young & Tian, 2019: five Atari games on 10x10 images, cheap on a CPU) as SB3 image tasks.

- :class:`MinAtarImage`: the game's boolean ``(10, 10, channels)`` grid as an SB3 image, ``uint8`` 0 / 255,
  channel-first (what ``CnnPolicy`` and the uint8 storage of the rollout buffers expect);
- :class:`MinAtarCNN`: MinAtar's own network (one 3x3 convolution with 16 filters, then 128 units): SB3's
  ``NatureCNN`` needs images of at least 36x36;
- importing this module registers the tasks ``MinAtar/<Game>-v1`` (minimal action sets) and ``-v0`` (all
  actions), with a time limit of 10,000 steps, when the ``minatar`` package is installed
  (``pip install -c constraints.txt -e '.[minatar]'``), as ``minatar.gym.register_envs()`` does;
  RL-Zoo's ``--gym-packages sb3_trpo_replay.minatar`` imports it, and :func:`sb3_trpo_replay.zoo.register` does too.

``hyperparams/trpo_replay.yml`` has entries for ``MinAtar/Breakout-v1`` and ``MinAtar/SpaceInvaders-v1``.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
import torch as th
from gymnasium import spaces
from stable_baselines3.common.torch_layers import BaseFeaturesExtractor
from torch import nn

__all__ = ["MINATAR_GAMES", "MinAtarCNN", "MinAtarImage", "minatar_available", "register_minatar_envs"]

#: Time limit of the registered tasks (MinAtar has none: a policy that never loses would play for ever)
MAX_EPISODE_STEPS = 10_000
#: The games of MinAtar 1.0 (the ``game`` argument of ``minatar.Environment``)
MINATAR_GAMES = ("asterix", "breakout", "freeway", "seaquest", "space_invaders")


class MinAtarImage(gym.ObservationWrapper):  # type: ignore[type-arg]
    """
    A boolean ``(height, width, channels)`` observation as a channel-first ``uint8`` image: 255 where a channel
    is on, 0 elsewhere (SB3 divides by 255, so the network sees the game's 0 / 1 grid).

    :param env: a MinAtar task (any env whose observations are a boolean or 0 / 1 ``Box`` of three dimensions)
    """

    def __init__(self, env: gym.Env) -> None:  # type: ignore[type-arg]
        super().__init__(env)
        space = env.observation_space
        if not (isinstance(space, spaces.Box) and space.shape is not None and len(space.shape) == 3):
            raise TypeError(f"MinAtarImage needs a (height, width, channels) Box observation space, got {space}")
        height, width, channels = space.shape
        self.observation_space = spaces.Box(0, 255, shape=(channels, height, width), dtype=np.uint8)

    def observation(self, observation: Any) -> np.ndarray:
        return np.ascontiguousarray(np.moveaxis(np.asarray(observation, dtype=bool), -1, 0), dtype=np.uint8) * np.uint8(255)


class MinAtarCNN(BaseFeaturesExtractor):
    """
    MinAtar's network: a 3x3 convolution (16 filters, stride 1, no padding) and ReLU, then a linear layer of
    ``features_dim`` units and ReLU. Takes channel-first images (SB3's ``preprocess_obs`` has scaled them to
    [0, 1]).

    :param observation_space: a channel-first image space (:class:`MinAtarImage`'s)
    :param features_dim: units of the linear layer (MinAtar's 128)
    :param n_filters: filters of the convolution (MinAtar's 16)
    """

    def __init__(self, observation_space: spaces.Box, features_dim: int = 128, n_filters: int = 16) -> None:
        super().__init__(observation_space, features_dim)
        shape = observation_space.shape
        if shape is None or len(shape) != 3 or min(shape[1:]) < 3:
            raise ValueError(f"MinAtarCNN needs channel-first images of at least 3x3, got shape {shape}")
        channels, height, width = shape
        self.cnn = nn.Sequential(nn.Conv2d(channels, n_filters, kernel_size=3, stride=1), nn.ReLU(), nn.Flatten())
        self.linear = nn.Sequential(nn.Linear(n_filters * (height - 2) * (width - 2), features_dim), nn.ReLU())

    def forward(self, observations: th.Tensor) -> th.Tensor:
        return self.linear(self.cnn(observations))


def minatar_available() -> bool:
    """:return: whether the ``minatar`` package can be imported"""
    try:
        import minatar  # noqa: F401
    except ImportError:
        return False
    return True


def register_minatar_envs() -> list[str]:
    """
    Register ``MinAtar/<Game>-v0`` (all 6 actions) and ``-v1`` (the game's minimal action set), as
    ``minatar.gym.register_envs()`` does, if the ``minatar`` package is installed and they are not registered
    yet, with a time limit of :data:`MAX_EPISODE_STEPS` steps (MinAtar's own registration has none). Idempotent.

    :return: the ids registered by this call
    """
    if not minatar_available():
        return []
    registered = []
    for game in MINATAR_GAMES:
        name = game.title().replace("_", "")
        for version, minimal in (("v0", False), ("v1", True)):
            env_id = f"MinAtar/{name}-{version}"
            if env_id in gym.registry and gym.registry[env_id].max_episode_steps is not None:
                continue
            gym.registry.pop(env_id, None)  # (minatar.gym.register_envs()'s has no time limit: ours replaces it)
            gym.register(
                id=env_id,
                entry_point="minatar.gym:BaseEnv",
                kwargs=dict(game=game, use_minimal_action_set=minimal),
                max_episode_steps=MAX_EPISODE_STEPS,
            )
            registered.append(env_id)
    return registered


register_minatar_envs()
