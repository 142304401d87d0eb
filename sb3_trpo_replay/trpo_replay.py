"""TRPO with replay buffers (Kangin & Pugeault, "On-Policy Trust Region Policy Optimisation with Replay Buffers")."""

import functools
import inspect
import math
import numbers
from typing import Any, ClassVar, TypeVar

import numpy as np
import torch as th
from gymnasium import spaces
from stable_baselines3.common.buffers import RolloutBuffer
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.on_policy_algorithm import OnPolicyAlgorithm
from stable_baselines3.common.policies import BasePolicy
from stable_baselines3.common.running_mean_std import RunningMeanStd
from stable_baselines3.common.type_aliases import GymEnv, MaybeCallback, Schedule
from stable_baselines3.common.utils import FloatSchedule, explained_variance, obs_as_tensor, update_learning_rate
from stable_baselines3.common.vec_env import VecEnv

from sb3_trpo_replay import objectives, returns
from sb3_trpo_replay.buffers import DictMultiPolicyRolloutBuffer, MultiPolicyRolloutBuffer, MultiPolicyRolloutBufferSamples
from sb3_trpo_replay.collection import check_finite, checked_step, update_return_rms, warn_if_normalised_twice
from sb3_trpo_replay.critic import fit_critic, fit_keeps_the_actor
from sb3_trpo_replay.kfac import KFAC_DEFAULTS, KFACOptimizer
from sb3_trpo_replay.policies import CnnTRPOReplayPolicy, MultiInputTRPOReplayPolicy, TRPOReplayPolicy
from sb3_trpo_replay.saved_models import (
    DEFAULTS_VERSION,
    ModelFiles,
)

SelfTRPOReplay = TypeVar("SelfTRPOReplay", bound="TRPOReplay")

SUPPORTED_ACTION_SPACES = (spaces.Box, spaces.Discrete, spaces.MultiDiscrete, spaces.MultiBinary)
SUPPORTED_OBSERVATION_SPACES = (spaces.Box, spaces.Discrete, spaces.MultiDiscrete, spaces.MultiBinary)
PRECONDITIONERS = ("kfac", "adam")
IMPORTANCE_WEIGHTINGS = objectives.IMPORTANCE_WEIGHTINGS
ADVANTAGE_ESTIMATORS = returns.ADVANTAGE_ESTIMATORS

#: The paper's exact recipe (Kangin & Pugeault, Algorithm 1 and its table), as keyword arguments of
#: :class:`TRPOReplay`: ``TRPOReplay("MlpPolicy", env, **PAPER_KWARGS)``. It is the one delta between the paper and
#: the defaults, which live in the signatures (:class:`TRPOReplay`'s, the policy's and K-FAC's); what they change
#: in it is :data:`CORRECTIONS`.
PAPER_KWARGS: dict[str, Any] = dict(
    learning_rate=1e-2,
    n_steps=1000,
    replay_segments=3,
    gamma=0.99,
    gae_lambda=0.97,
    vf_learning_rate=1e-3,
    n_vf_updates=100,
    vf_batch_size=1000,
    n_policy_updates=10,
    kl_radius=0.1,
    barrier_coef=100.0,
    importance_weighting="none",
    advantage_estimator="gae",
    scale_rewards=False,
    kfac_kwargs=dict(kl_clip=0.01, momentum=0.9),
    policy_kwargs=dict(min_std=0.2, max_std=5.0, std_init=1.0, std_parametrization="sigmoid", state_dependent_std=True),
)


