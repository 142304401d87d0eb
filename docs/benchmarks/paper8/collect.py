"""
Copy the finished runs of the evaluation's suites from the worktree at eval-1 into this checkout's results folder,
one whole (task, seed) group at a time, and write each copied run's ``machine.json`` (the CPU that ran it).

The plan has every algorithm of a (task, seed) from the same kind of machine, whose CPU the summaries do not record
(their ``versions.platform`` is the kernel build, the same on machines that round differently: machines.txt). So
each start of the sweeps first stamps the machine (``--stamp``: start.sh appends this machine's CPU and the time to
the worktree's ``machines.jsonl``); a run's machine is the last stamp before its ``started_at`` (a run cut off by
the end of a session starts again from scratch, so a finished run lies within one session). A group is copied only
when all of its runs are finished in the worktree, each after a stamp, all stamps naming one CPU; a group with runs
already committed is left (``--mixed`` copies it anyway, after a machines.txt check that the two machines compute
the same). Runs left here restart from scratch in a later session. Used by collect.sh and start.sh.
"""

from __future__ import annotations

import argparse
import json
import platform
import shutil
import time
from collections import defaultdict
from pathlib import Path

from sb3_trpo_replay.benchmark.suites import load_suite

SUITES = ("paper8", "components", "barrier")
STAMPS = "docs/benchmarks/results/machines.jsonl"


def cpu() -> dict[str, str]:
    """This machine's CPU, as /proc/cpuinfo names it (its first processor), and the platform string."""
    fields: dict[str, str] = {}
    for line in Path("/proc/cpuinfo").read_text().splitlines():
        key, _, value = (part.strip() for part in line.partition(":"))
        if key in ("cpu family", "model", "model name", "flags"):
            fields.setdefault(key, value)
    flags = fields.pop("flags", "").split()
    return {**fields, "avx512f": str("avx512f" in flags), "platform": platform.platform()}


def machine_of(run_dir: Path, stamps: list[dict]) -> dict[str, str] | None:
    """The CPU of the last stamp before the finished run's start (``None`` when no stamp precedes it)."""
    started_at = json.loads((run_dir / "summary.json").read_text())["started_at"]
    before = [stamp for stamp in stamps if stamp["at"] <= started_at]
    return None if not before else {k: v for k, v in max(before, key=lambda stamp: stamp["at"]).items() if k != "at"}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("worktree", type=Path)
    parser.add_argument("--mixed", action="store_true", help="also complete groups that have committed runs")
    parser.add_argument("--stamp", action="store_true", help="only record this machine in the worktree's stamps")
    args = parser.parse_args()
    if args.stamp:
        (args.worktree / STAMPS).parent.mkdir(parents=True, exist_ok=True)
        with open(args.worktree / STAMPS, "a") as stamps_file:
            stamps_file.write(json.dumps({"at": time.time(), **cpu()}) + "\n")
        return
    stamps_path = args.worktree / STAMPS
    stamps = [json.loads(line) for line in stamps_path.read_text().splitlines()] if stamps_path.exists() else []
    here, copied = Path("docs/benchmarks/results"), 0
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
            machines = [machine_of(s, stamps) for s, done in zip(source, committed, strict=True) if not done]
            if None in machines or any(m != machines[0] for m in machines):
                print(f"collect: {name} {env_id} seed {seed} left: its runs' machines are unknown or differ ({STAMPS})")
                continue
            for source_dir, target_dir, done in zip(source, target, committed, strict=True):
                if done:
                    continue
                target_dir.mkdir(parents=True, exist_ok=True)
                shutil.copytree(source_dir, target_dir, dirs_exist_ok=True)
                (target_dir / "model.zip").unlink(missing_ok=True)  # not committed (.gitignore)
                (target_dir / "machine.json").write_text(json.dumps(machines[0], indent=1) + "\n")
                copied += 1
    print(f"collect: {copied} finished run(s) copied from {args.worktree}")


if __name__ == "__main__":
    main()
