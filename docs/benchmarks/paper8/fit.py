"""
Which of the evaluation's remaining (task, seed) groups fit in what is left of a session, and the commands that
run them. A run cut off by the end of a session starts again from scratch, and collect.sh commits whole groups
only, so a session that starts a group it cannot finish loses that work; run_sweeps.sh's fixed order (HumanoidStandup
after Humanoid, whose PPO run alone takes about 100 minutes at --jobs 2) often does.

What is left comes from the worktree's own dry run, suite by suite in the plan's order (paper8, components,
barrier): its runs, its statuses and its reuse. A run's minutes are estimated from the committed runs of the same
suite, label and task (the median of ``timing.wall_time_s``, all of them run at --jobs 2, scaled by the budget):
those run on this machine's CPU (their ``machine.json``) where there are any, else the others' times this CPU's
speed (the median ratio of its medians to the others' where both exist; 1 without any); a label never run on the
task takes 1.5 times the slowest label of its algorithm committed on it (any of the suites; ``VARIANT_FACTOR``),
else the slowest label committed on it, a task with none ``--unknown`` minutes per 1M steps; a run the sweep reuses
takes none. The groups are taken first-fit in the dry run's order, a later suite's only once every group of the
earlier suites is finished or taken, while the packed length times ``--margin`` stays within ``--minutes``; the
``barrier`` screen's groups (tuning seeds, 300k steps) also fill the time that no group of the earlier suites fits,
after them (the plan's amendment of 2026-12-25). Packed as the sweep packs them: one command per (suite, seed),
``benchmark run --suite S --env ... --seeds SEED --jobs J``, its runs started in the dry run's order on the first
free of J slots, the commands one after the other. They are the runs run_sweeps.sh would make (the same suite file,
results folder and jobs), in another order.

    .venv/bin/python docs/benchmarks/paper8/fit.py ../eval-1 --minutes 160          (prints the plan)
    .venv/bin/python docs/benchmarks/paper8/fit.py ../eval-1 --minutes 160 --run    (runs it, in the worktree)

With --run it first does collect.py --start's work (stale markers cleared, another machine's runs of a group still
to run moved aside, the committed runs copied into the worktree, this machine stamped), then runs the plan's first
command (stamping the machine again), then plans again for the time left, until no group fits: a command that ends
sooner than estimated leaves time for more. It stops when a run it started fails.

start.sh calls it with --run when MINUTES is set (``MINUTES=160 docs/benchmarks/paper8/start.sh ../eval-1``).
"""

from __future__ import annotations

import argparse
import heapq
import json
import os
import re
import statistics
import subprocess
import sys
import time
from collections import defaultdict
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from collect import committed_machine, cpu, same_cpu, stamp, start  # (the sibling script)

SUITES = ("paper8", "components", "barrier")
#: A variant never run on a task takes its algorithm's slowest label there times this (more segments cost more)
VARIANT_FACTOR = 1.5
#: Suites whose groups may fill the time left when an earlier suite's groups do not fit: the barrier screen, which
#: no evaluation claim reads (paper8_plan.md's amendment of 2026-12-25)
FILLERS = ("barrier",)
#: Suites run with ``--no-reuse``: every run is trained from the tag, on its group's machine, never copied
#: (components' defaults from paper8's runs of another machine, barrier's from the tuning runs made before the tag):
#: paper8_plan.md's amendment of 2026-12-25. paper8 has nothing to copy.
NO_REUSE = ("components", "barrier")
RESULTS = Path("docs/benchmarks/results")
ROOT = Path(__file__).resolve().parents[3]
LINE = re.compile(
    r"^(?P<status>\S+)\s+(?P<suite>[^/\s]+)/(?P<label>[^/]+)/(?P<env>[^/]+)/seed_(?P<seed>\d+) \((?P<steps>\d+) steps\)"
)


@dataclass(frozen=True)
class Run:
    suite: str
    label: str
    env_id: str
    seed: int
    steps: int
    status: str  # the dry run's: new, done, running, ...
    reusable: bool = False

    @property
    def group(self) -> tuple[str, str, int]:
        return self.suite, self.env_id, self.seed


