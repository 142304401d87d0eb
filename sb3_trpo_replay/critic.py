"""
Stage 3 of Algorithm 1, the critic's fit: Adam (the policy's own optimiser, ``policy.optimizer``) on the squared
error to the targets of every stored segment, in minibatches drawn across all of them.
"""

import math
from collections.abc import Iterator

import torch as th
from torch.nn import functional as F

from sb3_trpo_replay.buffers import MultiPolicyRolloutBuffer
from sb3_trpo_replay.policies import TRPOReplayPolicy


def cycle_minibatches(buffer: MultiPolicyRolloutBuffer, batch_size: int) -> Iterator[th.Tensor]:
    """The buffer's minibatch indices (those of ``buffer.get(batch_size)``), passes repeated as needed."""
    while True:
        yield from buffer.minibatch_indices(batch_size)


def fit_critic(policy: TRPOReplayPolicy, buffer: MultiPolicyRolloutBuffer, batch_size: int, n_updates: int) -> list[float]:
    """
    ``n_updates`` Adam steps of the critic on ``mse(V(s), target)`` over the targets of every stored segment, one
    minibatch of :func:`cycle_minibatches` each; only the observations and the targets are gathered. Stops with a
    clear error, before the step, on a non-finite loss.

    :return: the loss of every step
    """
    data = buffer.all_samples()
    # normalised once: the statistics do not change during the fit (images are not normalised, and are scaled per
    # minibatch, so the buffer keeps them as uint8)
    with th.no_grad():
        observations = policy.normalize_obs(data.observations)
    returns, minibatches = data.returns, cycle_minibatches(buffer, batch_size)
    value_losses = []
    for _ in range(n_updates):
        index = next(minibatches)
        batch_observations = (
            {key: obs[index] for key, obs in observations.items()} if isinstance(observations, dict) else observations[index]
        )
        values = policy.predict_values_normalized(batch_observations).flatten()
        value_loss = F.mse_loss(values, returns[index])
        loss = value_loss.item()
        if not math.isfinite(loss):
            raise RuntimeError(
                f"Non-finite critic loss ({loss}): the critic or its targets are not finite. This step was not "
                "applied; check the rewards (scale_rewards=True, the default, divides them by the return's std)."
            )
        policy.optimizer.zero_grad()
        value_loss.backward()
        policy.optimizer.step()
        value_losses.append(loss)
    return value_losses


def fit_keeps_the_actor(policy: TRPOReplayPolicy) -> bool:
    """Whether the critic's optimiser holds no parameter of the actor (then its fit leaves the policy as it was)."""
    critic = {id(param) for group in policy.optimizer.param_groups for param in group["params"]}
    return not any(id(param) in critic for param in policy.actor_parameters())
