"""
Options of TRPOReplay retired in 0.2.0 because they lost or never acted (docs/research.md has their results; the
git tag ``levers-1`` has their code). A saved model, a replay buffer or a benchmark suite variant that uses one at
its neutral value (where it computed what today's code computes) goes on as before with the option dropped;
any other value fails with a message that names the tag.
"""

from __future__ import annotations

from typing import Any

__all__ = [
    "RETIRED_OPTIONS",
    "RETIRED_POLICY_OPTIONS",
    "RETIRED_TAG",
    "RETIRED_VALUES",
    "drop_retired",
    "drop_retired_policy_kwargs",
    "retired_message",
]

#: The git tag of the last commit that has the options and classes retired since (``git checkout levers-1``)
RETIRED_TAG = "levers-1"


def retired_message(what: str) -> str:
    """The error for a retired option or class: where its code and its results are."""
    return (
        f"{what} was retired in 0.2.0 (its measured results stay in the committed reports); "
        f"`git checkout {RETIRED_TAG}` has it"
    )


#: Retired constructor arguments (and the attribute ``lr_factor`` that one of them kept), with their neutral
#: values: ``rho_max`` only acted with the retired ``importance_weighting="truncated"``, so any value is neutral
_ANY = object()
RETIRED_OPTIONS: dict[str, Any] = {
    "lr_target_kl": None,
    "lr_factor": 1.0,
    "barrier_kl_states": "buffer",
    "rho_max": _ANY,
    "min_segment_ess": 0.0,
    "reset_momentum": False,
}
#: Retired values of options that stay
RETIRED_VALUES: dict[str, tuple[Any, ...]] = {
    "importance_weighting": ("ratio", "truncated"),
    "normalize_advantage": ("segment",),
}
#: Retired keyword arguments of the policy, with their neutral values
RETIRED_POLICY_OPTIONS: dict[str, Any] = {"critic_sees_behaviour": False}


def _is_neutral(value: Any, neutral: Any) -> bool:
    return neutral is _ANY or bool(value == neutral)


def drop_retired_policy_kwargs(policy_kwargs: Any, where: str) -> Any:
    """``policy_kwargs`` (a dict) without retired keys at neutral values; others raise (anything else: as it is)."""
    if not isinstance(policy_kwargs, dict):
        return policy_kwargs
    kept = dict(policy_kwargs)
    for key, neutral in RETIRED_POLICY_OPTIONS.items():
        if key in kept:
            if kept[key] != neutral:
                raise ValueError(f"{where}: " + retired_message(f"policy_kwargs {key}={kept[key]!r}"))
            del kept[key]
    return kept


def drop_retired(hyperparams: dict[str, Any], where: str) -> dict[str, Any]:
    """
    TRPOReplay's keyword arguments (or a saved model's attributes) without the retired options at their neutral
    values; a retired option at any other value, or a retired value, raises ``ValueError`` naming the tag.
    """
    kept = dict(hyperparams)
    for key, neutral in RETIRED_OPTIONS.items():
        if key in kept:
            if not _is_neutral(kept[key], neutral):
                raise ValueError(f"{where}: " + retired_message(f"{key}={kept[key]!r}"))
            del kept[key]
    for key, values in RETIRED_VALUES.items():
        if isinstance(kept.get(key), str) and kept[key] in values:
            raise ValueError(f"{where}: " + retired_message(f"{key}={kept[key]!r}"))
    if "policy_kwargs" in kept:
        kept["policy_kwargs"] = drop_retired_policy_kwargs(kept["policy_kwargs"], where)
    return kept
