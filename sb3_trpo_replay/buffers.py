"""The multi-policy replay buffer of the paper (R_p): the last K rollout segments, one per policy."""

from collections.abc import Callable, Generator
from typing import Any, NamedTuple

import numpy as np
import torch as th
from gymnasium import spaces
from stable_baselines3.common.buffers import BaseBuffer
from stable_baselines3.common.type_aliases import PyTorchObs

from sb3_trpo_replay.distributions import distribution_param_dim
from sb3_trpo_replay.returns import gae, td_errors, vtrace

#: State of buffers saved at levers-1 and before that this class no longer has (the retired critic_sees_behaviour)
_RETIRED_BUFFER_STATE = ("terminal_behaviour_params", "last_behaviour_params")

Obs = np.ndarray | dict[str, np.ndarray]


class MultiPolicyRolloutBufferSamples(NamedTuple):
    observations: PyTorchObs
    actions: th.Tensor
    old_values: th.Tensor
    old_log_prob: th.Tensor
    advantages: th.Tensor
    returns: th.Tensor
    behaviour_params: th.Tensor
    segment_ages: th.Tensor


def _map(fn: Callable[..., Any], obs: Any) -> Any:
    """Apply ``fn`` to an observation array, or to every entry of a dict of them."""
    if isinstance(obs, dict):
        return {key: fn(value) for key, value in obs.items()}
    return fn(obs)


def _map2(fn: Callable[[np.ndarray, Any], None], store: Any, obs: Any) -> None:
    if isinstance(store, dict):
        for key, value in store.items():
            fn(value, obs[key])
    else:
        fn(store, obs)


