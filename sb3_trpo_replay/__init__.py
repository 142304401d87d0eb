"""TRPO with replay buffers (Kangin & Pugeault) as a Stable-Baselines3 algorithm."""

from sb3_trpo_replay.buffers import DictMultiPolicyRolloutBuffer, MultiPolicyRolloutBuffer
from sb3_trpo_replay.kfac import KFACOptimizer
from sb3_trpo_replay.policies import MlpPolicy, MultiInputPolicy
from sb3_trpo_replay.trpo_replay import PAPER_KWARGS, TRPOReplay

__version__ = "0.1.0"

__all__ = [
    "PAPER_KWARGS",
    "DictMultiPolicyRolloutBuffer",
    "KFACOptimizer",
    "MlpPolicy",
    "MultiInputPolicy",
    "MultiPolicyRolloutBuffer",
    "TRPOReplay",
    "__version__",
]