class TRPOReplay(ModelFiles, OnPolicyAlgorithm):
    """
    Trust-region policy optimisation with a replay buffer of the last policies' rollouts (Kangin & Pugeault,
    Algorithm 1): each iteration collects ``n_steps`` per env, keeps the last ``replay_segments`` segments, fits
    the critic to targets of all of them, recomputes their advantages with the fitted critic, and takes
    ``n_policy_updates`` K-FAC steps on the policy term plus ``barrier_coef * max(0, KL(pi_old || pi) - kl_radius)``.

    The defaults are the set the tuning suites chose (docs/research.md); ``**PAPER_KWARGS`` is the paper's recipe,
    and :data:`CORRECTIONS` is what the defaults change in it.

    :param policy: The policy model to use (``MlpPolicy``, ``CnnPolicy``, ``MultiInputPolicy``)
    :param env: The environment to learn from (if registered in Gym, can be str)
    :param learning_rate: Step size of the policy preconditioner (paper: PL_STEP_SIZE); a float or a schedule
    :param n_steps: Steps per env in one rollout segment (paper: TIMESTEPS_PER_BATCH)
    :param replay_segments: Number of segments, one per policy, kept in the buffer (paper: RBP_CAPACITY)
    :param gamma: Discount factor
    :param gae_lambda: GAE lambda, also the lambda of the critic's TD(lambda) targets
    :param vf_learning_rate: Adam step size of the critic (paper: VF_STEP_SIZE); a float or a schedule
    :param n_vf_updates: Critic minibatch steps per iteration (paper: N_ITER_VF_UPDATE, 100)
    :param vf_batch_size: Critic minibatch size, drawn across all stored segments
    :param n_policy_updates: Policy steps per iteration (paper: N_ITER_PL_UPDATE)
    :param kl_radius: Radius of the barrier (paper: DELTA) on the mean ``KL(pi_old || pi)`` over every stored state
        (``pi_old``: the policy before the update); a float or a schedule
    :param barrier_coef: Slope of the linear KL barrier (paper: alpha)
    :param importance_weighting: ``"none"`` (the paper's ``-A log pi``) or ``"clip"`` (GePPO's surrogate, clipped
        around each segment's behaviour policy: :func:`~sb3_trpo_replay.objectives.policy_objective`)
    :param clip_range: PPO's clip range, scaled to the number of segments by ``"clip"``; a float or a schedule
    :param advantage_estimator: ``"gae"`` (the paper's TD(lambda) and GAE) or ``"vtrace"`` (V-trace targets and
        advantages relative to each sample's behaviour policy: :mod:`sb3_trpo_replay.returns`)
    :param scale_rewards: Divide the rewards by the running std of the discounted return (VecNormalize's rule, not
        clipped), applied at every reuse of the raw rewards in the buffer (the paper's: ``False``)
    :param normalize_advantage: Whether to normalise the advantages over the whole buffer (as PPO)
    :param ent_coef: Entropy coefficient of the policy loss, as in PPO (the paper's: 0)
    :param preconditioner: ``"kfac"`` (the paper's) or ``"adam"`` (ablation)
    :param kfac_kwargs: K-FAC settings (:data:`~sb3_trpo_replay.kfac.KFAC_DEFAULTS` has the defaults; the paper's
        ``kl_clip`` is ACKTR's 0.01; :class:`~sb3_trpo_replay.kfac.KFACOptimizer` has the others)
    :param rollout_buffer_class: A :class:`~sb3_trpo_replay.MultiPolicyRolloutBuffer` subclass, chosen
        automatically if ``None``
    :param rollout_buffer_kwargs: Keyword arguments of the rollout buffer (V-trace's truncations ``vtrace_rho_bar``
        and ``vtrace_c_bar``, 1 by default)
    :param stats_window_size: Window size for the rollout logging, specifying the number of episodes to average
        the reported success rate, mean episode length, and mean reward over
    :param tensorboard_log: the log location for tensorboard (if None, no logging)
    :param policy_kwargs: additional arguments to be passed to the policy on creation
        (see :class:`~sb3_trpo_replay.policies.TRPOReplayPolicy`)
    :param verbose: Verbosity level: 0 for no output, 1 for info messages, 2 for debug messages
    :param seed: Seed for the pseudo random generators
    :param device: Device (cpu, cuda, ...) on which the code should be run (CPU by default: small MLPs run faster)
    :param _init_setup_model: Whether or not to build the network at the creation of the instance
    """

    policy_aliases: ClassVar[dict[str, type[BasePolicy]]] = {
        "MlpPolicy": TRPOReplayPolicy,
        "CnnPolicy": CnnTRPOReplayPolicy,
        "MultiInputPolicy": MultiInputTRPOReplayPolicy,
    }
    _paper_kwargs = PAPER_KWARGS
    policy: TRPOReplayPolicy
    rollout_buffer: MultiPolicyRolloutBuffer  # type: ignore[assignment]
    actor_optimizer: th.optim.Optimizer

    def __init__(
        self,
        policy: str | type[TRPOReplayPolicy],
        env: GymEnv | str,
        learning_rate: float | Schedule = 1e-2,
        n_steps: int = 1000,
        replay_segments: int = 3,
        gamma: float = 0.99,
        gae_lambda: float = 0.97,
        vf_learning_rate: float | Schedule = 1e-3,
        n_vf_updates: int = 30,
        vf_batch_size: int = 1000,
        n_policy_updates: int = 10,
        kl_radius: float | Schedule = 0.1,
        barrier_coef: float = 100.0,
        importance_weighting: str = "clip",
        clip_range: float | Schedule = 0.2,
        advantage_estimator: str = "vtrace",
        scale_rewards: bool = True,
        normalize_advantage: bool = True,
        ent_coef: float = 0.0,
        preconditioner: str = "kfac",
        kfac_kwargs: dict[str, Any] | None = None,
        rollout_buffer_class: type[MultiPolicyRolloutBuffer] | None = None,
        rollout_buffer_kwargs: dict[str, Any] | None = None,
        stats_window_size: int = 100,
        tensorboard_log: str | None = None,
        policy_kwargs: dict[str, Any] | None = None,
        verbose: int = 0,
        seed: int | None = None,
        device: th.device | str = "cpu",
        _init_setup_model: bool = True,
    ):
        super().__init__(
            policy,
            env,
            learning_rate=learning_rate,
            n_steps=n_steps,
            gamma=gamma,
            gae_lambda=gae_lambda,
            ent_coef=ent_coef,
            vf_coef=0.0,
            max_grad_norm=0.0,
            use_sde=False,
            sde_sample_freq=-1,
            rollout_buffer_class=rollout_buffer_class,  # type: ignore[arg-type]
            rollout_buffer_kwargs=rollout_buffer_kwargs,
            stats_window_size=stats_window_size,
            tensorboard_log=tensorboard_log,
            policy_kwargs=policy_kwargs,
            verbose=verbose,
            device=device,
            seed=seed,
            _init_setup_model=False,
        )
        self.replay_segments = replay_segments
        self.vf_learning_rate = vf_learning_rate
        self.n_vf_updates = n_vf_updates
        self.vf_batch_size = vf_batch_size
        self.n_policy_updates = n_policy_updates
        self.kl_radius = kl_radius
        self.barrier_coef = barrier_coef
        self.importance_weighting = importance_weighting
        self.clip_range = clip_range
        self.advantage_estimator = advantage_estimator
        self.scale_rewards = scale_rewards
        self.normalize_advantage = normalize_advantage
        self.preconditioner = preconditioner
        self.kfac_kwargs = dict(kfac_kwargs) if isinstance(kfac_kwargs, dict) else kfac_kwargs or {}  # (else: an error)
        self._defaults_version = DEFAULTS_VERSION
        _check_hyperparameters(self, env)
        if _init_setup_model:
            self._setup_model()

    def _setup_model(self) -> None:
        if not (isinstance(self.policy_class, type) and issubclass(self.policy_class, TRPOReplayPolicy)):
            raise TypeError(f"TRPOReplay needs a TRPOReplayPolicy subclass, got {self.policy_class!r}")
        self._setup_lr_schedule()
        self.vf_lr_schedule = FloatSchedule(self.vf_learning_rate)
        self.clip_range_schedule = FloatSchedule(self.clip_range)
        self.kl_radius_schedule = FloatSchedule(self.kl_radius)
        self.set_random_seed(self.seed)
        _check_options(self)  # (again: load() sets its keyword arguments without the constructor)
        _check_spaces(self.observation_space, self.action_space)

        if self.rollout_buffer_class is None:
            dict_obs = isinstance(self.observation_space, spaces.Dict)
            self.rollout_buffer_class = DictMultiPolicyRolloutBuffer if dict_obs else MultiPolicyRolloutBuffer  # type: ignore[assignment]
        self.rollout_buffer = self.rollout_buffer_class(  # type: ignore[assignment, misc, call-arg]
            self.n_steps,
            self.observation_space,  # type: ignore[arg-type]
            self.action_space,
            device=self.device,
            gamma=self.gamma,
            gae_lambda=self.gae_lambda,
            n_envs=self.n_envs,
            replay_segments=self.replay_segments,
            **self.rollout_buffer_kwargs,
        )
        # The policy's own optimiser fits the critic (Adam, VF_STEP_SIZE).
        self.policy = self.policy_class(  # type: ignore[assignment]
            self.observation_space, self.action_space, self.vf_lr_schedule, **self.policy_kwargs
        )
        self.policy = self.policy.to(self.device)
        if getattr(self, "return_rms", None) is None:  # kept when load() sets up a saved model
            # Running statistics of the discounted return, for scale_rewards (VecNormalize's rule)
            self.return_rms = RunningMeanStd(shape=())
            self._discounted_returns = np.zeros(self.n_envs, dtype=np.float64)
        self._maybe_recommend_cpu(mlp_class_name=TRPOReplayPolicy.__name__)

        if self.preconditioner == "kfac":
            self.actor_optimizer = KFACOptimizer(self.policy.actor_modules(), lr=self.lr_schedule(1), **self.kfac_kwargs)
        else:
            self.actor_optimizer = th.optim.Adam(self.policy.actor_parameters(), lr=self.lr_schedule(1), eps=1e-5)

    def _get_torch_save_params(self) -> tuple[list[str], list[str]]:
        return ["policy", "policy.optimizer", "actor_optimizer"], []

    def _setup_learn(
        self,
        total_timesteps: int,
        callback: MaybeCallback = None,
        reset_num_timesteps: bool = True,
        tb_log_name: str = "run",
        progress_bar: bool = False,
    ) -> tuple[int, BaseCallback]:
        if reset_num_timesteps and not self._buffer_loaded:  # a fresh run replays no segment of the previous one
            self.rollout_buffer.reset()
        self._buffer_loaded = False  # (one that load_replay_buffer() gave it stays, as SB3's off-policy buffers do)
        if reset_num_timesteps or self._last_obs is None:  # SB3 resets the env: new episodes (VecNormalize's rule)
            self._discounted_returns = np.zeros(self.n_envs, dtype=np.float64)
        result = super()._setup_learn(total_timesteps, callback, reset_num_timesteps, tb_log_name, progress_bar)
        warn_if_normalised_twice(self.get_vec_normalize_env(), self.policy.normalize_observations, self.scale_rewards)
        return result

    def set_env(self, env: GymEnv, force_reset: bool = True) -> None:
        """Set a new environment; the replay buffer is emptied (its segments came from the old one)."""
        super().set_env(env, force_reset=force_reset)
        self.rollout_buffer.reset()

    # --- Stages 1-2: collection into the multi-policy buffer ---

    def collect_rollouts(  # type: ignore[override]
        self,
        env: VecEnv,
        callback: BaseCallback,
        rollout_buffer: MultiPolicyRolloutBuffer,
        n_rollout_steps: int,
    ) -> bool:
        """
        Collect one segment of ``n_rollout_steps`` per env with the current policy into the multi-policy buffer:
        no value is computed and nothing is folded into the rewards (targets are recomputed at each reuse), and the
        policy's observation statistics are updated once the segment is complete (one fixed policy per segment).

        :return: True if the segment was completed, False if a callback stopped it (the partial segment is discarded)
        """
        assert self._last_obs is not None, "No previous observation was provided"
        self.policy.set_training_mode(False)
        n_steps = 0
        rollout_buffer.start_segment()
        callback.on_rollout_start()
        check_finite("observation", self._last_obs, n_steps, self.num_timesteps)

        while n_steps < n_rollout_steps:
            with th.inference_mode():
                obs_tensor = obs_as_tensor(self._last_obs, self.device)  # type: ignore[arg-type]
                actions_tensor, log_probs, behaviour_params = self.policy.rollout_step(obs_tensor)
            actions: np.ndarray = actions_tensor.cpu().numpy().reshape((-1, *self.action_space.shape))  # type: ignore[misc, arg-type]

            # (time-outs keep their terminal observation: the buffer bootstraps them at every reuse, SB3's GH #633)
            new_obs, rewards, dones, infos, terminal_observations = checked_step(
                env, actions, self.action_space, n_steps, self.num_timesteps
            )
            if self.scale_rewards:
                self._discounted_returns = update_return_rms(
                    self.return_rms, self._discounted_returns, rewards, dones, self.gamma
                )

            self.num_timesteps += env.num_envs

            callback.update_locals(locals())  # (give access to local variables)
            if not callback.on_step():
                self._last_obs, self._last_episode_starts = new_obs, dones  # (the env has stepped: go on from there)
                return False

            self._update_info_buffer(infos, dones)
            n_steps += 1

            if isinstance(self.action_space, spaces.Discrete):
                actions = actions.reshape(-1, 1)

            rollout_buffer.add(
                self._last_obs,  # type: ignore[arg-type]
                actions,
                rewards,
                self._last_episode_starts,  # type: ignore[arg-type]
                dones,
                log_probs,
                behaviour_params,
                terminal_observations,
            )
            self._last_obs = new_obs  # type: ignore[assignment]
            self._last_episode_starts = dones

        rollout_buffer.end_segment(new_obs)  # type: ignore[arg-type]
        if self.policy.normalize_observations:
            self.policy.obs_normalizer.update(rollout_buffer.newest_observations())

        callback.update_locals(locals())
        callback.on_rollout_end()
        return True

    @property
    def reward_scale(self) -> float:
        """The factor applied to the stored rewards: 1, or the inverse running std of the discounted return."""
        return float(1.0 / np.sqrt(self.return_rms.var + 1e-8)) if self.scale_rewards else 1.0

    # --- Stages 3-5 ---

    def train(self) -> None:
        """Critic fit, advantages and barrier-constrained policy steps on every stored segment (Algorithm 1)."""
        self.policy.set_training_mode(True)
        buffer = self.rollout_buffer
        progress = self._current_progress_remaining
        learning_rate = self.lr_schedule(progress)
        vf_learning_rate = self.vf_lr_schedule(progress)
        update_learning_rate(self.actor_optimizer, learning_rate)
        update_learning_rate(self.policy.optimizer, vf_learning_rate)

        # Stage 3: targets for every stored segment with the current critic, then the critic fit.
        self._compute_targets()
        data = buffer.all_samples()
        explained_var = explained_variance(data.old_values.cpu().numpy(), data.returns.cpu().numpy())
        value_losses = fit_critic(self.policy, buffer, self.vf_batch_size, self.n_vf_updates)

        # Stage 4: values and advantages for every stored segment with the fitted critic (eq. 21); the actor's
        # log-probabilities of V-trace are those of stage 3 unless the critic's optimiser moved actor parameters.
        self._compute_targets(reuse_log_prob=fit_keeps_the_actor(self.policy))
        data = buffer.all_samples()
        explained_var_fitted = explained_variance(data.old_values.cpu().numpy(), data.returns.cpu().numpy())

        # Stage 5: policy steps on the barrier objective (eq. 22-23).
        policy_stats = self._update_policy(data)

        self._n_updates += 1
        self.logger.record("train/value_loss", float(np.mean(value_losses)) if value_losses else float("nan"))
        self.logger.record("train/explained_variance", float(explained_var))
        self.logger.record("train/explained_variance_fitted", float(explained_var_fitted))
        for key, value in policy_stats.items():
            self.logger.record(key if "/" in key else f"train/{key}", value)
        self.logger.record("train/n_segments", buffer.n_segments)
        self.logger.record("train/learning_rate", learning_rate)
        self.logger.record("train/vf_learning_rate", vf_learning_rate)
        self.logger.record("train/kl_radius", self.kl_radius_schedule(progress))
        self.logger.record("train/n_updates", self._n_updates, exclude="tensorboard")

    def _compute_targets(self, reuse_log_prob: bool = False) -> None:
        """
        Values, returns and advantages of the whole buffer with the current critic (and policy, for V-trace).

        :param reuse_log_prob: V-trace with the log-probabilities of the previous call (the policy has not
            changed since)
        """
        vtrace = self.advantage_estimator == "vtrace"
        self.rollout_buffer.compute_returns_and_advantage(
            self.policy.predict_values,
            reward_scale=self.reward_scale,
            predict_log_prob=self._log_prob if vtrace else None,
            log_prob=self.rollout_buffer.current_log_probs if vtrace and reuse_log_prob else None,
        )

    def _log_prob(self, observations: Any, actions: th.Tensor) -> th.Tensor:
        """log pi(a|s) of the current policy for buffered (float) actions."""
        if isinstance(self.action_space, spaces.Discrete):
            actions = actions.long().flatten()
        return self.policy.get_distribution(observations).log_prob(actions)

    def _update_policy(self, data: MultiPolicyRolloutBufferSamples) -> dict[str, float]:
        """
        Stage 5 (eq. 22-23): ``n_policy_updates`` preconditioned steps on every stored sample of
        ``-mean(objective) + barrier_coef * max(0, KL(pi_old || pi) - kl_radius)`` (``- ent_coef * H``), with
        ``pi_old`` the policy before the update; returns what the logger records.
        """
        observations, actions = data.observations, data.actions
        if isinstance(self.action_space, spaces.Discrete):
            actions = actions.long().flatten()
        normalized = objectives.normalized_advantages(data.advantages)
        advantages = normalized if self.normalize_advantage else data.advantages
        progress = self._current_progress_remaining

        # pi_old: the policy before this update, frozen for the n_policy_updates steps.
        with th.no_grad():
            old_distribution_now = self.policy.get_distribution(observations)
            old_log_prob = old_distribution_now.log_prob(actions)
            behaviour = self.policy.distribution_from_params(data.behaviour_params)
            replay_stats = objectives.replay_diagnostics(
                behaviour, old_distribution_now, old_log_prob, data.old_log_prob, data.segment_ages
            )
            if len(data.advantages) > 1:
                replay_stats.update(objectives.advantage_offsets(normalized, data.segment_ages))
        old_distribution = self._as_distribution(old_distribution_now)
        clip_range = self.clip_range_schedule(progress)
        clip_eps = objectives.geppo_clip_eps(clip_range, int(data.segment_ages.max().item()) + 1)
        # c = pi_old / mu, the centre of GePPO's clipping interval
        clip_centre = th.exp(old_log_prob - data.old_log_prob)

        kfac = self.actor_optimizer if isinstance(self.actor_optimizer, KFACOptimizer) else None
        if kfac is not None and kfac.kl_clip_estimate == "exact":  # (the clip's quadratic form from the exact Fisher)
            kfac.kl_closure = functools.partial(objectives.kl_from_here, self.policy, observations)
        policy_losses, entropy_losses, barrier_active, step_scales, fallbacks = [], [], [], [], 0
        for _ in range(self.n_policy_updates):
            self.actor_optimizer.zero_grad()
            if kfac is not None:  # (the model's own Fisher: actions sampled from the current policy)
                distribution = kfac.sample_fisher(lambda: self.policy.get_distribution(observations))
            else:
                distribution = self.policy.get_distribution(observations)
            log_prob = distribution.log_prob(actions)
            per_sample = objectives.policy_objective(
                self.importance_weighting, log_prob, data.old_log_prob, advantages, clip_centre, clip_eps
            )
            policy_loss = -per_sample.mean()
            kl = objectives.mean_kl(old_distribution, self._as_distribution(distribution))
            excess = objectives.barrier_excess(kl, self.kl_radius_schedule(progress))
            loss = policy_loss + self.barrier_coef * excess
            # (with ent_coef 0, for the log only, as PPO's train/entropy_loss)
            with th.set_grad_enabled(self.ent_coef != 0):
                entropy = distribution.entropy()
                assert entropy is not None  # every distribution of TRPOReplay's policies has one
                entropy_loss = -entropy.mean()
            if self.ent_coef != 0:
                loss = loss + self.ent_coef * entropy_loss
            if not th.isfinite(loss):
                raise RuntimeError(
                    f"Non-finite policy loss (policy term {policy_loss.item()}, KL {kl.item()}); this step was not "
                    "applied. Check the advantages (reward scale) and the observations."
                )
            loss.backward()
            self.actor_optimizer.step()
            policy_losses.append(policy_loss.item())
            entropy_losses.append(entropy_loss.item())
            barrier_active.append(float(excess.item() > 0))
            if kfac is not None:
                step_scales.append(kfac.last_step_scale)
                fallbacks += int(kfac.last_fallback or kfac.last_skipped)

        with th.no_grad():
            distribution = self.policy.get_distribution(observations)
            final_kl = objectives.mean_kl(old_distribution, self._as_distribution(distribution)).item()
            distribution_stats = self.policy.distribution_stats(distribution)
            if self.importance_weighting == "clip":
                log_prob = distribution.log_prob(actions)
                replay_stats["replay/clip_fraction"] = objectives.clip_fraction(
                    log_prob, data.old_log_prob, clip_centre, clip_eps
                )
                replay_stats["train/clip_range"] = clip_range
        stats = {
            "policy_loss": float(np.mean(policy_losses)),
            "entropy_loss": float(np.mean(entropy_losses)),
            "kl": final_kl,
            "barrier_active": float(np.mean(barrier_active)),
        }
        stats.update(distribution_stats)
        if kfac is not None:
            stats.update(kfac_step_scale=float(np.mean(step_scales)), kfac_fallbacks=float(fallbacks))
        stats.update(replay_stats)
        return stats

    def _as_distribution(self, distribution: Any) -> Any:
        """The distribution rebuilt from its parameters, as the barrier's KL has always measured it."""
        return self.policy.distribution_from_params(self.policy.distribution_params(distribution))

    def learn(
        self: SelfTRPOReplay,
        total_timesteps: int,
        callback: MaybeCallback = None,
        log_interval: int = 1,
        tb_log_name: str = "TRPOReplay",
        reset_num_timesteps: bool = True,
        progress_bar: bool = False,
    ) -> SelfTRPOReplay:
        return super().learn(
            total_timesteps=total_timesteps,
            callback=callback,
            log_interval=log_interval,
            tb_log_name=tb_log_name,
            reset_num_timesteps=reset_num_timesteps,
            progress_bar=progress_bar,
        )


