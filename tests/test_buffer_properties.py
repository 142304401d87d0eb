"""Property tests of MultiPolicyRolloutBuffer against the hand-written reference (hypothesis)."""

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from test_buffers import fill, make_buffer, random_segment, reference_gae, value_fn, value_np

cases = st.fixed_dictionaries(
    dict(
        n_steps=st.integers(1, 12),
        n_envs=st.integers(1, 4),
        capacity=st.integers(1, 4),
        n_segments=st.integers(1, 7),
        p_done=st.floats(0.0, 1.0),
        p_trunc=st.floats(0.0, 1.0),
        seed=st.integers(0, 2**31 - 1),
    )
)


@settings(max_examples=60, deadline=None)
@given(cases)
def test_returns_advantages_eviction_and_coverage(case):
    rng = np.random.default_rng(case["seed"])
    n_steps, n_envs, capacity = case["n_steps"], case["n_envs"], case["capacity"]
    buffer = make_buffer(n_steps, n_envs, capacity)
    segments = []
    for i in range(case["n_segments"]):
        seg = random_segment(rng, n_steps, n_envs, case["p_done"], case["p_trunc"])
        seg["log_probs"][:] = i  # tag: which segment a sample came from
        segments.append(seg)
        fill(buffer, seg)
    buffer.compute_returns_and_advantage(value_fn)

    kept = segments[-capacity:]
    assert buffer.n_segments == len(kept)
    # eviction: the newest `capacity` segments, oldest first
    assert [int(buffer.log_probs[slot][0, 0]) for slot in buffer.segment_slots] == list(
        range(case["n_segments"] - len(kept), case["n_segments"])
    )
    for slot, seg in zip(buffer.segment_slots, kept, strict=True):
        advantages, returns = reference_gae(seg)
        np.testing.assert_allclose(buffer.advantages[slot], advantages, rtol=1e-4, atol=1e-4)
        np.testing.assert_allclose(buffer.returns[slot], returns, rtol=1e-4, atol=1e-4)
        np.testing.assert_allclose(buffer.values[slot], value_np(seg["obs"]), rtol=1e-5, atol=1e-6)

    # every stored sample exactly once per pass, whatever the minibatch size
    batch_size = int(rng.integers(1, buffer.n_samples + 2))
    seen_returns = np.concatenate([batch.returns.numpy() for batch in buffer.get(batch_size)])
    seen_tags = np.concatenate([batch.old_log_prob.numpy() for batch in buffer.get(batch_size)])
    assert len(seen_returns) == buffer.n_samples == len(kept) * n_steps * n_envs
    np.testing.assert_array_equal(np.sort(seen_returns), np.sort(buffer.all_samples().returns.numpy()))
    np.testing.assert_array_equal(np.bincount(seen_tags.astype(int))[-len(kept) :], [n_steps * n_envs] * len(kept))
