"""MultiPolicyRolloutBuffer against SB3's RolloutBuffer and a hand-written reference."""

import numpy as np
import pytest
import torch as th
from gymnasium import spaces
from stable_baselines3.common.buffers import RolloutBuffer

from sb3_trpo_replay import DictMultiPolicyRolloutBuffer, MultiPolicyRolloutBuffer

GAMMA, LAMBDA = 0.9, 0.8
OBS_SPACE = spaces.Box(-10, 10, (3,), np.float32)
ACTION_SPACE = spaces.Box(-1, 1, (2,), np.float32)


def value_fn(obs: th.Tensor) -> th.Tensor:
    """A fixed, non-trivial 'critic'."""
    return (th.sin(obs) * th.tensor([1.0, -2.0, 0.5])).sum(dim=-1, keepdim=True)


def value_np(obs: np.ndarray) -> np.ndarray:
    return value_fn(th.as_tensor(obs, dtype=th.float32)).squeeze(-1).numpy()


def random_segment(rng: np.random.Generator, n_steps: int, n_envs: int, p_done: float, p_trunc: float) -> dict:
    """One segment of fake data: dones, time-outs (a subset of dones) and consistent episode starts."""
    dones = rng.random((n_steps, n_envs)) < p_done
    truncated = dones & (rng.random((n_steps, n_envs)) < p_trunc)
    first_start = rng.random(n_envs) < 0.5
    episode_starts = np.concatenate([first_start[None], dones[:-1]]).astype(np.float32)
    return dict(
        obs=rng.normal(size=(n_steps, n_envs, 3)).astype(np.float32),
        actions=rng.uniform(-1, 1, size=(n_steps, n_envs, 2)).astype(np.float32),
        rewards=rng.normal(size=(n_steps, n_envs)).astype(np.float32),
        episode_starts=episode_starts,
        dones=dones.astype(np.float32),
        truncated=truncated,
        terminal_obs=rng.normal(size=(n_steps, n_envs, 3)).astype(np.float32),
        last_obs=rng.normal(size=(n_envs, 3)).astype(np.float32),
        log_probs=rng.normal(size=(n_steps, n_envs)).astype(np.float32),
        params=rng.normal(size=(n_steps, n_envs, 4)).astype(np.float32),
    )


def fill(buffer: MultiPolicyRolloutBuffer, seg: dict) -> None:
    """Write one segment."""
    buffer.start_segment()
    for t in range(buffer.buffer_size):
        truncated = [e for e in range(buffer.n_envs) if seg["truncated"][t, e]]
        buffer.add(
            seg["obs"][t],
            seg["actions"][t],
            seg["rewards"][t],
            seg["episode_starts"][t],
            seg["dones"][t],
            th.as_tensor(seg["log_probs"][t]),
            th.as_tensor(seg["params"][t]),
            {e: seg["terminal_obs"][t, e] for e in truncated},
        )
    buffer.end_segment(seg["last_obs"])


def reference_gae(seg: dict, gamma: float = GAMMA, lam: float = LAMBDA) -> tuple[np.ndarray, np.ndarray]:
    """Slow, obvious GAE: loops over envs and steps; time-outs bootstrap V(terminal obs), terminations 0."""
    n_steps, n_envs = seg["rewards"].shape
    values = value_np(seg["obs"])
    advantages = np.zeros((n_steps, n_envs))
    for e in range(n_envs):
        gae = 0.0
        for t in reversed(range(n_steps)):
            if seg["dones"][t, e]:
                next_value = float(value_np(seg["terminal_obs"][t, e])) if seg["truncated"][t, e] else 0.0
                gae = 0.0
            elif t + 1 < n_steps:
                next_value = values[t + 1, e]
            else:
                next_value = float(value_np(seg["last_obs"][e]))
            delta = seg["rewards"][t, e] + gamma * next_value - values[t, e]
            gae = delta + gamma * lam * gae
            advantages[t, e] = gae
    return advantages, advantages + values


def make_buffer(n_steps: int = 7, n_envs: int = 3, replay_segments: int = 3, **kwargs: float) -> MultiPolicyRolloutBuffer:
    return MultiPolicyRolloutBuffer(
        n_steps,
        OBS_SPACE,
        ACTION_SPACE,
        device="cpu",
        gamma=GAMMA,
        gae_lambda=LAMBDA,
        n_envs=n_envs,
        replay_segments=replay_segments,
        **kwargs,
    )


