"""The lean collection path (``TRPOReplayPolicy.rollout_step``) against the reference path, SB3's
``get_distribution -> get_actions -> log_prob``: the same actions, log-probabilities, behaviour parameters and
random-number use, bit for bit."""

import numpy as np
import pytest
import torch as th
from stable_baselines3.common.envs import IdentityEnv
from stable_baselines3.common.vec_env import DummyVecEnv

from sb3_trpo_replay import TRPOReplay
from sb3_trpo_replay.policies import TRPOReplayPolicy


def reference_step(policy: TRPOReplayPolicy, obs):
    distribution = policy.get_distribution(obs)
    actions = distribution.get_actions()
    return actions, distribution.log_prob(actions), policy.distribution_params(distribution)


@pytest.mark.parametrize(
    "policy_kwargs",
    [
        dict(),
        dict(std_parametrization="sigmoid", state_dependent_std=True),
        dict(std_parametrization="log_clamp", state_dependent_std=True),
        dict(std_parametrization="sigmoid", state_dependent_std=False),
        dict(normalize_observations=False),
        dict(net_arch=dict(pi=[32, 16, 8], vf=[8]), activation_fn=th.nn.ReLU),
        dict(activation_fn=th.nn.ELU, state_dependent_std=True),
    ],
    ids=[
        "default",
        "paper_std",
        "log_clamp_state_dependent",
        "sigmoid_state_independent",
        "no_normalizer",
        "relu_3_layers",
        "elu",
    ],
)
def test_lean_path_equals_reference_path(policy_kwargs):
    model = TRPOReplay("MlpPolicy", "Pendulum-v1", seed=0, n_steps=64, policy_kwargs=policy_kwargs)
    model.learn(64 * 2)  # trained parameters and observation statistics, not the initial ones
    policy = model.policy
    assert policy._make_rollout_plan() != ()  # this policy takes the lean path
    rng = np.random.default_rng(0)
    for batch in (1, 5):
        obs = th.as_tensor(rng.normal(scale=3.0, size=(batch, 3)), dtype=th.float32)
        policy.set_training_mode(False)
        th.manual_seed(7)
        with th.no_grad():
            expected = reference_step(policy, obs)
            after_reference = th.rand(1)
        th.manual_seed(7)
        with th.inference_mode():
            lean = policy.rollout_step(obs)
            after_lean = th.rand(1)
        for got, want in zip(lean, expected, strict=True):
            assert got.shape == want.shape
            assert th.equal(got, want)
        assert th.equal(after_lean, after_reference)  # the same draws from torch's generator


def test_other_policies_take_the_reference_path():
    model = TRPOReplay("MlpPolicy", DummyVecEnv([lambda: IdentityEnv(4)]), seed=0, n_steps=32)
    assert model.policy._make_rollout_plan() == ()
    obs = th.as_tensor([[1.0], [3.0]])
    th.manual_seed(1)
    with th.no_grad():
        expected = reference_step(model.policy, obs)
    th.manual_seed(1)
    with th.inference_mode():
        got = model.policy.rollout_step(obs)
    for a, b in zip(got, expected, strict=True):
        assert th.equal(a, b)


def test_the_lean_path_sees_parameter_and_statistics_updates_after_set_training_mode():
    model = TRPOReplay("MlpPolicy", "Pendulum-v1", seed=0, n_steps=64)
    policy = model.policy
    obs = th.ones(1, 3)
    with th.inference_mode():
        policy.rollout_step(obs)  # builds the lean path's plan
    with th.no_grad():
        policy.action_net.bias.add_(1.0)  # in place, as the optimisers do
        policy.std_net.raw_std.add_(0.3)  # the default state-independent std, held by the plan
    policy.obs_normalizer.update(np.random.default_rng(0).normal(size=(50, 3)))
    policy.set_training_mode(False)
    th.manual_seed(2)
    with th.no_grad():
        expected = reference_step(policy, obs)
    th.manual_seed(2)
    with th.inference_mode():
        got = policy.rollout_step(obs)
    for a, b in zip(got, expected, strict=True):
        assert th.equal(a, b)


def test_training_with_the_lean_path_equals_training_with_the_reference_path(monkeypatch):
    def train(**kwargs):
        model = TRPOReplay("MlpPolicy", "Pendulum-v1", seed=3, n_steps=100, n_vf_updates=5, n_policy_updates=3, **kwargs)
        model.learn(400)
        return model.policy.state_dict()

    lean = train()
    monkeypatch.setattr(TRPOReplayPolicy, "rollout_step", reference_step)
    reference = train()
    assert all(th.equal(lean[key], reference[key]) for key in reference)
