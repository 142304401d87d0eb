"""Actor-critic policy of TRPO with replay buffers.

Differences from SB3's :class:`~stable_baselines3.common.policies.ActorCriticPolicy`:

- the Gaussian std is bounded to ``[min_std, max_std]`` (the paper's MIN_COV_EL / MAX_COV_EL) with a non-zero
  gradient: by default a learned, state-independent log-std clamped with a straight-through gradient
  (``std_parametrization="log_clamp"``, ``state_dependent_std=False``, ``std_init=0.5``); the paper's recipe
  makes it an output of the actor (state dependent), bounded by a sigmoid (``"sigmoid"``, ``True``, 1.0);
- observations are normalised inside the policy by running statistics that are saved with the model;
- ``policy.optimizer`` trains the critic only: the actor is trained by the algorithm's preconditioner.
"""

import copy
import math
from functools import partial
from typing import Any

import numpy as np
import torch as th
from gymnasium import spaces
from stable_baselines3.common.distributions import (
    BernoulliDistribution,
    CategoricalDistribution,
    Distribution,
    MultiCategoricalDistribution,
    make_proba_distribution,
)
from stable_baselines3.common.policies import ActorCriticPolicy
from stable_baselines3.common.preprocessing import is_image_space, preprocess_obs
from stable_baselines3.common.torch_layers import (
    BaseFeaturesExtractor,
    CombinedExtractor,
    FlattenExtractor,
    NatureCNN,
)
from stable_baselines3.common.type_aliases import PyTorchObs, Schedule
from torch import nn
from torch.nn import functional as F

from sb3_trpo_replay.distributions import STD_PARAMETRIZATIONS, BoundedStdGaussianDistribution, distribution_param_dim


class StateIndependentStd(nn.Module):
    """A learned raw std that ignores the state (the paper's fixed-covariance ablation, made learnable)."""

    def __init__(self, action_dim: int, raw_init: float):
        super().__init__()
        self.raw_std = nn.Parameter(th.full((action_dim,), raw_init))

    def forward(self, latent: th.Tensor) -> th.Tensor:
        return self.raw_std.expand(latent.shape[0], -1)


class RunningObsNormalizer(nn.Module):
    """
    Running mean/variance of observations (parallel-variance update, as SB3's ``RunningMeanStd``),
    kept as buffers so that they are saved and loaded with the policy's ``state_dict``.

    Only non-image ``Box`` observations (or ``Box`` entries of a ``Dict``) are normalised.

    :param observation_space: The observation space
    :param clip_obs: Normalised observations are clipped to ``[-clip_obs, clip_obs]``
    :param epsilon: Added to the variance to avoid division by zero
    """

    def __init__(self, observation_space: spaces.Space, clip_obs: float = 10.0, epsilon: float = 1e-8):
        super().__init__()
        self.clip_obs = clip_obs
        self.epsilon = epsilon
        if isinstance(observation_space, spaces.Dict):
            self.keys = [key for key, space in observation_space.spaces.items() if self._normalizable(space)]
            shapes = {key: tuple(observation_space.spaces[key].shape or ()) for key in self.keys}
        else:
            self.keys = [""] if self._normalizable(observation_space) else []
            shapes = {"": tuple(observation_space.shape or ())}
        for key in self.keys:
            name = self._name(key)
            self.register_buffer(f"{name}_mean", th.zeros(shapes[key], dtype=th.float64))
            self.register_buffer(f"{name}_var", th.ones(shapes[key], dtype=th.float64))
        self.count: th.Tensor
        self.register_buffer("count", th.tensor(0.0, dtype=th.float64))

    @staticmethod
    def _normalizable(space: spaces.Space) -> bool:
        return isinstance(space, spaces.Box) and not is_image_space(space, check_channels=False)

    @staticmethod
    def _name(key: str) -> str:
        return f"obs_{key}" if key else "obs"

    def update(self, observations: np.ndarray | dict[str, np.ndarray]) -> None:
        """Fold a batch of raw observations (first axis = samples) into the running statistics."""
        if not self.keys:
            return
        batch_count = None
        for key in self.keys:
            obs = observations[key] if isinstance(observations, dict) else observations
            name = self._name(key)
            mean: th.Tensor = getattr(self, f"{name}_mean")
            var: th.Tensor = getattr(self, f"{name}_var")
            batch = th.as_tensor(np.asarray(obs), dtype=th.float64, device=mean.device).reshape(-1, *mean.shape)
            batch_count = batch.shape[0]
            batch_mean = batch.mean(dim=0)
            batch_var = batch.var(dim=0, unbiased=False)
            delta = batch_mean - mean
            total = self.count + batch_count
            new_mean = mean + delta * batch_count / total
            m2 = var * self.count + batch_var * batch_count + delta.square() * self.count * batch_count / total
            mean.copy_(new_mean)
            var.copy_(m2 / total)
        assert batch_count is not None
        self.count += batch_count

    def forward(self, obs: PyTorchObs) -> PyTorchObs:
        if not self.keys:
            return obs
        if isinstance(obs, dict):
            obs = dict(obs)
            for key in self.keys:
                obs[key] = self._normalize(obs[key], key)
            return obs
        return self._normalize(obs, "")

    def _normalize(self, obs: th.Tensor, key: str) -> th.Tensor:
        name = self._name(key)
        mean = getattr(self, f"{name}_mean").float()
        std = th.sqrt(getattr(self, f"{name}_var").float() + self.epsilon)
        return th.clamp((obs.float() - mean) / std, -self.clip_obs, self.clip_obs)


