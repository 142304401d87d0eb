"""V-trace targets and advantages of the multi-policy buffer against a slow reference written from the sums of
IMPALA's definition (Espeholt et al. 2018, eq. 1), and reward scaling against scaled rewards."""

import numpy as np
import pytest
import torch as th
from conftest import edit_model_data
from test_buffers import GAMMA, LAMBDA, fill, make_buffer, random_segment, reference_gae, value_fn, value_np

from sb3_trpo_replay import TRPOReplay


def log_prob_fn(shift: float):
    """A fixed, non-trivial 'current policy': log pi(a|s) that differs from the stored behaviour log-probs."""

    def predict_log_prob(obs: th.Tensor, actions: th.Tensor) -> th.Tensor:
        return -(actions - shift * th.tanh(obs[:, :2])).square().sum(dim=1)

    return predict_log_prob


def reference_vtrace(seg: dict, log_pi: np.ndarray, rho_bar: float, c_bar: float, scale: float = 1.0):
    """
    v_s = V(x_s) + sum_{t >= s} gamma^(t-s) (prod_{s <= i < t} c_i) rho_t delta_t, the sum stopping at the end of
    the episode or the segment; A_s = delta_s + gamma * lambda * (v_{s+1} - V(x_{s+1})) within the episode.
    """
    n_steps, n_envs = seg["rewards"].shape
    values = value_np(seg["obs"])
    ratio = np.exp(log_pi - seg["log_probs"])
    rho = np.minimum(rho_bar, ratio)
    c = LAMBDA * np.minimum(c_bar, ratio)
    delta = np.zeros((n_steps, n_envs))
    for e in range(n_envs):
        for t in range(n_steps):
            if seg["dones"][t, e]:
                next_value = float(value_np(seg["terminal_obs"][t, e])) if seg["truncated"][t, e] else 0.0
            elif t + 1 < n_steps:
                next_value = values[t + 1, e]
            else:
                next_value = float(value_np(seg["last_obs"][e]))
            delta[t, e] = scale * seg["rewards"][t, e] + GAMMA * next_value - values[t, e]
    targets = np.zeros((n_steps, n_envs))
    advantages = np.zeros((n_steps, n_envs))
    for e in range(n_envs):
        for s in range(n_steps):
            total, product = 0.0, 1.0
            for t in range(s, n_steps):
                total += GAMMA ** (t - s) * product * rho[t, e] * delta[t, e]
                if seg["dones"][t, e]:
                    break
                product *= c[t, e]
            targets[s, e] = values[s, e] + total
    for e in range(n_envs):
        for s in range(n_steps):
            later = 0.0
            if not seg["dones"][s, e] and s + 1 < n_steps:
                later = targets[s + 1, e] - values[s + 1, e]
            advantages[s, e] = delta[s, e] + GAMMA * LAMBDA * later
    return targets, advantages


def stored_log_pi(seg: dict, shift: float) -> np.ndarray:
    obs = th.as_tensor(seg["obs"]).reshape(-1, 3)
    actions = th.as_tensor(seg["actions"]).reshape(-1, 2)
    return log_prob_fn(shift)(obs, actions).numpy().reshape(seg["rewards"].shape)


@pytest.mark.parametrize("rho_bar, c_bar", [(1.0, 1.0), (2.0, 0.5), (100.0, 100.0)])
def test_vtrace_equals_reference_on_every_segment(rho_bar, c_bar):
    rng = np.random.default_rng(3)
    n_steps, n_envs = 9, 3
    buffer = make_buffer(n_steps, n_envs, replay_segments=2)
    segments = [random_segment(rng, n_steps, n_envs, p_done=0.2, p_trunc=0.5) for _ in range(3)]
    for seg in segments:
        seg["log_probs"] = stored_log_pi(seg, shift=0.0) + rng.normal(scale=0.5, size=seg["log_probs"].shape)
        fill(buffer, seg)
    buffer.compute_returns_and_advantage(value_fn, predict_log_prob=log_prob_fn(0.3), rho_bar=rho_bar, c_bar=c_bar)
    for slot, seg in zip(buffer.segment_slots, segments[1:], strict=True):  # the first segment left the ring
        targets, advantages = reference_vtrace(seg, stored_log_pi(seg, 0.3), rho_bar, c_bar)
        np.testing.assert_allclose(buffer.returns[slot], targets, rtol=1e-4, atol=1e-4)
        np.testing.assert_allclose(buffer.advantages[slot], advantages, rtol=1e-4, atol=1e-4)
    ratio = np.exp(stored_log_pi(segments[-1], 0.3) - segments[-1]["log_probs"])
    assert (ratio < 1).any() and (ratio > 1).any()
    if rho_bar < 100:
        assert (ratio > min(rho_bar, c_bar)).any()  # a truncation was exercised


