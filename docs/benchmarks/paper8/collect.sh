#!/usr/bin/env bash
# Copy the finished (task, seed) groups of the evaluation's suites from the worktree at eval-1 into this checkout's
# results folder (collect.py: whole groups only, each run with machine.json), and store their logs compressed
# (benchmark compress), ready to commit.
#   docs/benchmarks/paper8/collect.sh ../eval-1 [--mixed SUITE/ENV/SEED ...]
# Runs still going, or of a group not yet finished, stay in the worktree (they restart from scratch if cut).
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/../../.."
.venv/bin/python docs/benchmarks/paper8/collect.py "$@"
for suite in paper8 components barrier; do
    if [ -d "docs/benchmarks/results/$suite" ]; then  # (an `[ ... ] &&` last in the loop would make the exit status 1)
        .venv/bin/python -m sb3_trpo_replay benchmark compress --results "docs/benchmarks/results/$suite"
    fi
done
