"""
Stage 3 of Algorithm 1, the critic's fit: Adam (the policy's own optimiser, ``policy.optimizer``) on the squared
error to the targets of every stored segment, in minibatches drawn across all of them.
"""

import math
from collections.abc import Iterator
from typing import Any

import torch as th
from torch.nn import functional as F

from sb3_trpo_replay.buffers import MultiPolicyRolloutBuffer
from sb3_trpo_replay.policies import TRPOReplayPolicy


def cycle_minibatches(buffer: MultiPolicyRolloutBuffer, batch_size: int) -> Iterator[th.Tensor]:
    """The buffer's minibatch indices (those of ``buffer.get(batch_size)``), passes repeated as needed."""
    while True:
        yield from buffer.minibatch_indices(batch_size)


def fit_critic(
    policy: TRPOReplayPolicy, observations: Any, returns: th.Tensor, minibatches: Iterator[th.Tensor], n_updates: int
) -> list[float]:
    """
    ``n_updates`` Adam steps of the critic on ``mse(V(s), target)``, one minibatch of ``minibatches`` each; only the
    observations and the targets are gathered. Stops with a clear error, before the step, on a non-finite loss.

    :param observations: the stored observations, normalised (their statistics do not change during the fit)
    :return: the loss of every step
    """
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
                f"Non-finite critic loss ({loss}): the critic or its targets are not finite. "
                "The critic was not updated; check reward scale (e.g. VecNormalize(norm_reward=True))."
            )
        policy.optimizer.zero_grad()
        value_loss.backward()
        policy.optimizer.step()
        value_losses.append(loss)
    return value_losses
