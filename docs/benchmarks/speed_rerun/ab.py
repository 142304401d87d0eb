"""
Is main's TRPOReplay slower than at 36c5418 (the commit of docs/benchmarks/speed.md)? Training steps/s of the
`trpo_replay` speed case at two commits (two git worktrees), interleaved with sb3-contrib TRPO (`trpo`, main's
worktree) as the host's yardstick, each measurement in a fresh process pinned to one core, the order rotated
each repetition.

    git worktree add --detach /tmp/old 36c5418 && git worktree add --detach /tmp/new HEAD
    python docs/benchmarks/speed_rerun/ab.py /tmp/old /tmp/new HalfCheetah-v5 20000 5 > ab.txt
"""

from __future__ import annotations

import json
import statistics
import subprocess
import sys

CHILD = (
    "import json, sys; from dataclasses import asdict; "
    "from sb3_trpo_replay.benchmark.speed import DEFAULT_CASES, measure; "
    "print(json.dumps(measure(asdict(DEFAULT_CASES[sys.argv[1]]), sys.argv[2], int(sys.argv[3]), int(sys.argv[4]))))"
)


def rate(worktree: str, label: str, env_id: str, n_timesteps: int, seed: int) -> float:
    out = subprocess.run(
        [sys.executable, "-c", CHILD, label, env_id, str(n_timesteps), str(seed)],
        cwd=worktree,
        check=True,
        capture_output=True,
        text=True,
    ).stdout
    return float(json.loads(out.strip().splitlines()[-1])["steps_per_s"])


def main() -> None:
    old, new, env_id, n_timesteps, repeats = sys.argv[1], sys.argv[2], sys.argv[3], int(sys.argv[4]), int(sys.argv[5])
    runs = [("old trpo_replay", old, "trpo_replay"), ("new trpo_replay", new, "trpo_replay"), ("trpo", new, "trpo")]
    rows: dict[str, list[float]] = {name: [] for name, _, _ in runs}
    print(f"{env_id}, {n_timesteps} steps, {repeats} repetitions; old: {old}, new: {new}")
    for repeat in range(repeats):
        order = runs[repeat % 3 :] + runs[: repeat % 3]
        for name, worktree, label in order:
            rows[name].append(rate(worktree, label, env_id, n_timesteps, repeat))
        print(f"repetition {repeat}: " + ", ".join(f"{name} {rows[name][-1]:.0f}" for name, _, _ in runs), flush=True)
    summary("new / old", rows["new trpo_replay"], rows["old trpo_replay"])
    summary("new / trpo", rows["new trpo_replay"], rows["trpo"])
    summary("old / trpo", rows["old trpo_replay"], rows["trpo"])


def summary(name: str, rates: list[float], references: list[float]) -> None:
    ratios = [r / q for r, q in zip(rates, references, strict=True)]
    print(f"median {name}: {statistics.median(ratios):.2f} (per repetition {', '.join(f'{r:.2f}' for r in ratios)})")


if __name__ == "__main__":
    main()