def _paper_delta() -> dict[str, Any]:
    """What the defaults (the signatures of TRPOReplay, its policy and K-FAC) change in :data:`PAPER_KWARGS`."""
    constructor = {name: p.default for name, p in inspect.signature(TRPOReplay.__init__).parameters.items()}
    nested = {
        "kfac_kwargs": KFAC_DEFAULTS,
        "policy_kwargs": {name: p.default for name, p in inspect.signature(TRPOReplayPolicy.__init__).parameters.items()},
    }
    delta: dict[str, Any] = {}
    for key, paper in PAPER_KWARGS.items():
        if key in nested:
            changed = {name: nested[key][name] for name, value in paper.items() if nested[key][name] != value}
            if changed:
                delta[key] = changed
        elif constructor[key] != paper:
            delta[key] = constructor[key]
    return delta


#: What the constructor's defaults change in the paper's recipe (read from the signatures, not applied): the set
#: chosen by the 1M-step tuning stage (``geppo_logstd_rs_vt_kl3_sistd_std05_vf30``, docs/research.md).
CORRECTIONS: dict[str, Any] = _paper_delta()


def _check_spaces(observation_space: spaces.Space, action_space: spaces.Space) -> None:
    if not isinstance(action_space, SUPPORTED_ACTION_SPACES):
        raise TypeError(
            f"TRPOReplay supports {', '.join(s.__name__ for s in SUPPORTED_ACTION_SPACES)} action spaces, got {action_space}"
        )
    sub_spaces = observation_space.spaces.values() if isinstance(observation_space, spaces.Dict) else [observation_space]
    for space in sub_spaces:
        if not isinstance(space, SUPPORTED_OBSERVATION_SPACES):
            raise TypeError(
                "TRPOReplay supports Box, Discrete, MultiDiscrete, MultiBinary observation spaces and Dict spaces "
                f"of them, got {observation_space}"
            )


