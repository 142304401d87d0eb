"""The policy: bounded std (the paper's state-dependent, the defaults' state-independent), normalisation, distributions."""

import re

import numpy as np
import pytest
import torch as th
from gymnasium import spaces
from stable_baselines3.common.distributions import (
    BernoulliDistribution,
    CategoricalDistribution,
    MultiCategoricalDistribution,
)

from sb3_trpo_replay.distributions import kl_divergence_per_state
from sb3_trpo_replay.policies import RunningObsNormalizer, TRPOReplayPolicy
from sb3_trpo_replay.trpo_replay import PAPER_KWARGS

OBS = spaces.Box(-np.inf, np.inf, (5,), np.float32)
BOX = spaces.Box(-1, 1, (3,), np.float32)
#: the paper's state-dependent, sigmoid-bounded std (the defaults: a clamped state-independent log-std)
PAPER_POLICY = PAPER_KWARGS["policy_kwargs"]


def make_policy(action_space: spaces.Space = BOX, **kwargs) -> TRPOReplayPolicy:
    th.manual_seed(0)
    return TRPOReplayPolicy(OBS, action_space, lambda _: 1e-3, **kwargs)


def test_std_is_bounded_starts_at_std_init_and_gets_gradient():
    policy = make_policy(**PAPER_POLICY)
    obs = th.randn(64, 5) * 3
    dist = policy.get_distribution(obs)
    std = dist.distribution.stddev
    # Initial std near std_init=1.0 in every state (small weights of the std head)
    assert th.allclose(std, th.ones_like(std), atol=0.1)
    std.sum().backward()
    assert policy.std_net.weight.grad.abs().sum() > 0
    assert policy.std_net.bias.grad.abs().min() > 0
    # Extreme raw outputs stay within [min_std, max_std]
    with th.no_grad():
        policy.std_net.bias.fill_(1e3)
        assert th.all(policy.get_distribution(obs).distribution.stddev <= 5.0)
        policy.std_net.bias.fill_(-1e3)
        assert th.all(policy.get_distribution(obs).distribution.stddev >= 0.2)


def test_std_depends_on_state_unless_disabled():
    policy = make_policy(**PAPER_POLICY)
    with th.no_grad():
        policy.std_net.weight.normal_()
    obs = th.randn(8, 5)
    std = policy.get_distribution(obs).distribution.stddev
    assert std.std(dim=0).max() > 1e-3

    for fixed in (make_policy(**{**PAPER_POLICY, "state_dependent_std": False}), make_policy()):
        std = fixed.get_distribution(obs).distribution.stddev
        assert th.allclose(std, std[0].expand_as(std))
        assert [name for name, _ in fixed.std_net.named_parameters()] == ["raw_std"]
    # the defaults: a state-independent std that starts at std_init=0.5
    assert th.allclose(std, th.full_like(std, 0.5))


def test_no_log_std_and_actor_critic_parameters_are_disjoint():
    policy = make_policy()
    assert not hasattr(policy, "log_std")
    actor = {id(p) for p in policy.actor_parameters()}
    critic = {id(p) for p in policy.critic_parameters()}
    assert actor.isdisjoint(critic)
    assert actor | critic == {id(p) for p in policy.parameters()}
    # policy.optimizer trains the critic only
    optimised = {id(p) for group in policy.optimizer.param_groups for p in group["params"]}
    assert optimised == critic


@pytest.mark.parametrize(
    "kwargs,message",
    [
        (dict(min_std=0.0), "min_std must be > 0, got 0.0"),
        (dict(min_std=-1.0), "min_std must be > 0, got -1.0"),
        (dict(min_std=5.0), "min_std must be < max_std, got min_std=5.0, max_std=5.0"),
        (dict(min_std=1.0, max_std=0.5), "min_std must be < max_std, got min_std=1.0, max_std=0.5"),
        (dict(std_init=10.0), "std_init must lie strictly between min_std and max_std, got 10.0"),
    ],
)
def test_bad_std_bounds(kwargs, message):
    with pytest.raises(ValueError, match=re.escape(message)):
        make_policy(**kwargs)