def test_vtrace_on_policy_is_gae():
    """pi = mu: V-trace's targets are the TD(lambda) returns and its advantages are GAE."""
    rng = np.random.default_rng(4)
    n_steps, n_envs = 10, 2
    seg = random_segment(rng, n_steps, n_envs, p_done=0.25, p_trunc=0.5)
    seg["log_probs"] = stored_log_pi(seg, 0.3)
    buffer = make_buffer(n_steps, n_envs)
    fill(buffer, seg)
    buffer.compute_returns_and_advantage(value_fn, predict_log_prob=log_prob_fn(0.3))
    advantages, returns = reference_gae(seg)
    slot = buffer.segment_slots[0]
    np.testing.assert_allclose(buffer.advantages[slot], advantages, rtol=1e-4, atol=1e-5)
    np.testing.assert_allclose(buffer.returns[slot], returns, rtol=1e-4, atol=1e-5)


def test_reward_scale_scales_the_stored_rewards_only():
    rng = np.random.default_rng(5)
    seg = random_segment(rng, 8, 2, p_done=0.2, p_trunc=0.5)
    buffer = make_buffer(8, 2)
    fill(buffer, seg)
    buffer.compute_returns_and_advantage(value_fn, reward_scale=0.25)
    scaled = dict(seg, rewards=seg["rewards"] * 0.25)
    advantages, returns = reference_gae(scaled)
    slot = buffer.segment_slots[0]
    np.testing.assert_allclose(buffer.advantages[slot], advantages, rtol=1e-4, atol=1e-5)
    np.testing.assert_allclose(buffer.returns[slot], returns, rtol=1e-4, atol=1e-5)
    np.testing.assert_array_equal(buffer.rewards[slot], seg["rewards"])  # the raw rewards are kept
    # V-trace with off-policy samples scales the rewards the same way
    buffer.compute_returns_and_advantage(value_fn, reward_scale=0.25, predict_log_prob=log_prob_fn(0.3))
    targets, vtrace_advantages = reference_vtrace(seg, stored_log_pi(seg, 0.3), 1.0, 1.0, scale=0.25)
    buffer2 = buffer
    np.testing.assert_allclose(buffer2.returns[buffer2.segment_slots[0]], targets, rtol=1e-4, atol=1e-4)
    np.testing.assert_allclose(buffer2.advantages[buffer2.segment_slots[0]], vtrace_advantages, rtol=1e-4, atol=1e-4)


def test_recursions_are_the_step_by_step_float32_loops_bit_for_bit():
    """The time-major recursions do the same float32 operations, in the same order, as a loop over the steps
    of (segments, steps, envs) arrays (the loop the published runs were trained with), so they equal it exactly."""
    from sb3_trpo_replay.returns import backward_recursion, vtrace_recursion

    rng = np.random.default_rng(6)
    shape = (3, 57, 2)
    deltas, rhos, traces = (rng.normal(size=shape).astype(np.float32) for _ in range(3))
    not_done = (rng.random(shape) > 0.1).astype(np.float32)
    gamma, lam = 0.99, 0.97

    expected = np.zeros_like(deltas)
    last = np.zeros((shape[0], shape[2]), dtype=np.float32)
    for step in reversed(range(shape[1])):
        last = deltas[:, step] + gamma * lam * not_done[:, step] * last
        expected[:, step] = last
    np.testing.assert_array_equal(backward_recursion(deltas, gamma * lam * not_done), expected)

    expected_corrections, expected_advantages = np.zeros_like(deltas), np.zeros_like(deltas)
    correction = np.zeros((shape[0], shape[2]), dtype=np.float32)
    for step in reversed(range(shape[1])):
        future = gamma * not_done[:, step] * correction
        expected_advantages[:, step] = deltas[:, step] + lam * future
        correction = rhos[:, step] * deltas[:, step] + traces[:, step] * future
        expected_corrections[:, step] = correction
    corrections, futures = vtrace_recursion(rhos * deltas, traces, gamma * not_done)
    assert corrections.dtype == futures.dtype == np.float32
    np.testing.assert_array_equal(corrections, expected_corrections)
    np.testing.assert_array_equal(deltas + lam * futures, expected_advantages)


def test_precomputed_log_probs_give_the_same_targets_and_are_checked():
    rng = np.random.default_rng(7)
    buffer = make_buffer(6, 2)
    for _ in range(2):
        seg = random_segment(rng, 6, 2, p_done=0.2, p_trunc=0.5)
        seg["log_probs"] = stored_log_pi(seg, 0.0) + rng.normal(scale=0.5, size=seg["log_probs"].shape)
        fill(buffer, seg)
    buffer.compute_returns_and_advantage(value_fn, predict_log_prob=log_prob_fn(0.3), rho_bar=1.0, c_bar=0.5)
    returns, advantages, log_probs = buffer.returns.copy(), buffer.advantages.copy(), buffer.current_log_probs
    assert log_probs is not None and log_probs.shape == (2, 6, 2)

    def must_not_be_called(obs, actions):
        raise AssertionError("predict_log_prob was called")

    buffer.compute_returns_and_advantage(value_fn, predict_log_prob=must_not_be_called, c_bar=0.5, log_prob=log_probs)
    np.testing.assert_array_equal(buffer.returns, returns)
    np.testing.assert_array_equal(buffer.advantages, advantages)
    with pytest.raises(ValueError, match="log_prob has shape"):
        buffer.compute_returns_and_advantage(value_fn, log_prob=log_probs[:1])


