#!/usr/bin/env bash
# Start (or restart) the evaluation's sweeps in the worktree at eval-1 (after `make install` there), from main:
# collect.py --start clears an earlier session's stale run markers, copies this checkout's committed runs into the
# worktree where it lacks them (so that the sweep skips them) and stamps this machine's CPU in the worktree's
# machines.jsonl (collect.py reads each run's machine from it); then run_sweeps.sh starts in the background, its
# output appended to the log. With MINUTES set (what is left of the session for runs), fit.py --run starts instead:
# only the (task, seed) groups that can finish in that time (planned again after each command), the same runs in
# another order.
#   [MINUTES=160] docs/benchmarks/paper8/start.sh ../eval-1 [LOG]        (LOG: WORKTREE/../sweep.log)
set -euo pipefail
worktree=$(cd "$1" && pwd -P)
log=$(realpath -m "${2:-$worktree/../sweep.log}")
cd "$(dirname "${BASH_SOURCE[0]}")/../../.."
if ! git -C "$worktree" tag --points-at HEAD | grep -qx eval-1; then
    echo "start.sh: $worktree is not at the tag eval-1 (git worktree add ../eval-1 eval-1)" >&2
    exit 1
fi
if pgrep -f "paper8/run_sweeps.sh|paper8/fit.py|sb3_trpo_replay benchmark run" > /dev/null; then
    echo "start.sh: a sweep already runs on this machine (pgrep -af run_sweeps.sh)" >&2
    exit 1
fi
# (in the foreground, so that a refusal shows here; fit.py --run does the same work again, for when it is started alone)
.venv/bin/python docs/benchmarks/paper8/collect.py --start "$worktree"
echo "== start.sh $(date -u +%FT%TZ)${MINUTES:+ MINUTES=$MINUTES}" >> "$log"
if [ -n "${MINUTES:-}" ]; then
    setsid nohup .venv/bin/python docs/benchmarks/paper8/fit.py "$worktree" --minutes "$MINUTES" --run >> "$log" 2>&1 < /dev/null &
else
    setsid nohup docs/benchmarks/paper8/run_sweeps.sh "$worktree" >> "$log" 2>&1 < /dev/null &
fi
echo "start.sh: sweeps started in $worktree (log: $log)"
