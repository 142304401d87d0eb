"""
What K-FAC's kl_clip_estimate="exact" costs per iteration, side by side with the default ("kfac"): the seconds of
TRPOReplay.train() (critic fit, targets and the policy update) on the same buffer, the two settings interleaved,
with one torch thread. Writes nothing; print the medians and the ratio.

    python docs/benchmarks/kl_clip_exact/cost.py > docs/benchmarks/kl_clip_exact/cost.txt
"""

from __future__ import annotations

import statistics
import subprocess
import time
from pathlib import Path

import torch as th

from sb3_trpo_replay import TRPOReplay

ENV, REPEATS, ITERATIONS = "Hopper-v5", 5, 3


def seconds_per_train(estimate: str, seed: int) -> float:
    model = TRPOReplay("MlpPolicy", ENV, seed=seed, kfac_kwargs={"kl_clip": 0.03, "kl_clip_estimate": estimate})
    model.learn(3000)  # three segments in the buffer, the K-FAC factors warm
    start = time.perf_counter()
    for _ in range(ITERATIONS):
        model.train()
    return (time.perf_counter() - start) / ITERATIONS


def main() -> None:
    th.set_num_threads(1)
    rows = {"kfac": [], "exact": []}
    for repeat in range(REPEATS):
        order = ("kfac", "exact") if repeat % 2 == 0 else ("exact", "kfac")
        for estimate in order:
            rows[estimate].append(seconds_per_train(estimate, seed=100 + repeat))
    commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True, cwd=Path(__file__).parent)
    print(
        f"{ENV}, the defaults' hyper-parameters, {ITERATIONS} train() calls per repetition, {REPEATS} repetitions, "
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
