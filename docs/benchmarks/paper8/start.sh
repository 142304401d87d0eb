#!/usr/bin/env bash
# Start (or restart) the evaluation's sweeps in the worktree at eval-1 (after `make install` there), from main:
# collect.py --start clears an earlier session's stale run markers, copies this checkout's committed runs into the
# worktree where it lacks them (so that the sweep skips them) and stamps this machine's CPU in the worktree's
# machines.jsonl (collect.py reads each run's machine from it); then run_sweeps.sh starts in the background, its
# output appended to the log.
#   docs/benchmarks/paper8/start.sh ../eval-1 [LOG]        (LOG: WORKTREE/../sweep.log)
set -euo pipefail
worktree=$(cd "$1" && pwd -P)
log=$(realpath -m "${2:-$worktree/../sweep.log}")
cd "$(dirname "${BASH_SOURCE[0]}")/../../.."
if ! git -C "$worktree" tag --points-at HEAD | grep -qx eval-1; then
    echo "start.sh: $worktree is not at the tag eval-1 (git worktree add ../eval-1 eval-1)" >&2
    exit 1
fi
if pgrep -f "paper8/run_sweeps.sh|sb3_trpo_replay benchmark run" > /dev/null; then
    echo "start.sh: a sweep already runs on this machine (pgrep -af run_sweeps.sh)" >&2
    exit 1
fi
.venv/bin/python docs/benchmarks/paper8/collect.py --start "$worktree"
echo "== start.sh $(date -u +%FT%TZ)" >> "$log"
setsid nohup "$worktree/docs/benchmarks/paper8/run_sweeps.sh" >> "$log" 2>&1 < /dev/null &
echo "start.sh: sweeps started in $worktree (log: $log)"