def _is_number(value: Any) -> bool:
    """A real number (``bool`` is not one here)."""
    return isinstance(value, numbers.Real) and not isinstance(value, bool)


def _initial_value(name: str, value: float | Schedule) -> float:
    """The value at the start of training of a number or a schedule; a clear error for anything else."""
    if not (callable(value) or _is_number(value)):
        raise TypeError(f"{name} must be a number or a schedule (a function of the remaining progress), got {value!r}")
    return value(1.0) if callable(value) else value


def _check_positive_rate(name: str, value: float | Schedule) -> None:
    initial = _initial_value(name, value)
    if not initial > 0:
        raise ValueError(f"{name} must be > 0, got {initial}")


def _check_hyperparameters(model: TRPOReplay, env: GymEnv | str) -> None:
    """
    Clear errors for bad hyper-parameters and spaces, before the model is built (the policy's std bounds are checked
    where they are used); an env made from its id (``env`` a string) is closed first.
    """
    try:
        _check_options(model)
        if model.env is not None:
            _check_spaces(model.observation_space, model.action_space)
            if model.normalize_advantage and model.n_steps * model.n_envs < 2:
                raise ValueError(f"normalize_advantage=True needs n_steps * n_envs > 1, got {model.n_steps} * {model.n_envs}")
    except (TypeError, ValueError):
        if isinstance(env, str) and model.env is not None:
            model.env.close()  # made here from its id, so held by nobody else (a user's env stays open)
        raise


