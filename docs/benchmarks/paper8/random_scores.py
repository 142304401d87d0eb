"""
The random-policy score of each paper8 task, the zero of the plan's normalisation (docs/benchmarks/paper8_plan.md):
the mean return of 100 episodes of uniformly random actions, env seeds 20000-20099, action-space seed 20000.

    python docs/benchmarks/paper8/random_scores.py      # writes docs/benchmarks/paper8/random_scores.json
"""

from __future__ import annotations

import json
from pathlib import Path

import gymnasium as gym
import numpy as np

TASKS = [
    "Hopper-v5",
    "Walker2d-v5",
    "HalfCheetah-v5",
    "Ant-v5",
    "Humanoid-v5",
    "HumanoidStandup-v5",
    "Reacher-v5",
    "Pusher-v5",
]
N_EPISODES = 100
FIRST_SEED = 20000


def random_returns(env_id: str) -> list[float]:
    env = gym.make(env_id)
    env.action_space.seed(FIRST_SEED)
    returns = []
    for episode in range(N_EPISODES):
        env.reset(seed=FIRST_SEED + episode)
        total, done = 0.0, False
        while not done:
            _, reward, terminated, truncated, _ = env.step(env.action_space.sample())
            total += float(reward)
            done = terminated or truncated
        returns.append(total)
    env.close()
    return returns


def main() -> None:
    scores = {}
    for env_id in TASKS:
        returns = random_returns(env_id)
        scores[env_id] = {"mean": float(np.mean(returns)), "std": float(np.std(returns)), "n_episodes": len(returns)}
        print(env_id, scores[env_id])
    out = Path(__file__).with_name("random_scores.json")
    out.write_text(json.dumps({"env_seeds": [FIRST_SEED, FIRST_SEED + N_EPISODES - 1], "scores": scores}, indent=2) + "\n")


if __name__ == "__main__":
    main()