#: Activation modules the lean collection path calls as they are (element-wise, no state)
LEAN_ACTIVATIONS = (nn.Tanh, nn.ReLU, nn.ELU, nn.LeakyReLU, nn.SiLU, nn.GELU, nn.Sigmoid, nn.Identity)


class TRPOReplayPolicy(ActorCriticPolicy):
    """
    Policy class (actor and critic) for :class:`~sb3_trpo_replay.TRPOReplay`.

    Takes SB3's ``ActorCriticPolicy`` arguments (except gSDE's) plus:

    :param observation_space: Observation space
    :param action_space: Action space
    :param lr_schedule: Learning-rate schedule of the critic optimiser (``policy.optimizer``)
    :param net_arch: The actor (``pi``) and critic (``vf``) networks. Default: the paper's
        ``dict(pi=[64, 64], vf=[64, 64])``
    :param activation_fn: Activation function (default ``nn.Tanh``, the paper's)
    :param state_dependent_std: Whether the Gaussian std is an output of the actor network (the paper's
        trainable covariance, ``True``) or a learned state-independent vector (the default)
    :param std_init: Initial std of every action dimension (0.5; the paper's 1.0)
    :param min_std: Lower bound of each std element (paper: MIN_COV_EL)
    :param max_std: Upper bound of each std element (paper: MAX_COV_EL)
    :param std_parametrization: How the std head's output is bounded: ``"sigmoid"`` (the paper's bound, smooth;
        absorbing at the floor) or ``"log_clamp"`` (the default: a clamped log-std with a straight-through gradient); see
        :class:`~sb3_trpo_replay.distributions.BoundedStdGaussianDistribution`
    :param normalize_observations: Normalise observations inside the policy with running statistics
        (updated while collecting, frozen while training, saved with the model)
    :param clip_obs: Normalised observations are clipped to ``[-clip_obs, clip_obs]``
    :param max_logit: Discrete actions only: bound each logit of the action head smoothly to
        ``(-max_logit, max_logit)`` (``max_logit * tanh(logit / max_logit)``), so that no action's probability
        falls below about ``exp(-2 max_logit) / n``; ``None`` (the default) leaves the logits unbounded
    """

    def __init__(
        self,
        observation_space: spaces.Space,
        action_space: spaces.Space,
        lr_schedule: Schedule,
        net_arch: list[int] | dict[str, list[int]] | None = None,
        activation_fn: type[nn.Module] = nn.Tanh,
        ortho_init: bool = True,
        use_sde: bool = False,
        state_dependent_std: bool = False,
        std_init: float = 0.5,
        min_std: float = 0.2,
        max_std: float = 5.0,
        std_parametrization: str = "log_clamp",
        normalize_observations: bool = True,
        clip_obs: float = 10.0,
        max_logit: float | None = None,
        features_extractor_class: type[BaseFeaturesExtractor] = FlattenExtractor,
        features_extractor_kwargs: dict[str, Any] | None = None,
        share_features_extractor: bool = False,
        normalize_images: bool = True,
        optimizer_class: type[th.optim.Optimizer] = th.optim.Adam,
        optimizer_kwargs: dict[str, Any] | None = None,
    ):
        if use_sde:
            raise ValueError("TRPOReplayPolicy does not support gSDE (use_sde=True): its std is an output of the actor")
        if not min_std > 0:
            raise ValueError(f"min_std must be > 0, got {min_std}")
        if not min_std < max_std:
            raise ValueError(f"min_std must be < max_std, got min_std={min_std}, max_std={max_std}")
        if not min_std < std_init < max_std:
            raise ValueError(f"std_init must lie strictly between min_std and max_std, got {std_init}")
        if std_parametrization not in STD_PARAMETRIZATIONS:
            raise ValueError(f"Unknown std_parametrization {std_parametrization!r}; choose one of {STD_PARAMETRIZATIONS}")
        if max_logit is not None:
            if isinstance(action_space, spaces.Box):
                raise ValueError("max_logit bounds the logits of discrete actions; a Box action space has none")
            if isinstance(max_logit, bool) or not 0 < max_logit < math.inf:
                raise ValueError(f"max_logit must be a finite number > 0 (or None), got {max_logit!r}")
        self.state_dependent_std = state_dependent_std
        self.std_parametrization = std_parametrization
        self.std_init = std_init
        self.min_std = min_std
        self.max_std = max_std
        self.normalize_observations = normalize_observations
        self.clip_obs = clip_obs
        self.max_logit = max_logit
        self._rollout_plan: tuple[Any, ...] | None = None
        super().__init__(
            observation_space,
            action_space,
            lr_schedule,
            net_arch=net_arch,
            activation_fn=activation_fn,
            ortho_init=ortho_init,
            use_sde=False,
            features_extractor_class=features_extractor_class,
            features_extractor_kwargs=features_extractor_kwargs,
            share_features_extractor=share_features_extractor,
            normalize_images=normalize_images,
            optimizer_class=optimizer_class,
            optimizer_kwargs=optimizer_kwargs,
        )

    @classmethod
    def load(cls, path: str, device: th.device | str = "auto") -> "TRPOReplayPolicy":  # type: ignore[override]
        """
        SB3's ``policy.load()``, for a policy saved alone with an option retired in 0.2.0 too (levers-1 saved
        ``critic_sees_behaviour``): at its neutral value it loads, at another it fails naming the tag.
        """
        from stable_baselines3.common.utils import get_device

        from sb3_trpo_replay.retired import drop_retired_policy_kwargs

        device = get_device(device)
        saved = th.load(path, map_location=device, weights_only=False)  # (SB3's: the spaces are pickled)
        model = cls(**drop_retired_policy_kwargs(saved["data"], f"Cannot load {path}"))
        model.load_state_dict(saved["state_dict"])
        model.to(device)
        return model

    def _get_constructor_parameters(self) -> dict[str, Any]:
        data = super()._get_constructor_parameters()
        for key in ("log_std_init", "squash_output", "full_std", "use_expln"):
            data.pop(key, None)
        data.update(
            dict(
                state_dependent_std=self.state_dependent_std,
                std_init=self.std_init,
                min_std=self.min_std,
                max_std=self.max_std,
                std_parametrization=self.std_parametrization,
                normalize_observations=self.normalize_observations,
                clip_obs=self.clip_obs,
                max_logit=self.max_logit,
                share_features_extractor=self.share_features_extractor,
            )
        )
        return data

    def _build(self, lr_schedule: Schedule) -> None:
        self._build_mlp_extractor()
        latent_dim_pi = self.mlp_extractor.latent_dim_pi
        self.obs_normalizer = RunningObsNormalizer(self.observation_space, clip_obs=self.clip_obs)

        if isinstance(self.action_space, spaces.Box):
            action_dim = int(np.prod(self.action_space.shape))
            self.action_dist = BoundedStdGaussianDistribution(action_dim, self.min_std, self.max_std, self.std_parametrization)
            raw_init = self.action_dist.raw_std_init(self.std_init)
            self.action_net = nn.Linear(latent_dim_pi, action_dim)
            if self.state_dependent_std:
                self.std_net: nn.Module = nn.Linear(latent_dim_pi, action_dim)
                nn.init.constant_(self.std_net.bias, raw_init)  # type: ignore[arg-type]
            else:
                self.std_net = StateIndependentStd(action_dim, raw_init)
        else:
            self.action_dist = make_proba_distribution(self.action_space)
            assert isinstance(self.action_dist, CategoricalDistribution | MultiCategoricalDistribution | BernoulliDistribution)
            self.action_net = self.action_dist.proba_distribution_net(latent_dim=latent_dim_pi)
            self.std_net = nn.Identity()
        self.value_net = nn.Linear(self.mlp_extractor.latent_dim_vf, 1)

        if self.ortho_init:
            module_gains = {
                self.pi_features_extractor: np.sqrt(2),
                self.vf_features_extractor: np.sqrt(2),
                self.mlp_extractor: np.sqrt(2),
                self.action_net: 0.01,
                self.value_net: 1.0,
            }
            for module, gain in module_gains.items():
                module.apply(partial(self.init_weights, gain=gain))
            if isinstance(self.std_net, nn.Linear):
                # Small weights keep the initial std near std_init in every state; the bias sets std_init.
                nn.init.orthogonal_(self.std_net.weight, gain=0.01)

        # The critic's optimiser: the actor is updated by the algorithm's preconditioner (K-FAC or Adam).
        self.optimizer = self.optimizer_class(self.critic_parameters(), lr=lr_schedule(1), **self.optimizer_kwargs)  # type: ignore[call-arg]

    def actor_modules(self) -> list[nn.Module]:
        """The modules trained by the policy step (a shared features extractor belongs to the actor)."""
        modules = [self.pi_features_extractor, self.mlp_extractor.policy_net, self.action_net, self.std_net]
        return modules

    def actor_parameters(self) -> list[nn.Parameter]:
        return [param for module in self.actor_modules() for param in module.parameters()]

    def critic_parameters(self) -> list[nn.Parameter]:
        modules = [self.mlp_extractor.value_net, self.value_net]
        if not self.share_features_extractor:
            modules.insert(0, self.vf_features_extractor)
        return [param for module in modules for param in module.parameters()]

    def _features(self, obs: PyTorchObs, features_extractor: BaseFeaturesExtractor) -> th.Tensor:
        """Normalise (running statistics), preprocess (one-hot, images / 255) and extract features."""
        return self._normalized_features(self.normalize_obs(obs), features_extractor)

    def _normalized_features(self, obs: PyTorchObs, features_extractor: BaseFeaturesExtractor) -> th.Tensor:
        return features_extractor(preprocess_obs(obs, self.observation_space, normalize_images=self.normalize_images))

    def normalize_obs(self, obs: PyTorchObs) -> PyTorchObs:
        """
        The observations as the networks see them before preprocessing: normalised with the running statistics
        if ``normalize_observations`` (element-wise, so normalising a batch once and indexing it gives the same
        values as normalising each minibatch), unchanged otherwise.
        """
        return self.obs_normalizer(obs) if self.normalize_observations else obs

    def _get_action_dist_from_latent(self, latent_pi: th.Tensor) -> Distribution:
        mean_actions = self.action_net(latent_pi)
        if isinstance(self.action_dist, BoundedStdGaussianDistribution):
            std = self.action_dist.std_from_raw(self.std_net(latent_pi))
            return self.action_dist.proba_distribution_from_std(mean_actions, std)
        if self.max_logit is not None:
            mean_actions = self.max_logit * th.tanh(mean_actions / self.max_logit)
        return self.action_dist.proba_distribution(action_logits=mean_actions)  # type: ignore[call-arg]

    def get_distribution(self, obs: PyTorchObs) -> Distribution:
        latent_pi = self.mlp_extractor.forward_actor(self._features(obs, self.pi_features_extractor))
        return self._get_action_dist_from_latent(latent_pi)

    def rollout_step(self, obs: PyTorchObs) -> tuple[th.Tensor, th.Tensor, th.Tensor]:
        """
        Sample the actions of one collection step: ``(actions, log-probabilities, distribution parameters)``.

        The same values, bit for bit, and the same use of torch's random generator as ``get_distribution(obs)``
        followed by ``get_actions()``, ``log_prob()`` and ``distribution_params()``, in one pass that builds no
        ``torch.distributions`` object (no argument validation) and dispatches no module: a Gaussian policy on
        a flat ``Box`` observation takes this lean path, any other policy the reference path. Call it without
        autograd (``torch.inference_mode()``). The lean path holds the actor's tensors and the observation
        statistics from its first call until :meth:`set_training_mode` is called (SB3 calls it at the start of
        every collection and every training phase), so the parameters must not change in between.
        """
        if self._rollout_plan is None:
            self._rollout_plan = self._make_rollout_plan()
        plan = self._rollout_plan
        if not plan or not isinstance(obs, th.Tensor):
            distribution = self.get_distribution(obs)
            actions = distribution.get_actions()
            return actions, distribution.log_prob(actions), self.distribution_params(distribution)
        obs_mean, obs_std, clip_obs, layers, action_net, std_head, std_from_raw, fixed_std = plan
        latent = obs.float()
        if obs_mean is not None:  # RunningObsNormalizer._normalize
            latent = th.clamp((latent - obs_mean) / obs_std, -clip_obs, clip_obs)
        latent = latent.float().flatten(start_dim=1)  # preprocess_obs (Box) and FlattenExtractor
        for layer in layers:
            latent = layer[0](latent) if len(layer) == 1 else F.linear(latent, layer[0], layer[1])
        mean = F.linear(latent, action_net[0], action_net[1])
        if fixed_std is None:
            raw_std = std_head[0](latent) if len(std_head) == 1 else F.linear(latent, std_head[0], std_head[1])
            std = std_from_raw(raw_std)
            two_var, log_std = 2 * std**2, std.log()
        else:  # a state-independent std: its element-wise terms once per plan, broadcast over the batch
            std, two_var, log_std = fixed_std
        # torch.distributions.Normal: rsample() and log_prob(), then SB3's sum over the action dimensions
        actions = mean + th.empty(mean.shape, dtype=mean.dtype, device=mean.device).normal_() * std
        log_prob = -((actions - mean) ** 2) / two_var - log_std - math.log(math.sqrt(2 * math.pi))
        return actions, log_prob.sum(dim=1), th.cat([mean, std.expand_as(mean)], dim=1)

    def set_training_mode(self, mode: bool) -> None:
        super().set_training_mode(mode)
        self._rollout_plan = None  # rebuilt from the current parameters by the next rollout_step()

    def _make_rollout_plan(self) -> tuple[Any, ...]:
        """The tensors and functions of :meth:`rollout_step`'s lean path; ``()`` where it does not apply."""
        layers = list(self.mlp_extractor.policy_net)
        lean = (
            isinstance(self.action_dist, BoundedStdGaussianDistribution)
            and type(self.pi_features_extractor) is FlattenExtractor
            and isinstance(self.observation_space, spaces.Box)
            and not is_image_space(self.observation_space, check_channels=False)
            and isinstance(self.action_net, nn.Linear)
            and all(isinstance(layer, (nn.Linear, *LEAN_ACTIVATIONS)) for layer in layers)
        )
        if not lean:
            return ()
        assert isinstance(self.action_dist, BoundedStdGaussianDistribution)

        def step(module: nn.Module) -> tuple[Any, ...]:
            if isinstance(module, nn.Linear):
                return (module.weight, module.bias)
            return (th.tanh,) if type(module) is nn.Tanh else (module,)

        obs_mean: th.Tensor | None = None
        obs_std: th.Tensor | None = None
        if self.normalize_observations and self.obs_normalizer.keys:
            obs_mean = self.obs_normalizer.get_buffer("obs_mean").float()
            obs_std = th.sqrt(self.obs_normalizer.get_buffer("obs_var").float() + self.obs_normalizer.epsilon)
        fixed_std = None
        if isinstance(self.std_net, StateIndependentStd):
            std = self.action_dist.std_from_raw(self.std_net.raw_std.detach())
            fixed_std = (std, 2 * std**2, std.log())
        return (
            obs_mean,
            obs_std,
            self.obs_normalizer.clip_obs,
            [step(layer) for layer in layers],
            step(self.action_net),
            step(self.std_net),
            self.action_dist.std_from_raw,
            fixed_std,
        )

    def predict_values(self, obs: PyTorchObs) -> th.Tensor:
        """The critic's values of raw observations."""
        return self.predict_values_normalized(self.normalize_obs(obs))

    def predict_values_normalized(self, obs: PyTorchObs) -> th.Tensor:
        """:meth:`predict_values` of observations already passed through :meth:`normalize_obs`."""
        features = self._normalized_features(obs, self.vf_features_extractor)
        latent_vf = self.mlp_extractor.forward_critic(features)
        return self.value_net(latent_vf)

    def forward(self, obs: th.Tensor, deterministic: bool = False) -> tuple[th.Tensor, th.Tensor, th.Tensor]:
        distribution = self.get_distribution(obs)
        actions = distribution.get_actions(deterministic=deterministic)
        log_prob = distribution.log_prob(actions)
        values = self.predict_values(obs)
        return actions.reshape((-1, *self.action_space.shape)), values, log_prob  # type: ignore[misc]

    def evaluate_actions(self, obs: PyTorchObs, actions: th.Tensor) -> tuple[th.Tensor, th.Tensor, th.Tensor | None]:
        distribution = self.get_distribution(obs)
        return self.predict_values(obs), distribution.log_prob(actions), distribution.entropy()

    # --- distribution parameters, stored in the buffer and used for the KL barrier ---

    def distribution_params(self, distribution: Distribution) -> th.Tensor:
        """
        The distribution's parameters as one ``(batch, n_params)`` tensor: mean and std for a Gaussian,
        normalised logits for categorical and Bernoulli distributions.
        """
        if isinstance(distribution, BoundedStdGaussianDistribution):
            return th.cat([distribution.distribution.mean, distribution.distribution.stddev], dim=1)
        if isinstance(distribution, MultiCategoricalDistribution):
            return th.cat([dist.logits for dist in distribution.distribution], dim=1)
        return distribution.distribution.logits  # type: ignore[union-attr]

    def distribution_from_params(self, params: th.Tensor) -> Distribution:
        """A new distribution object (independent of ``self.action_dist``) from ``distribution_params()``."""
        distribution = copy.copy(self.action_dist)
        if isinstance(distribution, BoundedStdGaussianDistribution):
            mean, std = th.chunk(params, 2, dim=1)
            return distribution.proba_distribution_from_std(mean, std)
        return distribution.proba_distribution(action_logits=params)  # type: ignore[call-arg]

    @property
    def n_distribution_params(self) -> int:
        return distribution_param_dim(self.action_space)

    def distribution_stats(self, distribution: Distribution) -> dict[str, float]:
        """For the logger (``train/``): the Gaussian std's mean, min and max, or the logit gaps' median and max."""
        std, gaps = self.std_stats(distribution), self.logit_gaps(distribution)
        if std is not None:
            return dict(std_mean=std.mean().item(), std_min=std.min().item(), std_max=std.max().item())
        assert gaps is not None
        return dict(logit_gap_median=gaps.median().item(), logit_gap_max=gaps.max().item())

    def std_stats(self, distribution: Distribution) -> th.Tensor | None:
        """The std of a Gaussian policy (``None`` for discrete actions), for logging."""
        if isinstance(distribution, BoundedStdGaussianDistribution):
            return distribution.distribution.stddev
        return None

    def logit_gaps(self, distribution: Distribution) -> th.Tensor | None:
        """
        Per state, the largest gap between two logits of one categorical (``log`` of the most to the least likely
        action's probability; for Bernoulli, ``|logit|``), for logging; ``None`` for a Gaussian policy.
        """
        if isinstance(distribution, BoundedStdGaussianDistribution):
            return None
        if isinstance(distribution, BernoulliDistribution):
            return distribution.distribution.logits.abs().amax(dim=1)
        parts = (
            distribution.distribution
            if isinstance(distribution, MultiCategoricalDistribution)
            else [distribution.distribution]
        )
        return th.stack([(d.logits.amax(dim=1) - d.logits.amin(dim=1)) for d in parts], dim=1).amax(dim=1)  # type: ignore[union-attr]