def _check_options(model: TRPOReplay) -> None:
    _check_numbers(model)
    choices = (
        ("preconditioner", model.preconditioner, PRECONDITIONERS),
        ("importance_weighting", model.importance_weighting, IMPORTANCE_WEIGHTINGS),
        ("advantage_estimator", model.advantage_estimator, ADVANTAGE_ESTIMATORS),
    )
    for name, choice, allowed in choices:
        if choice not in allowed:
            raise ValueError(f"Unknown {name} {choice!r}; choose one of {allowed}")
    if not isinstance(model.kfac_kwargs, dict):
        raise TypeError(f"kfac_kwargs must be a dict, got {model.kfac_kwargs!r}")
    unknown = set(model.kfac_kwargs) - set(KFAC_DEFAULTS) - {"eigen_eps", "precondition_conv", "kl_clip_estimate"}
    if unknown:
        raise TypeError(
            f"Unknown kfac_kwargs {sorted(unknown)}; valid keys: {sorted(KFAC_DEFAULTS)}, 'eigen_eps', "
            "'precondition_conv' and 'kl_clip_estimate'"
        )
    if model.kfac_kwargs and model.preconditioner != "kfac":
        raise ValueError(f"kfac_kwargs were given but preconditioner={model.preconditioner!r}")
    buffer_class = model.rollout_buffer_class
    if buffer_class is not None and not (
        isinstance(buffer_class, type) and issubclass(buffer_class, MultiPolicyRolloutBuffer)
    ):
        raise TypeError(
            f"rollout_buffer_class must be a MultiPolicyRolloutBuffer subclass, got {buffer_class!r}"
            + (" (SB3's RolloutBuffer cannot hold several policies' segments)" if buffer_class is RolloutBuffer else "")
        )


