"""
Copy the finished runs of the evaluation's suites from the worktree at eval-1 into this checkout's results folder,
one whole (task, seed) group at a time, and write each copied run's ``machine.json`` (the CPU of this machine).

The plan has every algorithm of a (task, seed) from the same kind of machine. A worktree does not outlive its
session, so its runs all come from this session's machine, whose CPU the summaries do not record (their
``versions.platform`` is the kernel build, the same on machines that round differently: machines.txt). So a group
is copied only when all of its runs are finished in the worktree; a group with runs already committed is left
(``--mixed`` copies it anyway, after a machines.txt check that the two machines compute the same). Runs left here
restart from scratch in a later session. Used by collect.sh.
"""

from __future__ import annotations

import argparse
import json
import platform
import shutil
from collections import defaultdict
from pathlib import Path

from sb3_trpo_replay.benchmark.suites import load_suite

SUITES = ("paper8", "components", "barrier")


def cpu() -> dict[str, str]:
    """This machine's CPU, as /proc/cpuinfo names it (its first processor), and the platform string."""
    fields: dict[str, str] = {}
    for line in Path("/proc/cpuinfo").read_text().splitlines():
        key, _, value = (part.strip() for part in line.partition(":"))
        if key in ("cpu family", "model", "model name", "flags"):
            fields.setdefault(key, value)
    flags = fields.pop("flags", "").split()
    return {**fields, "avx512f": str("avx512f" in flags), "platform": platform.platform()}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("worktree", type=Path)
    parser.add_argument("--mixed", action="store_true", help="also complete groups that have committed runs")
    args = parser.parse_args()
    here, machine, copied = Path("docs/benchmarks/results"), cpu(), 0
    for name in SUITES:
        groups: dict[tuple[str, int], list] = defaultdict(list)
        for run in load_suite(name).runs:
            groups[(run.env_id, run.seed)].append(run)
        for (env_id, seed), runs in groups.items():
            source = [run.run_dir(args.worktree / "docs/benchmarks/results") for run in runs]
            target = [run.run_dir(here) for run in runs]
            committed = [(t / "summary.json").exists() for t in target]
            finished = [(s / "summary.json").exists() and not (s / "RUNNING.json").exists() for s in source]
            if all(committed) or not all(c or f for c, f in zip(committed, finished, strict=True)):
                continue
            if any(committed) and not args.mixed:
                print(f"collect: {name} {env_id} seed {seed} left: some of its runs are committed (see --mixed)")
                continue
            for source_dir, target_dir, done in zip(source, target, committed, strict=True):
                if done:
                    continue
                target_dir.mkdir(parents=True, exist_ok=True)
                shutil.copytree(source_dir, target_dir, dirs_exist_ok=True)
                (target_dir / "model.zip").unlink(missing_ok=True)  # not committed (.gitignore)
                (target_dir / "machine.json").write_text(json.dumps(machine, indent=1) + "\n")
                copied += 1
    print(f"collect: {copied} finished run(s) copied from {args.worktree}")


if __name__ == "__main__":
    main()
