"""A critic that sees the behaviour policy (``critic_sees_behaviour``): the buffer, the policy and the algorithm."""

import gymnasium as gym
import numpy as np
import pytest
import torch as th
from test_buffers import ACTION_SPACE, GAMMA, LAMBDA, OBS_SPACE, fill, random_segment

from sb3_trpo_replay import MultiPolicyRolloutBuffer, TRPOReplay
from sb3_trpo_replay.policies import TRPOReplayPolicy

PARAM_WEIGHTS = np.array([0.7, -1.3, 0.4, 2.1], dtype=np.float32)


def behaviour_value_fn(obs: th.Tensor, params: th.Tensor) -> th.Tensor:
    """A fixed 'critic' of the observation and the behaviour parameters."""
    obs_part = (th.sin(obs) * th.tensor([1.0, -2.0, 0.5])).sum(dim=-1, keepdim=True)
    return obs_part + (th.cos(params) * th.as_tensor(PARAM_WEIGHTS)).sum(dim=-1, keepdim=True)


def behaviour_value_np(obs: np.ndarray, params: np.ndarray) -> np.ndarray:
    return behaviour_value_fn(th.as_tensor(obs), th.as_tensor(params)).squeeze(-1).numpy()


def with_bootstrap_params(rng: np.random.Generator, seg: dict) -> dict:
    n_steps, n_envs = seg["rewards"].shape
    seg["terminal_params"] = rng.normal(size=(n_steps, n_envs, 4)).astype(np.float32)
    seg["last_params"] = rng.normal(size=(n_envs, 4)).astype(np.float32)
    return seg