def test_obs_normalizer_matches_numpy_running_statistics():
    normalizer = RunningObsNormalizer(OBS)
    rng = np.random.default_rng(0)
    batches = [rng.normal(3.0, 2.0, size=(n, 5)) for n in (10, 1, 37)]
    for batch in batches:
        normalizer.update(batch)
    everything = np.concatenate(batches)
    np.testing.assert_allclose(normalizer.obs_mean.numpy(), everything.mean(axis=0), rtol=1e-10)
    np.testing.assert_allclose(normalizer.obs_var.numpy(), everything.var(axis=0), rtol=1e-10)
    out = normalizer(th.as_tensor(everything, dtype=th.float32)).numpy()
    np.testing.assert_allclose(out.mean(axis=0), 0.0, atol=1e-5)
    np.testing.assert_allclose(out.std(axis=0), 1.0, atol=1e-4)


def test_obs_statistics_are_in_the_state_dict_and_used():
    policy = make_policy()
    obs = th.randn(4, 5) * 10 + 100
    before = policy.get_distribution(obs).distribution.mean.clone()
    policy.obs_normalizer.update(obs.numpy())
    assert "obs_normalizer.obs_mean" in policy.state_dict()
    after = policy.get_distribution(obs).distribution.mean
    assert not th.allclose(before, after)
    off = make_policy(normalize_observations=False)
    off_before = off.get_distribution(obs).distribution.mean.clone()
    off.obs_normalizer.update(obs.numpy())
    th.testing.assert_close(off.get_distribution(obs).distribution.mean, off_before)


@pytest.mark.parametrize(
    "action_space",
    [BOX, spaces.Discrete(4), spaces.MultiDiscrete([2, 3]), spaces.MultiBinary(3)],
    ids=["box", "discrete", "multidiscrete", "multibinary"],
)
def test_distribution_params_round_trip(action_space):
    policy = make_policy(action_space)
    obs = th.randn(6, 5)
    dist = policy.get_distribution(obs)
    params = policy.distribution_params(dist)
    assert params.shape == (6, policy.n_distribution_params)
    copy = policy.distribution_from_params(params.detach())
    assert copy is not policy.action_dist
    th.testing.assert_close(kl_divergence_per_state(copy, dist), th.zeros(6), atol=1e-6, rtol=0)
    actions = dist.get_actions(deterministic=True)
    th.testing.assert_close(copy.log_prob(actions), dist.log_prob(actions))


def test_kl_is_summed_over_action_dimensions():
    policy = make_policy()
    obs = th.randn(4, 5)
    old = policy.distribution_from_params(policy.distribution_params(policy.get_distribution(obs)).detach())
    mean, std = old.distribution.mean, old.distribution.stddev
    new = policy.distribution_from_params(th.cat([mean + 0.5, std * 2], dim=1))
    # closed form for diagonal Gaussians: sum_i log(s2/s1) + (s1^2 + (m1-m2)^2) / (2 s2^2) - 1/2
    expected = (np.log(2.0) + (std**2 + 0.25) / (2 * (2 * std) ** 2) - 0.5).sum(dim=1)
    th.testing.assert_close(kl_divergence_per_state(old, new), expected)


# ---------------------------------------------------------------------------------------------
# A finite KL for discrete policies (float32 underflow of a probability is not an infinite KL)
# ---------------------------------------------------------------------------------------------


def _categorical(logits: list[list[float]], dtype: th.dtype = th.float32) -> CategoricalDistribution:
    return CategoricalDistribution(len(logits[0])).proba_distribution(th.tensor(logits, dtype=dtype))


def test_categorical_kl_is_finite_where_a_probability_underflows():
    old, new = [[0.0, -100.0, -1.0]], [[0.0, -110.0, -1.0]]
    # torch's own KL masks the term of the action whose new probability is 0 in float32 as inf
    assert th.isinf(th.distributions.kl_divergence(_categorical(old).distribution, _categorical(new).distribution)).all()
    kl = kl_divergence_per_state(_categorical(old), _categorical(new))
    reference = kl_divergence_per_state(_categorical(old, th.float64), _categorical(new, th.float64))
    assert th.isfinite(kl).all() and kl.item() >= 0.0
    assert kl.item() == pytest.approx(reference.item(), rel=0.1)  # about 2.7e-43, a float32 subnormal