def parse_dry_run(text: str) -> list[Run]:
    """The runs of a ``benchmark run --dry-run`` listing, in its order."""
    runs = []
    for line in text.splitlines():
        match = LINE.match(line)
        if match:
            runs.append(
                Run(
                    match["suite"],
                    match["label"],
                    match["env"],
                    int(match["seed"]),
                    int(match["steps"]),
                    match["status"],
                    "(reusable" in line,
                )
            )
    return runs


Minutes = dict[tuple[str, str, str], float]


def committed_minutes(
    results: Path, suites: Iterable[str] = SUITES, where: Callable[[dict[str, str] | None], bool] | None = None
) -> Minutes:
    """
    Minutes per 1M steps of the committed runs the sweeps trained (not reused), by (suite, label, task): medians;
    ``where``: of the runs whose ``machine.json`` (``None`` without one) it accepts.
    """
    times: dict[tuple[str, str, str], list[float]] = defaultdict(list)
    for suite in suites:
        for path in sorted((results / suite).glob("*/*/seed_*/summary.json")):
            summary = json.loads(path.read_text())
            if summary.get("reused_from") or not summary.get("num_timesteps"):
                continue
            if where is not None and not where(committed_machine(path.parent)):
                continue
            minutes = summary["timing"]["wall_time_s"] / 60.0 * 1e6 / summary["num_timesteps"]
            times[(suite, summary["label"], summary["env_id"])].append(minutes)
    return {key: statistics.median(values) for key, values in times.items()}


def known_minutes(results: Path, machine: dict[str, str]) -> tuple[Minutes, float]:
    """The medians to estimate with on ``machine`` (see the module's docstring), and its speed factor."""
    here = committed_minutes(results, where=lambda other: same_cpu(other, machine))
    elsewhere = committed_minutes(results, where=lambda other: not same_cpu(other, machine))
    ratios = [minutes / elsewhere[key] for key, minutes in here.items() if key in elsewhere]
    speed = statistics.median(ratios) if ratios else 1.0
    return {**{key: minutes * speed for key, minutes in elsewhere.items()}, **here}, speed


def estimate(run: Run, known: dict[tuple[str, str, str], float], unknown: float) -> float:
    """The run's minutes at the sweep's jobs (see the module's docstring)."""
    if run.reusable:
        return 0.0
    per_million = known.get((run.suite, run.label, run.env_id))
    if per_million is None:
        on_task = {label: minutes for (_, label, env_id), minutes in known.items() if env_id == run.env_id}
        algorithm = [minutes for label, minutes in on_task.items() if label.split("-")[0] == run.label.split("-")[0]]
        per_million = VARIANT_FACTOR * max(algorithm) if algorithm else max(on_task.values(), default=unknown)
    return per_million * run.steps / 1e6


def makespan(minutes: list[float], jobs: int) -> float:
    """How long runs started in this order on the first free of ``jobs`` slots take."""
    slots = [0.0] * jobs
    for length in minutes:
        heapq.heappush(slots, heapq.heappop(slots) + length)
    return max(slots, default=0.0)


def commands(chosen: list[Run]) -> list[tuple[str, int, list[str], list[Run]]]:
    """One command per (suite, seed), in the order their first runs come: (suite, seed, tasks, runs)."""
    by_key: dict[tuple[str, int], list[Run]] = {}
    for run in chosen:
        by_key.setdefault((run.suite, run.seed), []).append(run)
    return [(suite, seed, list(dict.fromkeys(r.env_id for r in runs)), runs) for (suite, seed), runs in by_key.items()]


def plan_length(chosen: list[Run], lengths: dict[Run, float], jobs: int) -> float:
    return sum(makespan([lengths[run] for run in runs], jobs) for _, _, _, runs in commands(chosen))


def choose(runs: list[Run], lengths: dict[Run, float], minutes: float, jobs: int, margin: float) -> list[Run]:
    """The groups with runs left that fit (see the module's docstring), their runs in the dry run's order."""
    groups: dict[tuple[str, str, int], list[Run]] = {}
    for run in runs:
        groups.setdefault(run.group, []).append(run)
    chosen: list[Run] = []
    waiting = False  # an earlier suite has groups left that are not chosen
    for suite in dict.fromkeys(run.suite for run in runs):
        if waiting and suite not in FILLERS:
            continue  # a suite waits until the earlier ones are all finished or chosen
        left = [group for key, group in groups.items() if key[0] == suite and any(r.status != "done" for r in group)]
        for group in left:
            todo = [run for run in group if run.status != "done"]
            candidate = sorted(chosen + todo, key=runs.index)
            if plan_length(candidate, lengths, jobs) * margin <= minutes:
                chosen = candidate
        waiting = waiting or any(not all(r.status == "done" or r in chosen for r in group) for group in left)
    return chosen