def reference_gae_with_behaviour(seg: dict) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Slow GAE where every value is V(s, the parameters of the policy that collected s's segment at s)."""
    n_steps, n_envs = seg["rewards"].shape
    values = np.zeros((n_steps, n_envs))
    for t in range(n_steps):
        for e in range(n_envs):
            values[t, e] = behaviour_value_np(seg["obs"][t, e][None], seg["params"][t, e][None])[0]
    advantages = np.zeros((n_steps, n_envs))
    for e in range(n_envs):
        gae = 0.0
        for t in reversed(range(n_steps)):
            if seg["dones"][t, e]:
                gae = 0.0
                next_value = 0.0
                if seg["truncated"][t, e]:
                    next_value = behaviour_value_np(seg["terminal_obs"][t, e][None], seg["terminal_params"][t, e][None])[0]
            elif t + 1 < n_steps:
                next_value = values[t + 1, e]
            else:
                next_value = behaviour_value_np(seg["last_obs"][e][None], seg["last_params"][e][None])[0]
            delta = seg["rewards"][t, e] + GAMMA * next_value - values[t, e]
            gae = delta + GAMMA * LAMBDA * gae
            advantages[t, e] = gae
    return values, advantages, advantages + values


@pytest.mark.parametrize("seed", range(3))
def test_buffer_gives_each_value_its_behaviour_params(seed):
    rng = np.random.default_rng(seed)
    n_steps, n_envs, capacity = 6, 3, 3
    buffer = MultiPolicyRolloutBuffer(
        n_steps, OBS_SPACE, ACTION_SPACE, device="cpu", gamma=GAMMA, gae_lambda=LAMBDA, n_envs=n_envs, replay_segments=capacity
    )
    segments = [with_bootstrap_params(rng, random_segment(rng, n_steps, n_envs, p_done=0.3, p_trunc=0.6)) for _ in range(4)]
    assert any(seg["truncated"].any() for seg in segments[-capacity:])
    for seg in segments:
        fill(buffer, seg, bootstrap_params=True)
    buffer.compute_returns_and_advantage(behaviour_value_fn, chunk_size=5, behaviour_input=True)
    for slot, seg in zip(buffer.segment_slots, segments[-capacity:], strict=True):
        values, advantages, returns = reference_gae_with_behaviour(seg)
        np.testing.assert_allclose(buffer.values[slot], values, rtol=1e-5, atol=1e-5)
        np.testing.assert_allclose(buffer.advantages[slot], advantages, rtol=1e-4, atol=1e-5)
        np.testing.assert_allclose(buffer.returns[slot], returns, rtol=1e-4, atol=1e-5)
    # without behaviour_input the critic is called with the observations alone, as before
    buffer.compute_returns_and_advantage(lambda obs: behaviour_value_fn(obs, th.zeros(len(obs), 4)))


def test_buffer_refuses_unrecorded_bootstrap_params():
    rng = np.random.default_rng(3)
    buffer = MultiPolicyRolloutBuffer(4, OBS_SPACE, ACTION_SPACE, device="cpu", n_envs=2, replay_segments=2)
    seg = with_bootstrap_params(rng, random_segment(rng, 4, 2, p_done=0.0, p_trunc=0.0))
    fill(buffer, seg)  # the bootstrap observations' parameters not recorded
    with pytest.raises(ValueError, match="behaviour parameters of every segment-end"):
        buffer.compute_returns_and_advantage(behaviour_value_fn, behaviour_input=True)
    buffer.compute_returns_and_advantage(lambda obs: behaviour_value_fn(obs, th.zeros(len(obs), 4)))  # still usable


def test_buffer_pickled_before_the_bootstrap_params_loads():
    import pickle

    rng = np.random.default_rng(4)
    buffer = MultiPolicyRolloutBuffer(4, OBS_SPACE, ACTION_SPACE, device="cpu", n_envs=2, replay_segments=2)
    fill(buffer, with_bootstrap_params(rng, random_segment(rng, 4, 2, p_done=0.2, p_trunc=0.5)), bootstrap_params=True)
    state = buffer.__getstate__()
    del state["terminal_behaviour_params"], state["last_behaviour_params"]
    old = MultiPolicyRolloutBuffer.__new__(MultiPolicyRolloutBuffer)
    old.__setstate__(pickle.loads(pickle.dumps(state)))
    assert old.terminal_behaviour_params.shape == buffer.terminal_behaviour_params.shape
    assert np.isnan(old.last_behaviour_params).all()
    old.compute_returns_and_advantage(lambda obs: behaviour_value_fn(obs, th.zeros(len(obs), 4)))


def make_policy(critic_sees_behaviour: bool, action_space: gym.Space = ACTION_SPACE) -> TRPOReplayPolicy:
    th.manual_seed(0)
    return TRPOReplayPolicy(
        OBS_SPACE, action_space, lambda _: 1e-3, critic_sees_behaviour=critic_sees_behaviour, normalize_observations=False
    )


@pytest.mark.parametrize("action_space", [ACTION_SPACE, gym.spaces.Discrete(3)])
def test_policy_critic_input(action_space):
    policy = make_policy(True, action_space)
    first = policy.mlp_extractor.value_net[0]
    assert first.in_features == 3 + policy.n_distribution_params
    assert make_policy(False, action_space).mlp_extractor.value_net[0].in_features == 3
    assert policy.mlp_extractor.policy_net[0].in_features == 3  # the actor is unchanged
    obs = th.as_tensor(np.random.default_rng(0).normal(size=(8, 3)).astype(np.float32))
    with th.no_grad():
        own = policy.distribution_params(policy.get_distribution(obs))
        default = policy.predict_values(obs)
        th.testing.assert_close(default, policy.predict_values(obs, own))
        other = policy.predict_values(obs, own.roll(1, dims=0))
    assert not th.allclose(default, other)
    if isinstance(action_space, gym.spaces.Box):  # the Gaussian's input: mean and log-std
        mean, std = th.chunk(own, 2, dim=1)
        th.testing.assert_close(policy.critic_behaviour_input(own), th.cat([mean, std.log()], dim=1))
    # forward() and evaluate_actions() give the current policy's values
    _, values, _ = policy(obs)
    th.testing.assert_close(values, default)


def test_algorithm_records_and_uses_the_behaviour_params(monkeypatch, tmp_path):
    # Pendulum's time limit (200 steps) falls inside a 250-step segment: time-outs and their terminal observations
    model = TRPOReplay(
        "MlpPolicy",
        "Pendulum-v1",
        n_steps=250,
        replay_segments=2,
        n_vf_updates=3,
        n_policy_updates=2,
        policy_kwargs=dict(critic_sees_behaviour=True, normalize_observations=False),
        seed=0,
    )
    model.learn(500)  # two segments, trained on
    buffer = model.rollout_buffer
    policy = model.policy
    # a third segment, collected with the trained policy and compared with it before it trains again
    callback = model._setup_learn(250, reset_num_timesteps=False)[1]
    callback.on_training_start(locals(), globals())
    assert model.collect_rollouts(model.env, callback, buffer, n_rollout_steps=250)
    slot = buffer.segment_slots[-1]
    truncated = buffer.truncated[slot]
    assert truncated.any()
    with th.no_grad():
        last = policy.distribution_params(policy.get_distribution(th.as_tensor(buffer.last_observations[slot])))
        terminal_obs = th.as_tensor(buffer.terminal_observations[slot][truncated])
        terminal = policy.distribution_params(policy.get_distribution(terminal_obs))
    np.testing.assert_allclose(buffer.last_behaviour_params[slot], last.numpy(), rtol=1e-6)
    np.testing.assert_allclose(buffer.terminal_behaviour_params[slot][truncated], terminal.numpy(), rtol=1e-6)
    assert np.isnan(buffer.terminal_behaviour_params[slot][~truncated]).all()

    # the critic fit sees each sample's behaviour parameters
    seen = []
    fit = policy.predict_values_normalized

    def spy(obs, behaviour_params=None):
        seen.append(behaviour_params)
        return fit(obs, behaviour_params)

    monkeypatch.setattr(policy, "predict_values_normalized", spy)
    model.train()
    assert len(seen) >= model.n_vf_updates and all(params is not None for params in seen)

    # saved and loaded with the option
    model.save(tmp_path / "model")
    loaded = TRPOReplay.load(tmp_path / "model")
    assert loaded.policy.critic_sees_behaviour
    obs = th.as_tensor(buffer.observations[slot].reshape(-1, 3))
    with th.no_grad():
        th.testing.assert_close(loaded.policy.predict_values(obs), fit(policy.normalize_obs(obs)))


def test_discrete_policy_trains_with_the_option():
    kwargs = dict(n_steps=64, n_vf_updates=2, n_policy_updates=2, seed=0)
    model = TRPOReplay("MlpPolicy", "CartPole-v1", policy_kwargs=dict(critic_sees_behaviour=True), **kwargs)
    model.learn(256)
    assert all(th.isfinite(param).all() for param in model.policy.parameters())