def test_bernoulli_kl_is_finite_where_a_probability_underflows():
    def bernoulli(logits: list[float], dtype: th.dtype = th.float32) -> BernoulliDistribution:
        return BernoulliDistribution(len(logits)).proba_distribution(th.tensor([logits], dtype=dtype))

    old, new = [-80.0, 3.0], [-110.0, 3.0]  # sigmoid(-110) is 0 in float32, sigmoid(-80) is not
    assert th.isinf(th.distributions.kl_divergence(bernoulli(old).distribution, bernoulli(new).distribution)).any()
    kl = kl_divergence_per_state(bernoulli(old), bernoulli(new))
    reference = kl_divergence_per_state(bernoulli(old, th.float64), bernoulli(new, th.float64))
    assert th.isfinite(kl).all() and kl.item() == pytest.approx(reference.item(), rel=1e-3)  # about 5e-34


def test_discrete_kl_is_torchs_bit_for_bit_elsewhere():
    generator = th.Generator().manual_seed(0)
    logits = [th.randn(64, 7, generator=generator) * 3 for _ in range(2)]
    categorical = [CategoricalDistribution(7).proba_distribution(x) for x in logits]
    expected = th.distributions.kl_divergence(categorical[0].distribution, categorical[1].distribution)
    assert th.equal(kl_divergence_per_state(*categorical), expected)
    multi = [MultiCategoricalDistribution([3, 4]).proba_distribution(x) for x in logits]
    pairs = zip(multi[0].distribution, multi[1].distribution, strict=True)
    expected = th.stack([th.distributions.kl_divergence(p, q) for p, q in pairs], dim=1).sum(dim=1)
    assert th.equal(kl_divergence_per_state(*multi), expected)
    bernoulli = [BernoulliDistribution(7).proba_distribution(x) for x in logits]
    expected = th.distributions.kl_divergence(bernoulli[0].distribution, bernoulli[1].distribution).sum(dim=1)
    assert th.equal(kl_divergence_per_state(*bernoulli), expected)


@pytest.mark.parametrize(
    "action_space", [spaces.Discrete(4), spaces.MultiDiscrete([2, 3]), spaces.MultiBinary(3)], ids=["discrete", "multi", "bin"]
)
@pytest.mark.parametrize("scale", [300.0, 1e4], ids=["near", "far"])  # logits about the bound / far beyond it
def test_max_logit_bounds_each_logit_smoothly(action_space, scale):
    unbounded, bounded = make_policy(action_space), make_policy(action_space, max_logit=2.0)
    bounded.load_state_dict(unbounded.state_dict())
    with th.no_grad():
        unbounded.action_net.weight.mul_(scale)
        bounded.action_net.weight.mul_(scale)
    obs = th.randn(16, 5)
    raw = unbounded.action_net(
        unbounded.mlp_extractor.forward_actor(unbounded._features(obs, unbounded.pi_features_extractor))
    )
    expected = unbounded.distribution_params(unbounded.action_dist.proba_distribution(2.0 * th.tanh(raw / 2.0)))
    params = bounded.distribution_params(bounded.get_distribution(obs))
    th.testing.assert_close(params, expected)
    if scale < 1e3:  # (the smooth part: not a hard clamp)
        assert not th.allclose(
            params, unbounded.distribution_params(unbounded.action_dist.proba_distribution(raw.clamp(-2, 2)))
        )
    gaps, raw_gaps = (policy.logit_gaps(policy.get_distribution(obs)).max() for policy in (bounded, unbounded))
    assert gaps <= 4.0 and (raw_gaps > 4.0 or scale < 1e3)
    assert bounded._get_constructor_parameters()["max_logit"] == 2.0


def test_logit_gaps_reference():
    policy = make_policy(spaces.MultiDiscrete([2, 3]))
    dist = policy.get_distribution(th.randn(8, 5))
    logits = [d.logits for d in dist.distribution]
    expected = th.stack([(lg.max(dim=1).values - lg.min(dim=1).values) for lg in logits], dim=1).max(dim=1).values
    th.testing.assert_close(policy.logit_gaps(dist), expected)
    assert make_policy().logit_gaps(make_policy().get_distribution(th.randn(8, 5))) is None


@pytest.mark.parametrize(
    "action_space, kwargs",
    [(BOX, dict(max_logit=5.0))]
    + [(spaces.Discrete(2), dict(max_logit=bad)) for bad in (0.0, -1.0, float("inf"), float("nan"), True)],
)
def test_bad_max_logit(action_space, kwargs):
    with pytest.raises(ValueError, match="max_logit"):
        make_policy(action_space, **kwargs)
