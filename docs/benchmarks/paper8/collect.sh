#!/usr/bin/env bash
# Copy the finished runs (summary.json, no RUNNING.json) of the evaluation's suites from the worktree at eval-1 into
# this checkout's results folder, and store their logs compressed (benchmark compress), ready to commit.
#   docs/benchmarks/paper8/collect.sh ../eval-1
# Runs already here are left as they are; runs still going stay in the worktree (they restart from scratch if cut).
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/../../.."
worktree=${1:?usage: collect.sh WORKTREE_AT_EVAL_1}
copied=0
for suite in paper8 components barrier; do
    source="$worktree/docs/benchmarks/results/$suite"
    [ -d "$source" ] || continue
    while IFS= read -r summary; do
        run=$(dirname "$summary")
        relative=${run#"$worktree/"}
        [ -e "$run/RUNNING.json" ] && continue
        [ -e "$relative/summary.json" ] && continue
        mkdir -p "$relative"
        cp -r "$run/." "$relative/"
        rm -f "$relative/model.zip"  # not committed (.gitignore)
        copied=$((copied + 1))
    done < <(find "$source" -name summary.json | sort)
    [ -d "docs/benchmarks/results/$suite" ] && .venv/bin/python -m sb3_trpo_replay benchmark compress --results "docs/benchmarks/results/$suite"
done
echo "collect.sh: $copied finished run(s) copied from $worktree"