def command_line(suite: str, seed: int, env_ids: list[str], jobs: int) -> list[str]:
    return [
        ".venv/bin/python", "-m", "sb3_trpo_replay", "benchmark", "run", "--suite", suite, "--env", *env_ids,
        "--seeds", str(seed), "--jobs", str(jobs), "--results", str(RESULTS), *(["--no-reuse"] if suite in NO_REUSE else []),
    ]  # fmt: skip


def dry_run(worktree: Path) -> list[Run]:
    """The worktree's runs of the plan's suites, suite by suite, as its own ``benchmark run --dry-run`` lists them."""
    runs: list[Run] = []
    for suite in SUITES:
        listing = subprocess.run(
            [".venv/bin/python", "-m", "sb3_trpo_replay", "benchmark", "run", "--suite", suite, "--results", str(RESULTS),
             "--dry-run", *(["--no-reuse"] if suite in NO_REUSE else [])],
            cwd=worktree, capture_output=True, text=True, check=True,
        )  # fmt: skip
        runs += parse_dry_run(listing.stdout + listing.stderr)
    return runs


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("worktree", type=Path, help="the worktree at eval-1")
    parser.add_argument("--minutes", type=float, required=True, help="what is left of the session for runs")
    parser.add_argument("--jobs", type=int, default=2)
    parser.add_argument("--margin", type=float, default=1.15, help="the estimates' safety factor (1.15)")
    parser.add_argument("--unknown", type=float, default=60.0, help="minutes per 1M steps of a task never run (60)")
    parser.add_argument("--run", action="store_true", help="run the plan's first command, then plan again, until none fits")
    args = parser.parse_args()
    worktree = args.worktree.resolve()
    deadline = time.monotonic() + 60.0 * args.minutes
    machine, ran = cpu(), set()
    if args.run:  # as start.sh does: stale markers cleared, another machine's runs moved aside, committed runs copied
        os.chdir(ROOT)
        start(worktree)
    while True:  # with --run: the plan's first command, then a new plan for the time left (runs end sooner or later)
        left = (deadline - time.monotonic()) / 60.0
        runs = dry_run(worktree)
        if args.run and any(run.status == "running" for run in runs):
            raise SystemExit("fit.py: a run of the worktree is running (a sweep is going on there)")
        if failed := [run for run in runs if run.status == "failed" and (run.suite, run.seed) in ran]:
            run = failed[0]
            raise SystemExit(f"fit.py: {run.suite}/{run.label}/{run.env_id} seed {run.seed} failed in this session: stopped")
        known, speed = known_minutes(ROOT / RESULTS, machine)
        lengths = {run: estimate(run, known, args.unknown) for run in runs}
        chosen = choose(runs, lengths, left, args.jobs, args.margin)  # (a running run counts as not done)
        plan = commands(chosen)
        total = plan_length(chosen, lengths, args.jobs)
        print(
            f"fit.py: {len(chosen)} run(s) in {len(plan)} command(s), about {total:.0f} of {left:.0f} minutes "
            f"(this CPU's speed factor {speed:.2f}; margin {args.margin})",
            flush=True,
        )
        for suite, seed, env_ids, group_runs in plan:
            span = makespan([lengths[run] for run in group_runs], args.jobs)
            print(f"  {' '.join(command_line(suite, seed, env_ids, args.jobs))}    # {len(group_runs)} runs, ~{span:.0f} min")
        if not (args.run and plan):
            break
        suite, seed, env_ids, _ = plan[0]
        print(f"== fit.py {suite} seed {seed}: {' '.join(env_ids)}", flush=True)
        stamp(worktree)  # the machine of the runs this command starts, however this script was started
        ran.add((suite, seed))
        subprocess.run(command_line(suite, seed, env_ids, args.jobs), cwd=worktree, check=False)


if __name__ == "__main__":
    main()
