"""Action distributions of TRPOReplay and the helpers the buffer and the trust region need."""

import math

import numpy as np
import torch as th
from gymnasium import spaces
from stable_baselines3.common.distributions import DiagGaussianDistribution, Distribution, kl_divergence
from stable_baselines3.common.preprocessing import get_action_dim


def kl_divergence_per_state(dist_true: Distribution, dist_pred: Distribution) -> th.Tensor:
    """
    KL(dist_true || dist_pred) of the whole action distribution in each state, shape ``(batch,)``.

    SB3's ``kl_divergence`` returns one value per action dimension for Gaussian and Bernoulli distributions;
    the trust region is on the joint (factorised) distribution, so those are summed.
    """
    kl = kl_divergence(dist_true, dist_pred)
    return kl.sum(dim=1) if kl.dim() > 1 else kl


class BoundedStdGaussianDistribution(DiagGaussianDistribution):
    """
    Diagonal Gaussian whose std is ``min_std + (max_std - min_std) * sigmoid(raw)``.

    The sigmoid keeps every std element inside ``[min_std, max_std]`` with a non-zero gradient everywhere,
    unlike the authors' ``clip(o**2, min, max)``, which started at the floor and passed no gradient.

    :param action_dim: Dimension of the action space
    :param min_std: Lower bound of each std element (paper: MIN_COV_EL)
    :param max_std: Upper bound of each std element (paper: MAX_COV_EL)
    """

    def __init__(self, action_dim: int, min_std: float = 0.2, max_std: float = 5.0):
        super().__init__(action_dim)
        self.min_std = min_std
        self.max_std = max_std

    def raw_std_init(self, std_init: float) -> float:
        """The raw (pre-sigmoid) value that gives ``std_init``."""
        fraction = (std_init - self.min_std) / (self.max_std - self.min_std)
        return math.log(fraction / (1.0 - fraction))

    def std_from_raw(self, raw_std: th.Tensor) -> th.Tensor:
        return self.min_std + (self.max_std - self.min_std) * th.sigmoid(raw_std)

    def proba_distribution_from_std(self, mean_actions: th.Tensor, std: th.Tensor) -> "BoundedStdGaussianDistribution":
        self.distribution = th.distributions.Normal(mean_actions, std)
        return self


def distribution_param_dim(action_space: spaces.Space) -> int:
    """Width of the flat distribution parameters: mean and std (Box), logits otherwise."""
    if isinstance(action_space, spaces.Box):
        return 2 * get_action_dim(action_space)
    if isinstance(action_space, spaces.Discrete):
        return int(action_space.n)
    if isinstance(action_space, spaces.MultiDiscrete):
        return int(np.sum(action_space.nvec))
    if isinstance(action_space, spaces.MultiBinary):
        return int(np.prod(action_space.shape))
    raise NotImplementedError(f"{action_space} action space is not supported")
