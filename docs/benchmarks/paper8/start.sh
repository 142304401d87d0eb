#!/usr/bin/env bash
# Start (or restart) the evaluation's sweeps in the worktree at eval-1, after stamping this machine in the
# worktree's machines.jsonl (collect.py --stamp: the CPU that collect.py later writes into each run's machine.json).
#   docs/benchmarks/paper8/start.sh ../eval-1 [sweep.log]
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/../../.."
worktree=$(cd "$1" && pwd)
log=${2:-$worktree/../sweep.log}
if pgrep -f "$worktree/docs/benchmarks/paper8/run_sweeps.sh" > /dev/null; then
    echo "start.sh: the sweeps already run in $worktree" >&2
    exit 1
fi
.venv/bin/python docs/benchmarks/paper8/collect.py --stamp "$worktree"
nohup "$worktree/docs/benchmarks/paper8/run_sweeps.sh" > "$log" 2>&1 &
echo "start.sh: sweeps started in $worktree (log: $log)"