def test_the_pure_gae_and_vtrace_functions_equal_the_definitions():
    """returns.gae and returns.vtrace on plain arrays against IMPALA's sums and GAE's, one (segment, env) at a time."""
    from sb3_trpo_replay.returns import gae, vtrace

    rng = np.random.default_rng(11)
    shape = (2, 40, 3)
    deltas = rng.normal(size=shape).astype(np.float32)
    log_ratios = rng.normal(scale=0.6, size=shape).astype(np.float32)
    not_done = (rng.random(shape) > 0.15).astype(np.float32)
    gamma, lam, rho_bar, c_bar = 0.99, 0.95, 1.2, 0.8
    ratio = np.exp(log_ratios.astype(np.float64))
    rho, c = np.minimum(rho_bar, ratio), lam * np.minimum(c_bar, ratio)
    expected_gae, expected_corrections = np.zeros(shape), np.zeros(shape)
    for k in range(shape[0]):
        for e in range(shape[2]):
            for s in range(shape[1]):
                total, weight, correction, product = 0.0, 1.0, 0.0, 1.0
                for t in range(s, shape[1]):
                    total += weight * deltas[k, t, e]
                    correction += gamma ** (t - s) * product * rho[k, t, e] * deltas[k, t, e]
                    if not not_done[k, t, e]:
                        break
                    weight *= gamma * lam
                    product *= c[k, t, e]
                expected_gae[k, s, e], expected_corrections[k, s, e] = total, correction
    expected_vtrace = deltas.astype(np.float64).copy()
    expected_vtrace[:, :-1] += gamma * lam * not_done[:, :-1] * expected_corrections[:, 1:]
    corrections, advantages = gae(deltas, not_done, gamma, lam)
    np.testing.assert_allclose(advantages, expected_gae, rtol=1e-4, atol=1e-4)
    assert corrections is advantages  # TD(lambda) targets: values + advantages
    corrections, advantages = vtrace(deltas, log_ratios, not_done, gamma, lam, rho_bar, c_bar)
    np.testing.assert_allclose(corrections, expected_corrections, rtol=1e-4, atol=1e-4)
    np.testing.assert_allclose(advantages, expected_vtrace, rtol=1e-4, atol=1e-4)


def test_the_buffers_truncations_are_the_ones_it_uses():
    """V-trace's truncations are keyword arguments of the buffer (TRPOReplay's rollout_buffer_kwargs), 1 by default."""
    rng = np.random.default_rng(3)
    buffer = make_buffer(6, 2, vtrace_rho_bar=2.0, vtrace_c_bar=0.5)
    for _ in range(2):
        seg = random_segment(rng, 6, 2, p_done=0.2, p_trunc=0.5)
        seg["log_probs"] = stored_log_pi(seg, 0.0) + rng.normal(scale=0.5, size=seg["log_probs"].shape)
        fill(buffer, seg)
    results = []
    for bars in ({}, dict(rho_bar=2.0, c_bar=0.5), dict(rho_bar=1.0, c_bar=1.0)):
        buffer.compute_returns_and_advantage(value_fn, predict_log_prob=log_prob_fn(0.3), **bars)
        results.append((buffer.returns.copy(), buffer.advantages.copy()))
    np.testing.assert_array_equal(results[0][0], results[1][0])
    np.testing.assert_array_equal(results[0][1], results[1][1])
    assert not np.array_equal(results[0][0], results[2][0])  # (the truncations act on these segments)
    assert (make_buffer(6, 2).vtrace_rho_bar, make_buffer(6, 2).vtrace_c_bar) == (1.0, 1.0)
    with pytest.raises(ValueError, match="vtrace_c_bar must be > 0"):
        make_buffer(6, 2, vtrace_c_bar=0.0)


def test_a_file_with_the_old_constructor_truncations_loads_them_into_the_buffer(tmp_path):
    """Until 0.2.0 the truncations were TRPOReplay's arguments, saved as its attributes: they move to the buffer."""
    model = TRPOReplay("MlpPolicy", "Pendulum-v1", n_steps=32, seed=0)
    model.learn(64)
    path = tmp_path / "old.zip"
    model.save(path)
    model.save_replay_buffer(tmp_path / "buffer.pkl")
    for c_bar, expected in ((1.0, 1.0), (0.5, 0.5)):
        edit_model_data(path, lambda data, c_bar=c_bar: data.update(vtrace_rho_bar=1.0, vtrace_c_bar=c_bar))
        loaded = TRPOReplay.load(path, env=model.get_env())
        assert (loaded.rollout_buffer.vtrace_rho_bar, loaded.rollout_buffer.vtrace_c_bar) == (1.0, expected)
        assert "vtrace_c_bar" not in vars(loaded) and "vtrace_rho_bar" not in vars(loaded)
        loaded.load_replay_buffer(tmp_path / "buffer.pkl")  # (a buffer file keeps the model's truncations)
        assert loaded.rollout_buffer.vtrace_c_bar == expected and loaded.rollout_buffer.n_segments == 2
