#!/usr/bin/env bash
# Start (or restart) the evaluation's sweeps in the worktree at eval-1 (after `make install` there): copy this
# checkout's committed runs into the worktree where it lacks them (so that the sweep skips them), stamp this machine
# in the worktree's machines.jsonl (collect.py --stamp: the CPU that collect.py later writes into each run's
# machine.json), then start run_sweeps.sh in the background.
#   docs/benchmarks/paper8/start.sh ../eval-1 [sweep.log]
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/../../.."
worktree=$(cd "$1" && pwd)
log=${2:-$worktree/../sweep.log}
if pgrep -f "$worktree/docs/benchmarks/paper8/run_sweeps.sh" > /dev/null; then
    echo "start.sh: the sweeps already run in $worktree" >&2
    exit 1
fi
mkdir -p "$worktree/docs/benchmarks/results"
for suite in paper8 components barrier; do
    [ -d "docs/benchmarks/results/$suite" ] && cp -rn "docs/benchmarks/results/$suite" "$worktree/docs/benchmarks/results/"
done
.venv/bin/python docs/benchmarks/paper8/collect.py --stamp "$worktree"
nohup "$worktree/docs/benchmarks/paper8/run_sweeps.sh" > "$log" 2>&1 &
echo "start.sh: sweeps started in $worktree (log: $log)"