class MultiPolicyRolloutBuffer(BaseBuffer):
    """
    Ring buffer of the last ``replay_segments`` rollout segments (the paper's policy replay buffer R_p,
    RBP_CAPACITY = 3), each ``buffer_size`` steps by ``n_envs`` envs, all preallocated once.

    Unlike SB3's ``RolloutBuffer``, nothing derived from a critic is frozen in at collection time:
    observations are stored raw, time-outs keep their terminal observation, and
    :meth:`compute_returns_and_advantage` recomputes values, TD(lambda) returns and GAE for every stored
    segment with the critic it is given.

    A segment is written between :meth:`start_segment` and :meth:`end_segment` into a spare slot (the ring
    has ``replay_segments + 1`` slots); the oldest segment is dropped only when the new one is finished, so a
    collection stopped by a callback leaves the stored segments as they were.

    :param buffer_size: Steps per env in one segment (``n_steps``)
    :param observation_space: Observation space
    :param action_space: Action space
    :param device: PyTorch device of the sampled tensors
    :param gae_lambda: GAE lambda
    :param gamma: Discount factor
    :param n_envs: Number of parallel environments
    :param replay_segments: Number of segments kept (paper: RBP_CAPACITY)
    :param vtrace_rho_bar: V-trace's truncation of the TD errors' importance weights (IMPALA's 1, never varied)
    :param vtrace_c_bar: V-trace's truncation of the traces (IMPALA's 1, never varied)
    """

    observations: Any
    terminal_observations: Any
    last_observations: Any

    def __init__(
        self,
        buffer_size: int,
        observation_space: spaces.Space,
        action_space: spaces.Space,
        device: th.device | str = "auto",
        gae_lambda: float = 1.0,
        gamma: float = 0.99,
        n_envs: int = 1,
        replay_segments: int = 3,
        vtrace_rho_bar: float = 1.0,
        vtrace_c_bar: float = 1.0,
    ):
        if replay_segments < 1:
            raise ValueError(f"replay_segments must be >= 1, got {replay_segments}")
        for name, bound in (("vtrace_rho_bar", vtrace_rho_bar), ("vtrace_c_bar", vtrace_c_bar)):
            if not bound > 0:
                raise ValueError(f"{name} must be > 0, got {bound}")
        if buffer_size < 1:
            raise ValueError(f"buffer_size (n_steps) must be >= 1, got {buffer_size}")
        super().__init__(buffer_size, observation_space, action_space, device, n_envs=n_envs)
        self.gae_lambda = gae_lambda
        self.gamma = gamma
        self.replay_segments = replay_segments
        self.vtrace_rho_bar = vtrace_rho_bar
        self.vtrace_c_bar = vtrace_c_bar
        self.n_params = distribution_param_dim(action_space)
        self.n_slots = replay_segments + 1  # one spare slot to write the next segment into
        shape = (self.n_slots, buffer_size, n_envs)
        self.observations = self._obs_zeros(shape)
        self.terminal_observations = self._obs_zeros(shape)
        self.last_observations = self._obs_zeros((self.n_slots, n_envs))
        self.actions = np.zeros((*shape, self.action_dim), dtype=action_space.dtype)
        self.rewards = np.zeros(shape, dtype=np.float32)
        self.episode_starts = np.zeros(shape, dtype=np.float32)
        self.dones = np.zeros(shape, dtype=np.float32)
        self.truncated = np.zeros(shape, dtype=bool)
        self.log_probs = np.zeros(shape, dtype=np.float32)
        self.behaviour_params = np.zeros((*shape, self.n_params), dtype=np.float32)
        self.values = np.zeros(shape, dtype=np.float32)
        self.returns = np.zeros(shape, dtype=np.float32)
        self.advantages = np.zeros(shape, dtype=np.float32)
        self.reset()

    def _obs_zeros(self, prefix: tuple[int, ...]) -> Any:
        return np.zeros((*prefix, *self.obs_shape), dtype=self.observation_space.dtype)  # type: ignore[misc]

    def __getstate__(self) -> dict[str, Any]:
        state = self.__dict__.copy()
        state["_flat"] = None  # derived tensors: recomputed by compute_returns_and_advantage()
        return state

    def __setstate__(self, state: dict[str, Any]) -> None:
        # buffers saved at levers-1 and before hold the bootstrap parameters of the retired critic_sees_behaviour
        # option (all NaN unless it was on, which a model with the option refuses to load)
        state = {key: value for key, value in state.items() if key not in _RETIRED_BUFFER_STATE}
        self.__dict__.update({"vtrace_rho_bar": 1.0, "vtrace_c_bar": 1.0, **state})  # (older buffers: the constructor's)

    # --- size ---

    @property
    def capacity(self) -> int:
        """Maximum number of segments kept (``replay_segments``)."""
        return self.replay_segments

    @property
    def n_segments(self) -> int:
        """Number of finished segments stored now (at most ``capacity``)."""
        return len(self.segment_slots)

    def size(self) -> int:
        """Steps per env stored in finished segments."""
        return self.n_segments * self.buffer_size

    @property
    def n_samples(self) -> int:
        """Transitions stored in finished segments (all envs)."""
        return self.size() * self.n_envs

    # --- writing ---

    def reset(self) -> None:
        """Forget every segment."""
        super().reset()
        self.segment_slots: list[int] = []
        self.write_slot = -1
        self._flat: dict[str, Any] | None = None
        #: ``log pi(a|s)`` of the stored actions used by the last V-trace computation, ``(segments, steps, envs)``
        self.current_log_probs: np.ndarray | None = None

    def start_segment(self) -> None:
        """Start writing a new segment into the slot that no finished segment uses."""
        self.write_slot = (self.segment_slots[-1] + 1) % self.n_slots if self.segment_slots else 0
        assert self.write_slot not in self.segment_slots
        self.pos = 0
        self.full = False
        self._flat = None

    def add(  # type: ignore[override]
        self,
        obs: Obs,
        action: np.ndarray,
        reward: np.ndarray,
        episode_start: np.ndarray,
        done: np.ndarray,
        log_prob: th.Tensor,
        behaviour_params: th.Tensor,
        terminal_observations: dict[int, Any] | None = None,
    ) -> None:
        """
        Store one step of every env.

        :param obs: Raw observations the actions were taken in
        :param action: Actions taken
        :param reward: Raw rewards (no time-out bootstrap folded in)
        :param episode_start: Whether ``obs`` is the first observation of an episode
        :param done: Whether the episode ended at this step (terminated or truncated)
        :param log_prob: Behaviour log-probabilities of ``action``
        :param behaviour_params: Behaviour distribution parameters (see ``distribution_param_dim``)
        :param terminal_observations: ``{env index: terminal observation}`` of the envs whose episode was
            truncated (time-out) at this step; their bootstrap value is recomputed at every reuse
        """
        if self.write_slot < 0 or self.full:
            raise RuntimeError("call start_segment() before add(); a segment holds buffer_size steps")
        index = (self.write_slot, self.pos)

        def put(store: np.ndarray, value: Any) -> None:
            store[index] = np.asarray(value).reshape(store[index].shape)

        _map2(put, self.observations, obs)
        self.actions[index] = np.asarray(action).reshape((self.n_envs, self.action_dim))
        self.rewards[index] = reward
        self.episode_starts[index] = episode_start
        self.dones[index] = done
        self.log_probs[index] = log_prob.detach().cpu().numpy().reshape(self.n_envs)
        self.behaviour_params[index] = behaviour_params.detach().cpu().numpy().reshape(self.n_envs, self.n_params)
        self.truncated[index] = False
        for env_idx, terminal_obs in (terminal_observations or {}).items():
            self.truncated[(*index, env_idx)] = True

            def put_terminal(store: np.ndarray, value: Any, env_idx: int = env_idx) -> None:
                store[(*index, env_idx)] = np.asarray(value).reshape(store[(*index, env_idx)].shape)

            _map2(put_terminal, self.terminal_observations, terminal_obs)
        self.pos += 1
        if self.pos == self.buffer_size:
            self.full = True

    def end_segment(self, last_obs: Obs) -> None:
        """
        Finish the segment being written.

        :param last_obs: The observation after its last step
        """
        if not self.full:
            raise RuntimeError(f"a segment needs {self.buffer_size} steps, got {self.pos}")

        def put(store: np.ndarray, value: Any) -> None:
            store[self.write_slot] = np.asarray(value).reshape(store[self.write_slot].shape)

        _map2(put, self.last_observations, last_obs)
        self.segment_slots.append(self.write_slot)
        if len(self.segment_slots) > self.replay_segments:
            self.segment_slots.pop(0)  # the oldest policy's segment leaves the buffer
        self.write_slot = -1
        self._flat = None
        self.current_log_probs = None

    def newest_observations(self) -> Obs:
        """Raw observations of the newest finished segment, one row per transition."""
        if not self.segment_slots:
            raise RuntimeError("the buffer holds no finished segment")
        slot = self.segment_slots[-1]
        return _map(lambda x: x[slot].reshape(-1, *x.shape[3:]), self.observations)

    # --- targets ---

    def compute_returns_and_advantage(  # type: ignore[override]
        self,
        predict_values: Callable[..., th.Tensor],
        chunk_size: int = 1 << 16,
        reward_scale: float = 1.0,
        predict_log_prob: Callable[[PyTorchObs, th.Tensor], th.Tensor] | None = None,
        rho_bar: float | None = None,
        c_bar: float | None = None,
        log_prob: np.ndarray | None = None,
    ) -> None:
        """
        Values, returns (the critic's targets) and advantages for every stored segment, from one batched pass
        of ``predict_values`` over all stored observations, segment-end observations and terminal observations
        of time-outs.

        Without ``predict_log_prob``: TD(lambda) returns and GAE(gamma, lambda), as SB3's ``RolloutBuffer``.
        With it: V-trace (Espeholt et al. 2018) relative to each step's behaviour policy, with
        ``rho = min(rho_bar, pi / mu)`` and ``c = lambda * min(c_bar, pi / mu)``::

            v_t - V(s_t) = rho_t * delta_t + gamma * c_t * (v_{t+1} - V(s_{t+1}))       (the critic's targets v_t)
            A_t = delta_t + gamma * lambda * (v_{t+1} - V(s_{t+1}))                       (the advantages)

        ``A_t`` is the lambda-return of the action actually taken (its own ratio belongs to the policy term),
        with the later steps corrected by V-trace; on-policy (``pi = mu``, ``rho_bar, c_bar >= 1``) both
        reduce exactly to TD(lambda) and GAE.

        The step after a time-out is bootstrapped with the value of its terminal observation; a termination
        bootstraps zero; each segment's last step bootstraps with the value of the observation after it.

        :param predict_values: The critic: observations (normalised by the caller if needed) -> values
        :param chunk_size: Maximum rows per critic call (bounds peak memory, not the result)
        :param reward_scale: Factor applied to the stored (raw) rewards, e.g. the inverse running std of the
            discounted return
        :param predict_log_prob: ``(observations, actions) -> log pi(a|s)`` of the current policy, for V-trace
        :param rho_bar: V-trace truncation of the importance weight of the TD errors (``None``: ``vtrace_rho_bar``)
        :param c_bar: V-trace truncation of the traces (``None``: ``vtrace_c_bar``)
        :param log_prob: For V-trace, ``log pi(a|s)`` of the stored actions as an earlier call with the same
            policy left it in :attr:`current_log_probs`, instead of calling ``predict_log_prob`` again
        """
        if self.n_segments == 0:
            raise RuntimeError("the buffer holds no finished segment")
        slots = np.asarray(self.segment_slots)
        n_seg, n, n_envs = len(slots), self.buffer_size, self.n_envs
        truncated = self.truncated[slots]
        obs = _map(lambda x: x[slots].reshape(n_seg * n * n_envs, *x.shape[3:]), self.observations)
        last = _map(lambda x: x[slots].reshape(n_seg * n_envs, *x.shape[2:]), self.last_observations)
        terminal = _map(lambda x: x[slots][truncated], self.terminal_observations)
        batch = _concat([obs, last, terminal])
        values_all = self._predict(predict_values, batch, chunk_size)
        n_obs, n_last = n_seg * n * n_envs, n_seg * n_envs
        values = values_all[:n_obs].reshape(n_seg, n, n_envs)
        last_values = values_all[n_obs : n_obs + n_last].reshape(n_seg, n_envs)
        terminal_values = values_all[n_obs + n_last :]

        dones = self.dones[slots]
        next_values = np.empty_like(values)
        next_values[:, :-1] = values[:, 1:]
        next_values[:, -1] = last_values
        next_values *= 1.0 - dones
        next_values[truncated] = terminal_values
        deltas = td_errors(self.rewards[slots] * np.float32(reward_scale), values, next_values, self.gamma)
        not_done = 1.0 - dones
        if predict_log_prob is None and log_prob is None:
            corrections, advantages = gae(deltas, not_done, self.gamma, self.gae_lambda)
        else:
            if log_prob is None:
                assert predict_log_prob is not None
                actions = self.actions[slots].reshape(n_obs, self.action_dim)
                log_prob = self._predict_log_prob(predict_log_prob, obs, actions, chunk_size).reshape(n_seg, n, n_envs)
            elif log_prob.shape != values.shape:
                raise ValueError(f"log_prob has shape {log_prob.shape}, the stored segments {values.shape}")
            self.current_log_probs = log_prob
            log_ratios = log_prob - self.log_probs[slots]
            rho_bar = self.vtrace_rho_bar if rho_bar is None else rho_bar
            c_bar = self.vtrace_c_bar if c_bar is None else c_bar
            corrections, advantages = vtrace(deltas, log_ratios, not_done, self.gamma, self.gae_lambda, rho_bar, c_bar)
        returns = corrections + values  # the critic's targets: TD(lambda) returns, or V-trace's v_t
        self.values[slots] = values
        self.advantages[slots] = advantages
        self.returns[slots] = returns

        ages = np.broadcast_to((n_seg - 1 - np.arange(n_seg))[:, None, None], (n_seg, n, n_envs))
        flat = {
            "observations": obs,
            "actions": self.actions[slots].reshape(n_obs, self.action_dim),
            "old_values": self.values[slots].reshape(n_obs),
            "old_log_prob": self.log_probs[slots].reshape(n_obs),
            "advantages": self.advantages[slots].reshape(n_obs),
            "returns": self.returns[slots].reshape(n_obs),
            "behaviour_params": self.behaviour_params[slots].reshape(n_obs, self.n_params),
            "segment_ages": ages.reshape(n_obs),
        }
        self._flat = {key: _map(self.to_torch, value) for key, value in flat.items()}
        self._flat["actions"] = self._flat["actions"].float()

    def _predict(self, predict_values: Callable[..., th.Tensor], batch: Any, chunk_size: int) -> np.ndarray:
        n_rows = len(next(iter(batch.values())) if isinstance(batch, dict) else batch)
        out = []
        with th.no_grad():
            for start in range(0, n_rows, chunk_size):
                chunk = _map(lambda x, start=start: self.to_torch(x[start : start + chunk_size]), batch)
                values = predict_values(chunk)
                out.append(values.reshape(-1).cpu().numpy())
        return np.concatenate(out).astype(np.float32) if out else np.zeros(0, dtype=np.float32)

    def _predict_log_prob(
        self,
        predict_log_prob: Callable[[PyTorchObs, th.Tensor], th.Tensor],
        obs: Any,
        actions: np.ndarray,
        chunk_size: int,
    ) -> np.ndarray:
        out = []
        with th.no_grad():
            for start in range(0, len(actions), chunk_size):
                chunk = _map(lambda x, start=start: self.to_torch(x[start : start + chunk_size]), obs)
                chunk_actions = self.to_torch(actions[start : start + chunk_size]).float()
                out.append(predict_log_prob(chunk, chunk_actions).reshape(-1).cpu().numpy())
        return np.concatenate(out).astype(np.float32)

    # --- reading ---

    def get(self, batch_size: int | None = None) -> Generator[MultiPolicyRolloutBufferSamples, None, None]:  # type: ignore[override]
        """
        One pass over every stored transition in random order, in minibatches of ``batch_size`` (all at once
        if ``None``), across segments. Call :meth:`compute_returns_and_advantage` first.
        """
        for index in self.minibatch_indices(batch_size):
            yield self._get_samples(index)

    def minibatch_indices(self, batch_size: int | None = None) -> Generator[th.Tensor, None, None]:
        """
        The minibatches of :meth:`get` as indices into :meth:`all_samples` (the same draws of numpy's global
        random generator), for a caller that needs only some of the fields.
        """
        if self._flat is None:
            raise RuntimeError("call compute_returns_and_advantage() after the last change of the buffer")
        n_total = self.n_samples
        indices = np.random.permutation(n_total)
        batch_size = n_total if batch_size is None else batch_size
        for start in range(0, n_total, batch_size):
            yield th.as_tensor(indices[start : start + batch_size], device=self.device)

    def all_samples(self) -> MultiPolicyRolloutBufferSamples:
        """Every stored transition, oldest segment first (no copy of the cached tensors)."""
        if self._flat is None:
            raise RuntimeError("call compute_returns_and_advantage() after the last change of the buffer")
        return MultiPolicyRolloutBufferSamples(**self._flat)

    def _get_samples(self, batch_inds: np.ndarray | th.Tensor, env: Any = None) -> MultiPolicyRolloutBufferSamples:  # type: ignore[override]
        index = th.as_tensor(batch_inds, device=self.device)
        assert self._flat is not None
        return MultiPolicyRolloutBufferSamples(**{key: _map(lambda x: x[index], value) for key, value in self._flat.items()})


def _concat(parts: list[Any]) -> Any:
    if isinstance(parts[0], dict):
        return {key: np.concatenate([part[key] for part in parts]) for key in parts[0]}
    return np.concatenate(parts)


class DictMultiPolicyRolloutBuffer(MultiPolicyRolloutBuffer):
    """:class:`MultiPolicyRolloutBuffer` for ``Dict`` observation spaces (``MultiInputPolicy``)."""

    observation_space: spaces.Dict
    obs_shape: dict[str, tuple[int, ...]]  # type: ignore[assignment]

    def __init__(
        self, buffer_size: int, observation_space: spaces.Dict, action_space: spaces.Space, *args: Any, **kwargs: Any
    ):
        if not isinstance(observation_space, spaces.Dict):
            raise TypeError(f"DictMultiPolicyRolloutBuffer needs a Dict observation space, got {observation_space}")
        super().__init__(buffer_size, observation_space, action_space, *args, **kwargs)

    def _obs_zeros(self, prefix: tuple[int, ...]) -> Any:
        return {
            key: np.zeros((*prefix, *shape), dtype=self.observation_space.spaces[key].dtype)
            for key, shape in self.obs_shape.items()
        }
