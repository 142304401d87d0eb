#!/usr/bin/env bash
# The pre-registered evaluation's sweeps (docs/benchmarks/paper8_plan.md), in the plan's order: paper8, then
# components, then barrier. Run it from a worktree at the tag eval-1 after `make install`:
#   nohup docs/benchmarks/paper8/run_sweeps.sh > sweep.log 2>&1 &
# The project's own sessions start it from main with docs/benchmarks/paper8/start.sh ../eval-1, which first
# stamps the machine (collect.py then knows each run's CPU).
# Resumable: finished runs are skipped, a run that was cut off starts again from scratch. JOBS=1 for one core.
# From main: docs/benchmarks/paper8/run_sweeps.sh ../eval-1 (main's copy: it stamps the machine first and runs
# components and barrier with --no-reuse, as the plan's amendment of 2026-12-25 has it; the tag's copy does neither).
set -euo pipefail
here=$(cd "$(dirname "${BASH_SOURCE[0]}")/../../.." && pwd -P)
cd "${1:-$here}"  # the worktree at eval-1 (default: this checkout)
if ! git tag --points-at HEAD | grep -qx eval-1; then
    echo "run_sweeps.sh: HEAD is not the tag eval-1 (git worktree add ../eval-1 eval-1)" >&2
    exit 1
fi
if [ "$(pwd -P)" != "$here" ]; then
    "$here/.venv/bin/python" "$here/docs/benchmarks/paper8/collect.py" --stamp "$(pwd -P)"  # this machine, for collect.py
fi
for suite in paper8 components barrier; do
    # every run is trained, never copied from a run of another machine or from before the tag (the plan's
    # amendment of 2026-12-25): --no-reuse; paper8 has nothing to copy
    reuse=()
    if [ "$suite" != paper8 ]; then reuse=(--no-reuse); fi
    .venv/bin/python -m sb3_trpo_replay benchmark run --suite "$suite" "${reuse[@]}" --jobs "${JOBS:-2}" \
        --results docs/benchmarks/results
done