def _check_numbers(model: TRPOReplay) -> None:
    _check_positive_rate("learning_rate", model.learning_rate)
    _check_positive_rate("vf_learning_rate", model.vf_learning_rate)
    _check_positive_rate("clip_range", model.clip_range)
    integers: tuple[tuple[str, int, int], ...] = (
        ("n_steps", model.n_steps, 1),
        ("replay_segments", model.replay_segments, 1),
        ("n_vf_updates", model.n_vf_updates, 0),
        ("vf_batch_size", model.vf_batch_size, 1),
        ("n_policy_updates", model.n_policy_updates, 1),
    )
    for name, value, minimum in integers:
        if isinstance(value, bool) or int(value) != value or value < minimum:
            raise ValueError(f"{name} must be an integer >= {minimum}, got {value!r}")
        setattr(model, name, int(value))  # (32.0, as YAML's !!float 32 reads, is 32)
    fractions: tuple[tuple[str, float], ...] = (("gamma", model.gamma), ("gae_lambda", model.gae_lambda))
    for name, fraction in fractions:
        if not 0.0 <= fraction <= 1.0:
            raise ValueError(f"{name} must be in [0, 1], got {fraction}")
    non_negative = (("kl_radius", _initial_value("kl_radius", model.kl_radius)), ("barrier_coef", model.barrier_coef))
    for name, number in non_negative:
        if not number >= 0:
            raise ValueError(f"{name} must be >= 0, got {number}")
    if not (_is_number(model.ent_coef) and math.isfinite(model.ent_coef)):
        raise ValueError(f"ent_coef must be a finite number, got {model.ent_coef!r}")
    if model.normalize_advantage not in (True, False):
        raise ValueError(f"normalize_advantage must be True or False, got {model.normalize_advantage!r}")
