"""
TRPO with replay buffers (Kangin & Pugeault) as a Stable-Baselines3 algorithm.

The public names are loaded on first use (PEP 562), so that the command line's ``--help`` and the other
light modules of the package do not import torch.
"""

import importlib
from typing import TYPE_CHECKING, Any

__version__ = "0.2.0"

#: public name -> module that defines it
_EXPORTS = {
    "DictMultiPolicyRolloutBuffer": "sb3_trpo_replay.buffers",
    "MultiPolicyRolloutBuffer": "sb3_trpo_replay.buffers",
    "KFACOptimizer": "sb3_trpo_replay.kfac",
    "CnnPolicy": "sb3_trpo_replay.policies",
    "MlpPolicy": "sb3_trpo_replay.policies",
    "MultiInputPolicy": "sb3_trpo_replay.policies",
    "CORRECTIONS": "sb3_trpo_replay.trpo_replay",
    "PAPER_KWARGS": "sb3_trpo_replay.trpo_replay",
    "TRPOReplay": "sb3_trpo_replay.trpo_replay",
}

if TYPE_CHECKING:
    from sb3_trpo_replay.buffers import DictMultiPolicyRolloutBuffer, MultiPolicyRolloutBuffer
    from sb3_trpo_replay.kfac import KFACOptimizer
    from sb3_trpo_replay.policies import CnnPolicy, MlpPolicy, MultiInputPolicy
    from sb3_trpo_replay.trpo_replay import CORRECTIONS, PAPER_KWARGS, TRPOReplay


def __getattr__(name: str) -> Any:
    if name in _EXPORTS:
        value = getattr(importlib.import_module(_EXPORTS[name]), name)
        globals()[name] = value  # later look-ups skip this function
        return value
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted([*globals(), *_EXPORTS])


__all__ = [
    "CORRECTIONS",
    "PAPER_KWARGS",
    "CnnPolicy",
    "DictMultiPolicyRolloutBuffer",
    "KFACOptimizer",
    "MlpPolicy",
    "MultiInputPolicy",
    "MultiPolicyRolloutBuffer",
    "TRPOReplay",
    "__version__",
]