def test_one_segment_equals_sb3_rollout_buffer():
    rng = np.random.default_rng(0)
    n_steps, n_envs = 11, 4
    seg = random_segment(rng, n_steps, n_envs, p_done=0.2, p_trunc=0.0)
    ours = make_buffer(n_steps, n_envs)
    fill(ours, seg)
    ours.compute_returns_and_advantage(value_fn)

    sb3 = RolloutBuffer(n_steps, OBS_SPACE, ACTION_SPACE, device="cpu", gamma=GAMMA, gae_lambda=LAMBDA, n_envs=n_envs)
    values = value_np(seg["obs"])
    for t in range(n_steps):
        sb3.add(
            seg["obs"][t],
            seg["actions"][t],
            seg["rewards"][t],
            seg["episode_starts"][t],
            th.as_tensor(values[t]),
            th.as_tensor(seg["log_probs"][t]),
        )
    sb3.compute_returns_and_advantage(th.as_tensor(value_np(seg["last_obs"])), seg["dones"][-1])
    slot = ours.segment_slots[0]
    np.testing.assert_allclose(ours.advantages[slot], sb3.advantages, rtol=1e-5, atol=1e-5)
    np.testing.assert_allclose(ours.returns[slot], sb3.returns, rtol=1e-5, atol=1e-5)


def test_time_outs_equal_sb3_with_bootstrap_folded_into_rewards():
    """SB3 adds gamma * V(terminal obs) to a time-out's reward at collection; we recompute it. Same result."""
    rng = np.random.default_rng(1)
    n_steps, n_envs = 13, 3
    seg = random_segment(rng, n_steps, n_envs, p_done=0.3, p_trunc=0.6)
    assert seg["truncated"].any()
    ours = make_buffer(n_steps, n_envs)
    fill(ours, seg)
    ours.compute_returns_and_advantage(value_fn)

    sb3 = RolloutBuffer(n_steps, OBS_SPACE, ACTION_SPACE, device="cpu", gamma=GAMMA, gae_lambda=LAMBDA, n_envs=n_envs)
    values = value_np(seg["obs"])
    rewards = seg["rewards"] + GAMMA * value_np(seg["terminal_obs"]) * seg["truncated"]
    for t in range(n_steps):
        sb3.add(
            seg["obs"][t],
            seg["actions"][t],
            rewards[t],
            seg["episode_starts"][t],
            th.as_tensor(values[t]),
            th.as_tensor(seg["log_probs"][t]),
        )
    sb3.compute_returns_and_advantage(th.as_tensor(value_np(seg["last_obs"])), seg["dones"][-1])
    np.testing.assert_allclose(ours.advantages[ours.segment_slots[0]], sb3.advantages, rtol=1e-5, atol=1e-5)


@pytest.mark.parametrize("seed", range(5))
def test_several_segments_equal_reference(seed):
    rng = np.random.default_rng(seed)
    n_steps, n_envs, capacity = int(rng.integers(1, 9)), int(rng.integers(1, 4)), int(rng.integers(1, 4))
    buffer = make_buffer(n_steps, n_envs, capacity)
    segments = [random_segment(rng, n_steps, n_envs, p_done=0.25, p_trunc=0.5) for _ in range(capacity + 2)]
    for seg in segments:
        fill(buffer, seg)
    buffer.compute_returns_and_advantage(value_fn)
    kept = segments[-capacity:]
    assert buffer.n_segments == capacity
    for slot, seg in zip(buffer.segment_slots, kept, strict=True):
        advantages, returns = reference_gae(seg)
        np.testing.assert_allclose(buffer.advantages[slot], advantages, rtol=1e-4, atol=1e-5)
        np.testing.assert_allclose(buffer.returns[slot], returns, rtol=1e-4, atol=1e-5)
        np.testing.assert_allclose(buffer.values[slot], value_np(seg["obs"]), rtol=1e-6)
    # The flat view is ordered oldest segment first, time-major inside a segment
    samples = buffer.all_samples()
    expected_obs = np.concatenate([seg["obs"].reshape(-1, 3) for seg in kept])
    np.testing.assert_array_equal(samples.observations.numpy(), expected_obs)
    expected_ages = np.concatenate([np.full(n_steps * n_envs, capacity - 1 - i) for i in range(capacity)])
    np.testing.assert_array_equal(samples.segment_ages.numpy(), expected_ages)


