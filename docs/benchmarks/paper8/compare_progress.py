"""
Whether two runs computed the same training: their ``train/*`` logs (progress.csv, or progress.csv.gz) compared
bit for bit at the steps both logged. Used to check that a new machine computes what the machine of a committed
run computed (machines.txt): rerun the committed run's first steps there, from the worktree at eval-1, e.g.

    .venv/bin/python -m sb3_trpo_replay benchmark run --algo ppo --env Hopper-v5 --seeds 10 -n 20000 \\
        --eval-freq 100000 --n-eval-episodes 1 --n-final-eval-episodes 1 --name mc --results /tmp/mc --no-reuse
    python docs/benchmarks/paper8/compare_progress.py /tmp/mc/mc/ppo/Hopper-v5/seed_10 \\
        docs/benchmarks/results/paper8/ppo/Hopper-v5/seed_10

(the periodic evaluations use their own env, so a run shorter than the first evaluation trains as the full one).
"""

import argparse
from pathlib import Path

import numpy as np
import pandas as pd

STEPS = "time/total_timesteps"


def read_progress(run_dir: Path) -> pd.DataFrame:
    for name in ("progress.csv", "progress.csv.gz"):
        if (run_dir / name).is_file():
            return pd.read_csv(run_dir / name)
    raise FileNotFoundError(f"no progress.csv(.gz) in {run_dir}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("new", type=Path, help="the rerun's folder")
    parser.add_argument("committed", type=Path, help="the committed run's folder")
    args = parser.parse_args()
    new, committed = read_progress(args.new), read_progress(args.committed)
    columns = [c for c in new.columns if c.startswith("train/") and c in committed.columns]
    both = new[[STEPS, *columns]].merge(committed[[STEPS, *columns]], on=STEPS, suffixes=("_new", "_committed"))
    differing = [
        column
        for column in columns
        if not np.array_equal(both[f"{column}_new"].to_numpy(), both[f"{column}_committed"].to_numpy(), equal_nan=True)
    ]
    verdict = "identical" if not differing else f"different in {differing}"
    print(f"{args.committed}: {len(both)} logged iterations, {len(columns)} train/ columns: {verdict}")


if __name__ == "__main__":
    main()