class CnnTRPOReplayPolicy(TRPOReplayPolicy):
    """
    :class:`TRPOReplayPolicy` for image observations: SB3's ``NatureCNN`` features by default (separate for the
    actor and the critic unless ``share_features_extractor=True``). K-FAC preconditions the actor's convolutions and
    linear layers (``kfac_kwargs=dict(precondition_conv=False)``: the convolutions get the plain gradient).
    Images are not normalised by the running statistics (only divided by 255, ``normalize_images``).
    """

    def __init__(
        self,
        observation_space: spaces.Space,
        action_space: spaces.Space,
        lr_schedule: Schedule,
        *args: Any,
        features_extractor_class: type[BaseFeaturesExtractor] = NatureCNN,
        **kwargs: Any,
    ):
        super().__init__(
            observation_space,
            action_space,
            lr_schedule,
            *args,
            features_extractor_class=features_extractor_class,  # type: ignore[misc]
            **kwargs,
        )


class MultiInputTRPOReplayPolicy(TRPOReplayPolicy):
    """:class:`TRPOReplayPolicy` for ``Dict`` observation spaces (``CombinedExtractor`` by default)."""

    def __init__(
        self,
        observation_space: spaces.Dict,
        action_space: spaces.Space,
        lr_schedule: Schedule,
        *args: Any,
        features_extractor_class: type[BaseFeaturesExtractor] = CombinedExtractor,
        **kwargs: Any,
    ):
        super().__init__(
            observation_space,
            action_space,
            lr_schedule,
            *args,
            features_extractor_class=features_extractor_class,  # type: ignore[misc]
            **kwargs,
        )


MlpPolicy = TRPOReplayPolicy
CnnPolicy = CnnTRPOReplayPolicy
MultiInputPolicy = MultiInputTRPOReplayPolicy