def test_ring_keeps_newest_segments_in_order_and_preallocates():
    buffer = make_buffer(n_steps=4, n_envs=2, replay_segments=3)
    arrays = {name: value for name, value in vars(buffer).items() if isinstance(value, np.ndarray)}
    nbytes = sum(a.nbytes for a in arrays.values())
    rng = np.random.default_rng(3)
    segments = []
    for i in range(10):
        seg = random_segment(rng, 4, 2, 0.1, 0.5)
        seg["rewards"][:] = i  # tag each segment
        segments.append(seg)
        fill(buffer, seg)
        assert buffer.n_segments == min(i + 1, 3)
        assert buffer.capacity == 3
        stored = [int(buffer.rewards[slot][0, 0]) for slot in buffer.segment_slots]
        assert stored == list(range(max(0, i - 2), i + 1))
        buffer.compute_returns_and_advantage(value_fn)
    # No array was reallocated or grew: memory is bounded by the capacity
    for name, array in arrays.items():
        assert getattr(buffer, name) is array, name
    assert sum(getattr(buffer, name).nbytes for name in arrays) == nbytes
    assert buffer.size() == 3 * 4
    assert buffer.n_samples == 3 * 4 * 2


def test_minibatches_cover_every_sample_once():
    rng = np.random.default_rng(4)
    buffer = make_buffer(n_steps=5, n_envs=3, replay_segments=2)
    for _ in range(3):
        fill(buffer, random_segment(rng, 5, 3, 0.2, 0.5))
    buffer.compute_returns_and_advantage(value_fn)
    everything = buffer.all_samples()
    seen = []
    for batch in buffer.get(batch_size=4):
        assert len(batch.returns) <= 4
        seen.append(batch.observations.numpy())
    seen_rows = np.concatenate(seen)
    assert len(seen_rows) == buffer.n_samples == 30
    as_set = {tuple(row) for row in seen_rows}
    assert as_set == {tuple(row) for row in everything.observations.numpy()}


def test_interrupted_segment_is_not_used_and_errors_are_clear():
    rng = np.random.default_rng(5)
    buffer = make_buffer(n_steps=3, n_envs=1, replay_segments=2)
    with pytest.raises(RuntimeError, match="start_segment"):
        buffer.add(np.zeros((1, 3)), np.zeros((1, 2)), np.zeros(1), np.zeros(1), np.zeros(1), th.zeros(1), th.zeros(1, 4))
    with pytest.raises(RuntimeError, match="no finished segment"):
        buffer.compute_returns_and_advantage(value_fn)
    fill(buffer, random_segment(rng, 3, 1, 0.0, 0.0))
    buffer.start_segment()  # e.g. a callback stopped the collection here
    assert buffer.n_segments == 1
    with pytest.raises(RuntimeError, match="needs 3 steps"):
        buffer.end_segment(np.zeros((1, 3)))
    with pytest.raises(RuntimeError, match="compute_returns_and_advantage"):
        next(buffer.get())
    with pytest.raises(ValueError, match="replay_segments"):
        make_buffer(replay_segments=0)


def test_dict_buffer():
    obs_space = spaces.Dict({"a": spaces.Box(-1, 1, (3,), np.float32), "b": spaces.Discrete(4)})
    buffer = DictMultiPolicyRolloutBuffer(4, obs_space, spaces.Discrete(2), device="cpu", n_envs=2, replay_segments=2)
    rng = np.random.default_rng(6)
    for _ in range(3):
        buffer.start_segment()
        for t in range(4):
            obs = {"a": rng.normal(size=(2, 3)).astype(np.float32), "b": rng.integers(0, 4, size=2)}
            terminal = {1: {"a": np.ones(3, np.float32), "b": 3}} if t == 1 else {}
            done = np.array([0.0, 1.0 if t == 1 else 0.0])
            buffer.add(
                obs, rng.integers(0, 2, size=(2, 1)), np.ones(2), np.zeros(2), done, th.zeros(2), th.zeros(2, 2), terminal
            )
        buffer.end_segment({"a": np.zeros((2, 3), np.float32), "b": np.zeros(2)})

    def dict_value(obs: dict) -> th.Tensor:
        return obs["a"].float().sum(dim=1) + obs["b"].float().flatten()

    buffer.compute_returns_and_advantage(dict_value)
    samples = buffer.all_samples()
    assert set(samples.observations) == {"a", "b"}
    assert samples.observations["a"].shape == (2 * 4 * 2, 3)
    assert buffer.truncated[buffer.segment_slots[0]][1, 1]
    np.testing.assert_array_equal(buffer.terminal_observations["a"][buffer.segment_slots[0]][1, 1], np.ones(3))
    assert np.isfinite(samples.advantages.numpy()).all()
    with pytest.raises(TypeError, match="Dict observation space"):
        DictMultiPolicyRolloutBuffer(4, OBS_SPACE, ACTION_SPACE)
