"""
What K-FAC's kl_clip_estimate="exact" costs per iteration, side by side with the default ("kfac"): the seconds of
TRPOReplay.train() (critic fit, targets and the policy update) on the same buffer, the two settings interleaved,
with one torch thread. Writes nothing; print the medians and the ratio.

    python docs/benchmarks/kl_clip_exact/cost.py > docs/benchmarks/kl_clip_exact/cost.txt
    python docs/benchmarks/kl_clip_exact/cost.py --task MinAtar/Breakout-v1 > docs/benchmarks/kl_clip_exact/cost_minatar.txt

Hopper-v5 uses the constructor's defaults (kl_clip 0.03, MlpPolicy). A MinAtar game uses its entry of
hyperparams/trpo_replay.yml (CnnPolicy with MinAtarCNN, 4 envs x 250 steps) with conv K-FAC on
(precondition_conv=True), as the pixels_screen suite's conv and conv_klexact variants do.
"""

from __future__ import annotations

import argparse
import statistics
import subprocess
import time
from pathlib import Path

import torch as th
from stable_baselines3.common.env_util import make_vec_env

from sb3_trpo_replay import TRPOReplay
from sb3_trpo_replay.hyperparams import default_hyperparams_file, eval_expression, get_env_hyperparams, load_hyperparams_file
from sb3_trpo_replay.minatar import MinAtarImage, register_minatar_envs

REPEATS, ITERATIONS = 5, 3
SETTINGS = {"mujoco": "the defaults' hyper-parameters", "minatar": "its hyperparams/trpo_replay.yml entry with conv K-FAC on"}


def make_model(task: str, estimate: str, seed: int) -> TRPOReplay:
    """The model of ``task`` with the clip's estimate ``estimate``, its buffer full (three segments), K-FAC warm."""
    if not task.startswith("MinAtar/"):
        model = TRPOReplay("MlpPolicy", task, seed=seed, kfac_kwargs={"kl_clip": 0.03, "kl_clip_estimate": estimate})
        model.learn(3000)
        return model
    register_minatar_envs()
    path = default_hyperparams_file()
    entry = get_env_hyperparams(load_hyperparams_file(path), task, path)
    for key in ("n_timesteps", "env_wrapper"):
        entry.pop(key)
    n_envs = entry.pop("n_envs")
    entry["policy_kwargs"] = eval_expression("policy_kwargs", entry["policy_kwargs"])
    entry["kfac_kwargs"] = {**entry["kfac_kwargs"], "precondition_conv": True, "kl_clip_estimate": estimate}
    env = make_vec_env(task, n_envs=n_envs, seed=seed, wrapper_class=MinAtarImage)
    model = TRPOReplay(env=env, seed=seed, **entry)
    model.learn(3 * model.n_steps * n_envs)
    return model


def seconds_per_train(task: str, estimate: str, seed: int) -> float:
    model = make_model(task, estimate, seed)
    start = time.perf_counter()
    for _ in range(ITERATIONS):
        model.train()
    return (time.perf_counter() - start) / ITERATIONS


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--task", default="Hopper-v5", help="Hopper-v5 (default) or a MinAtar game, e.g. MinAtar/Breakout-v1")
    task = parser.parse_args().task
    th.set_num_threads(1)
    rows = {"kfac": [], "exact": []}
    for repeat in range(REPEATS):
        order = ("kfac", "exact") if repeat % 2 == 0 else ("exact", "kfac")
        for estimate in order:
            rows[estimate].append(seconds_per_train(task, estimate, seed=100 + repeat))
    commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True, cwd=Path(__file__).parent)
    print(
        f"{task}, {SETTINGS['minatar' if task.startswith('MinAtar/') else 'mujoco']}, "
        f"{ITERATIONS} train() calls per repetition, {REPEATS} repetitions, "
        f"interleaved, 1 torch thread, commit {commit.stdout.strip()}"
    )
    for estimate, values in rows.items():
        print(
            f"{estimate:6s} median {statistics.median(values):.3f} s per iteration  ({', '.join(f'{v:.3f}' for v in values)})"
        )
    ratios = [e / k for e, k in zip(rows["exact"], rows["kfac"], strict=True)]
    print(f"exact / kfac, per repetition: {', '.join(f'{r:.2f}' for r in ratios)}; median {statistics.median(ratios):.2f}")


if __name__ == "__main__":
    main()
