"""Action distributions of TRPOReplay and the helpers the buffer and the trust region need."""

import math

import numpy as np
import torch as th
import torch.nn.functional as F
from gymnasium import spaces
from stable_baselines3.common.distributions import (
    BernoulliDistribution,
    CategoricalDistribution,
    DiagGaussianDistribution,
    Distribution,
    MultiCategoricalDistribution,
    kl_divergence,
)
from stable_baselines3.common.preprocessing import get_action_dim


def _categorical_kl(p: th.distributions.Categorical, q: th.distributions.Categorical) -> th.Tensor:
    """
    KL(p || q) of categorical distributions from their normalised logits, ``sum p (log p - log q)``: torch's own
    terms, without its mask that makes a term inf wherever a probability of ``q`` underflows to 0 while its log is
    finite (float32: a logit gap beyond about 104).
    """
    terms = p.probs * (p.logits - q.logits)
    return th.where(p.probs == 0, th.zeros_like(terms), terms).sum(-1)


def _bernoulli_kl(p: th.distributions.Bernoulli, q: th.distributions.Bernoulli) -> th.Tensor:
    """KL(p || q) of Bernoulli distributions from their logits (torch's terms, without its inf masks)."""
    ones = p.probs * (F.softplus(-q.logits) - F.softplus(-p.logits))
    zeros = (1 - p.probs) * (F.softplus(q.logits) - F.softplus(p.logits))
    return th.where(p.probs == 0, th.zeros_like(ones), ones) + th.where(p.probs == 1, th.zeros_like(zeros), zeros)


def kl_divergence_per_state(dist_true: Distribution, dist_pred: Distribution) -> th.Tensor:
    """
    KL(dist_true || dist_pred) of the whole action distribution in each state, shape ``(batch,)``.

    SB3's ``kl_divergence`` returns one value per action dimension for Gaussian and Bernoulli distributions;
    the trust region is on the joint (factorised) distribution, so those are summed. Discrete distributions
    (categorical, multi-categorical, Bernoulli) are computed in log space from their logits: torch's KL is inf
    wherever a probability of ``dist_pred`` underflows to zero in float32, though the true KL is finite (and tiny
    when ``dist_true`` gives that action a tiny probability too). Elsewhere the values are torch's, bit for bit.
    """
    if isinstance(dist_true, CategoricalDistribution) and isinstance(dist_pred, CategoricalDistribution):
        return _categorical_kl(dist_true.distribution, dist_pred.distribution)
    if isinstance(dist_true, MultiCategoricalDistribution) and isinstance(dist_pred, MultiCategoricalDistribution):
        pairs = zip(dist_true.distribution, dist_pred.distribution, strict=True)
        return th.stack([_categorical_kl(p, q) for p, q in pairs], dim=1).sum(dim=1)
    if isinstance(dist_true, BernoulliDistribution) and isinstance(dist_pred, BernoulliDistribution):
        return _bernoulli_kl(dist_true.distribution, dist_pred.distribution).sum(dim=1)
    kl = kl_divergence(dist_true, dist_pred)
    return kl.sum(dim=1) if kl.dim() > 1 else kl


STD_PARAMETRIZATIONS = ("sigmoid", "log_clamp")


class BoundedStdGaussianDistribution(DiagGaussianDistribution):
    """
    Diagonal Gaussian whose std is kept in ``[min_std, max_std]`` by one of two parametrisations of the raw
    output ``raw`` of the std head:

    - ``"sigmoid"`` (the default, the paper's bound made smooth): ``std = min_std + (max_std - min_std) *
      sigmoid(raw)``. Every std element stays in the range with a non-zero gradient everywhere, unlike the
      authors' ``clip(o**2, min, max)``, which started at the floor and passed no gradient. Its gradient
      vanishes near the bounds, though: at the floor ``d log(std) / d raw`` tends to zero, so a std that
      reaches ``min_std`` stays there.
    - ``"log_clamp"``: ``raw`` is the log-std, clamped to ``[log min_std, log max_std]`` with a straight-through
      gradient (``log std = raw + (clamp(raw) - raw).detach()``): the value is bounded, and
      ``d log(std) / d raw = 1`` everywhere, so the Fisher of ``raw`` never vanishes. While the gradient keeps
      pushing past a bound, ``raw`` drifts beyond it (the std stays at the bound); once the gradient turns,
      ``raw`` has that drift to climb back before the std moves.

    :param action_dim: Dimension of the action space
    :param min_std: Lower bound of each std element (paper: MIN_COV_EL)
    :param max_std: Upper bound of each std element (paper: MAX_COV_EL)
    :param std_parametrization: ``"sigmoid"`` or ``"log_clamp"`` (see above)
    """

    def __init__(self, action_dim: int, min_std: float = 0.2, max_std: float = 5.0, std_parametrization: str = "sigmoid"):
        super().__init__(action_dim)
        if std_parametrization not in STD_PARAMETRIZATIONS:
            raise ValueError(f"Unknown std_parametrization {std_parametrization!r}; choose one of {STD_PARAMETRIZATIONS}")
        self.min_std = min_std
        self.max_std = max_std
        self.std_parametrization = std_parametrization
        self.log_min_std = math.log(min_std)
        self.log_max_std = math.log(max_std)

    def raw_std_init(self, std_init: float) -> float:
        """The raw value of the std head that gives ``std_init``."""
        if self.std_parametrization == "log_clamp":
            return math.log(std_init)
        fraction = (std_init - self.min_std) / (self.max_std - self.min_std)
        return math.log(fraction / (1.0 - fraction))

    def std_from_raw(self, raw_std: th.Tensor) -> th.Tensor:
        if self.std_parametrization == "log_clamp":
            clamped = raw_std.clamp(self.log_min_std, self.log_max_std)
            return th.exp(raw_std + (clamped - raw_std).detach())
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
