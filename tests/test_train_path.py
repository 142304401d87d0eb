"""The training phase's lean paths against slow references: the critic fit gathers only the observations and the
targets of each minibatch, with the same minibatches, losses and parameters, bit for bit, as a fit on every field
of ``rollout_buffer.get()``."""

import numpy as np
import pytest
import torch as th
from stable_baselines3.common.env_util import make_vec_env
from stable_baselines3.common.envs import SimpleMultiObsEnv
from torch.nn import functional as F

from sb3_trpo_replay import TRPOReplay
from sb3_trpo_replay.critic import fit_critic


def reference_fit_critic(model: TRPOReplay) -> list[float]:
    """Adam on minibatches of ``rollout_buffer.get(vf_batch_size)``, passes repeated as needed."""

    def minibatches():
        while True:
            yield from model.rollout_buffer.get(model.vf_batch_size)

    batches, losses = minibatches(), []
    for _ in range(model.n_vf_updates):
        batch = next(batches)
        value_loss = F.mse_loss(model.policy.predict_values(batch.observations).flatten(), batch.returns)
        model.policy.optimizer.zero_grad()
        value_loss.backward()
        model.policy.optimizer.step()
        losses.append(value_loss.item())
    return losses


def filled_model(env_id, policy):
    np.random.seed(5)  # SimpleMultiObsEnv draws its observations from numpy's global generator when it is made
    env = make_vec_env(SimpleMultiObsEnv if env_id == "multi" else env_id, n_envs=2, seed=5)
    # 7 updates over 3 segments of 2 x 40 steps in minibatches of 64: passes end mid-stream, the last one uneven
    model = TRPOReplay(policy, env, seed=5, n_steps=40, n_vf_updates=7, vf_batch_size=64, n_policy_updates=2)
    model.learn(240)
    model._compute_targets()
    return model


@pytest.mark.parametrize(("env_id", "policy"), [("Pendulum-v1", "MlpPolicy"), ("multi", "MultiInputPolicy")])
def test_critic_fit_equals_the_reference(env_id, policy):
    lean, reference = filled_model(env_id, policy), filled_model(env_id, policy)
    np.random.seed(11)
    lean_losses = fit_critic(lean.policy, lean.rollout_buffer, lean.vf_batch_size, lean.n_vf_updates)
    after_lean = np.random.random()
    np.random.seed(11)
    reference_losses = reference_fit_critic(reference)
    assert np.random.random() == after_lean  # the same draws of numpy's generator
    assert lean_losses == reference_losses
    lean_state, reference_state = lean.policy.state_dict(), reference.policy.state_dict()
    assert all(th.equal(lean_state[key], reference_state[key]) for key in reference_state)
    assert lean.rollout_buffer.n_samples == 240  # the fit saw every segment
