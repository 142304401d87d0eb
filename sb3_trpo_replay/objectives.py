"""
The policy update's terms as small functions of tensors: the policy surrogates (the paper's score-function term,
GePPO's clipped one), the KL barrier of the trust region, and the replay diagnostics (per-age KL, ESS, ratios,
advantage offsets, clip fraction). :meth:`TRPOReplay._update_policy` puts them together as the paper's update
(eq. 22-23): ``loss = -mean(objective) + barrier_coef * max(0, KL(pi_old || pi) - kl_radius)``.
"""

from __future__ import annotations

from typing import Any

import torch as th
import torch.nn.functional as F
from stable_baselines3.common.distributions import Distribution

from sb3_trpo_replay.distributions import kl_divergence_per_state

__all__ = [
    "IMPORTANCE_WEIGHTINGS",
    "advantage_offsets",
    "barrier_excess",
    "clip_fraction",
    "geppo_clip_eps",
    "kl_from_here",
    "mean_kl",
    "normalized_advantages",
    "policy_objective",
    "replay_diagnostics",
]

#: ``"none"``: the paper's ``A * log pi`` (no ratio); ``"clip"``: GePPO's clipped surrogate
IMPORTANCE_WEIGHTINGS = ("none", "clip")


def normalized_advantages(advantages: th.Tensor) -> th.Tensor:
    """PPO's normalisation over every stored sample, ``(A - mean) / (std + 1e-8)`` (unchanged below 2 samples)."""
    if len(advantages) < 2:
        return advantages
    return (advantages - advantages.mean()) / (advantages.std() + 1e-8)


def geppo_clip_eps(clip_range: float, n_segments: int) -> float:
    """GePPO's half-width of the clipping interval for a mixture of ``n_segments`` policies of uniform weight."""
    return clip_range * 2.0 / (n_segments + 1)


def policy_objective(
    weighting: str,
    log_prob: th.Tensor,
    behaviour_log_prob: th.Tensor,
    advantages: th.Tensor,
    clip_centre: th.Tensor,
    clip_eps: float,
) -> th.Tensor:
    """
    The per-sample policy objective (to maximise). ``"none"``: ``A * log pi``, the score-function gradient at the
    newest parameters (Theorem 1, eq. 22). ``"clip"``: GePPO's ``min(r A, clip(r, c - eps, c + eps) A)`` with
    ``r = pi / mu`` (``mu`` the behaviour policy of the sample's segment) and ``c = pi_old / mu`` (``clip_centre``).
    """
    if weighting == "none":
        return advantages * log_prob
    ratio = th.exp(log_prob - behaviour_log_prob)
    clipped = th.clamp(ratio, clip_centre - clip_eps, clip_centre + clip_eps)
    return th.min(ratio * advantages, clipped * advantages)


def mean_kl(old: Distribution, new: Distribution) -> th.Tensor:
    """``mean KL(old || new)`` over the states: what the barrier bounds."""
    return kl_divergence_per_state(old, new).mean()


def kl_from_here(policy: Any, observations: Any) -> th.Tensor:
    """
    ``mean KL(pi_detached || pi)`` over ``observations`` for a TRPOReplay policy: zero here, with the Fisher of the
    mean KL as its Hessian (K-FAC's ``kl_closure`` for ``kl_clip_estimate="exact"``).
    """
    params = policy.distribution_params(policy.get_distribution(observations))
    here = policy.distribution_from_params(params.detach())
    return mean_kl(here, policy.distribution_from_params(params))


def barrier_excess(kl: th.Tensor, kl_radius: float) -> th.Tensor:
    """The linear barrier's argument ``max(0, KL - kl_radius)``: 0 inside the trust region."""
    return F.relu(kl - kl_radius)


def clip_fraction(log_prob: th.Tensor, behaviour_log_prob: th.Tensor, clip_centre: th.Tensor, clip_eps: float) -> float:
    """The share of samples whose ratio ``pi / mu`` is outside GePPO's interval ``[c - eps, c + eps]``."""
    ratio = th.exp(log_prob - behaviour_log_prob)
    return ((ratio - clip_centre).abs() > clip_eps).float().mean().item()


def replay_diagnostics(
    behaviour: Distribution,
    current: Distribution,
    log_prob: th.Tensor,
    behaviour_log_prob: th.Tensor,
    segment_ages: th.Tensor,
) -> dict[str, float]:
    """
    Per segment age k (0 = newest): ``KL(mu_k || pi)``, the effective sample size ``(sum w)^2 / (n sum w^2)`` of
    the ratios ``w = pi / mu_k`` and their mean (``log_prob``: the current policy's of the stored actions).
    """
    kl = kl_divergence_per_state(behaviour, current)
    ratios = th.exp(log_prob - behaviour_log_prob)
    stats: dict[str, float] = {}
    for age in range(int(segment_ages.max().item()) + 1):
        mask = segment_ages == age
        ratio = ratios[mask]
        stats[f"replay/kl_age{age}"] = kl[mask].mean().item()
        stats[f"replay/ess_age{age}"] = (ratio.sum() ** 2 / (len(ratio) * (ratio**2).sum())).item()
        stats[f"replay/ratio_mean_age{age}"] = ratio.mean().item()
    return stats


def advantage_offsets(normalized: th.Tensor, segment_ages: th.Tensor) -> dict[str, float]:
    """Per segment age, the mean of the advantages normalised over the whole buffer: the shared critic's error
    for that segment's policy (0 on average over the buffer)."""
    return {
        f"replay/advantage_mean_age{age}": normalized[segment_ages == age].mean().item()
        for age in range(int(segment_ages.max().item()) + 1)
    }
