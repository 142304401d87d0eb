"""
Copy the finished runs of the evaluation's suites from the worktree at eval-1 into this checkout's results folder,
one whole (task, seed) group at a time, and write each copied run's ``machine.json`` (the CPU that ran it).

The plan has every algorithm of a (task, seed) from the same kind of machine, whose CPU the summaries do not record
(their ``versions.platform`` is the kernel build, the same on machines that round differently: machines.txt), and
a worktree can outlive its session. So each start of the sweeps goes through start.sh, which calls ``--start``:
clear the stale run markers of an earlier session, move aside (to ``results/_superseded/``) the finished runs of
a group not yet committed that another kind of machine made (so that the whole group runs again here), copy this
checkout's committed runs into the worktree where it lacks them (the sweep skips finished runs), then append this
machine's CPU and the time to the worktree's ``machines.jsonl``; fit.py stamps again before each command it runs
(``--stamp``). A run ran on the machine of the last stamp before its ``started_at`` (a run cut off by the end of a
session starts again from scratch, with a new ``started_at``), provided that the stamp's platform is the summary's.

A group is copied when all of its runs are finished in the worktree, they have one CPU, and every run of it
already committed has that CPU too. Otherwise it is left with a message: ``--mixed SUITE/ENV/SEED`` copies that
group anyway, after a machines.txt entry that says why (two CPUs that compute the same), and its machine.json
files say so. A run the sweep copied (``reused_from``) is never copied: the plan trains every run (its amendment of
2026-12-25). A group left stays in the worktree. Each run is copied whole or not at all (into a hidden folder,
then renamed). Used by collect.sh, start.sh and fit.py.
"""

from __future__ import annotations

import argparse
import itertools
import json
import os
import platform
import shutil
import time
from collections import defaultdict
from pathlib import Path

from sb3_trpo_replay.benchmark.suites import load_suite

SUITES = ("paper8", "components", "barrier")
RESULTS = Path("docs/benchmarks/results")
STAMPS = RESULTS / "machines.jsonl"
#: The fields of a machine that decide how it rounds (not the kernel build)
CPU_KEYS = ("cpu family", "model", "model name", "avx512f")
#: The tag, its commit (which holds the plan) and its commit time: every run comes from it, started after it
EVAL_TAG, EVAL_COMMIT, EVAL_COMMIT_TIME = "eval-1", "ccbe307b87f17e72e2394719db4a18f5dd23aac6", 1797636918


def from_the_tag(summary: dict) -> bool:
    """Whether a run records the tag's commit with a clean tree and the tag, and started after that commit."""
    versions = summary.get("versions", {})
    tagged = versions.get("git_commit") == EVAL_COMMIT and EVAL_TAG in (versions.get("git_tags") or [])
    return tagged and versions.get("git_dirty") is False and float(summary.get("started_at", 0)) > EVAL_COMMIT_TIME


def not_of_the_tag(summary: dict) -> str | None:
    """Why a finished run is not a whole run of the tag (``None`` if it is): :func:`from_the_tag`, and its budget."""
    versions = summary.get("versions", {})
    if not from_the_tag(summary):
        return f"commit {versions.get('git_commit')}, dirty {versions.get('git_dirty')}, tags {versions.get('git_tags')}"
    if int(summary.get("num_timesteps", 0)) < int(summary.get("n_timesteps", 1)):
        return f"{summary.get('num_timesteps')} of {summary.get('n_timesteps')} steps"
    return None


def cpu() -> dict[str, str]:
    """This machine's CPU, as /proc/cpuinfo names it (its first processor), and the platform string."""
    fields: dict[str, str] = {}
    for line in Path("/proc/cpuinfo").read_text().splitlines():
        key, _, value = (part.strip() for part in line.partition(":"))
        if key in ("cpu family", "model", "model name", "flags"):
            fields.setdefault(key, value)
    flags = fields.pop("flags", "").split()
    return {**fields, "avx512f": str("avx512f" in flags), "platform": platform.platform()}


def runs_here(pid: int, worktree: Path) -> bool:
    """Whether process ``pid`` is alive and works in the worktree (a sweep's children are multiprocessing's)."""
    if pid in (os.getpid(), os.getppid()):  # this collection (its command line names the worktree)
        return False
    process = Path(f"/proc/{pid}")
    try:
        cmdline, cwd = (process / "cmdline").read_bytes(), Path(os.readlink(process / "cwd")).resolve()
    except OSError:
        return False
    return (
        b"sb3_trpo_replay" in cmdline
        or str(worktree.resolve()).encode() in cmdline
        or worktree.resolve() in (cwd, *cwd.parents)
    )


def start(worktree: Path) -> None:
    """
    Clear the worktree's stale run markers, copy the committed runs it lacks (a partial folder is replaced), then
    stamp this machine. A marker is stale unless its process runs this package or works in the worktree (cmdline
    or cwd): a pid of an earlier session may be alive again here as another process, and the tag's sweep would then
    skip that run as running.
    """
    for marker in sorted((worktree / RESULTS).glob("*/*/*/seed_*/RUNNING.json")):
        if runs_here(json.loads(marker.read_text())["pid"], worktree):
            raise SystemExit(f"collect: {marker.parent} is running (a sweep runs in {worktree}): stop it first")
        marker.unlink()
    moved = supersede(worktree, cpu())
    copied = 0
    for name in SUITES:
        for summary in sorted((RESULTS / name).glob("*/*/seed_*/summary.json")):
            target = worktree / summary.parent
            if not (target / "summary.json").is_file():
                copy_run(summary.parent, target)
                copied += 1
    stamp(worktree)
    print(
        f"collect: {moved} run(s) of another machine moved aside, {copied} committed run(s) copied into {worktree}; "
        f"this machine stamped in {worktree / STAMPS}"
    )


def stamp(worktree: Path) -> None:
    """Append this machine's CPU and the time to the worktree's ``machines.jsonl``."""
    (worktree / STAMPS).parent.mkdir(parents=True, exist_ok=True)
    with open(worktree / STAMPS, "a") as stamps_file:
        stamps_file.write(json.dumps({"at": time.time(), **cpu()}) + "\n")


def groups_of(name: str, worktree: Path) -> dict[tuple[str, int], list[tuple[Path, Path]]]:
    """A suite's (task, seed) groups: (the run's folder in the worktree, in this checkout) for each of its runs."""
    groups: dict[tuple[str, int], list[tuple[Path, Path]]] = defaultdict(list)
    for run in load_suite(name).runs:
        groups[(run.env_id, run.seed)].append((run.run_dir(worktree / RESULTS), run.run_dir(RESULTS)))
    return groups


def supersede(worktree: Path, here: dict[str, str]) -> int:
    """
    In each group that still has runs to make (here), move aside the worktree's finished runs not yet committed that
    ran on another kind of machine (or one not known) than the group's committed runs, or than ``here`` when none
    is committed, to ``results/_superseded/TIME/``: they run again, on the machine of the rest of the group. A group
    whose runs are all finished is left to the collection.
    """
    stamps, moved = read_stamps(worktree / STAMPS), 0
    aside = worktree / RESULTS / "_superseded" / time.strftime("%Y%m%dT%H%M%S")
    for name in SUITES:
        for pairs in groups_of(name, worktree).values():
            todo = [source for source, target in pairs if not (target / "summary.json").exists()]
            done = [source for source in todo if finished(source)]
            if len(done) == len(todo):
                continue
            committed = [committed_machine(target) for _, target in pairs if (target / "summary.json").exists()]
            reference = committed[0] if committed else here
            for source in done:
                if not same_cpu(machine_of(source, stamps), reference):
                    (aside / source.relative_to(worktree / RESULTS)).parent.mkdir(parents=True, exist_ok=True)
                    shutil.move(source, aside / source.relative_to(worktree / RESULTS))
                    print(f"collect: {source} ran on another machine than the rest of its group: moved to {aside}")
                    moved += 1
    return moved


def copy_run(source: Path, target: Path, machine: dict | None = None) -> None:
    """Copy a run folder whole or not at all (a hidden sibling first, then renamed), with its ``machine.json``."""
    partial = target.parent / f".partial-{target.name}"
    shutil.rmtree(partial, ignore_errors=True)
    shutil.copytree(source, partial, ignore=shutil.ignore_patterns("model.zip", "RUNNING.json"))  # (.gitignore)
    if machine is not None:
        (partial / "machine.json").write_text(json.dumps(machine, indent=1) + "\n")
    shutil.rmtree(target, ignore_errors=True)
    os.replace(partial, target)


def read_stamps(path: Path) -> list[dict]:
    lines = path.read_text().splitlines() if path.is_file() else []
    stamps = [json.loads(line) for line in lines if line.strip()]
    if any(later["at"] < earlier["at"] for earlier, later in itertools.pairwise(stamps)):
        raise SystemExit(f"collect: {path}: the stamps are not in time order (did the clock jump?): check them by hand")
    return stamps


def machine_of(run_dir: Path, stamps: list[dict]) -> dict[str, str] | None:
    """The machine of a finished run of the worktree (``None``: not known), as the module's docstring says."""
    summary = json.loads((run_dir / "summary.json").read_text())
    before = [stamp for stamp in stamps if stamp["at"] <= summary["started_at"]]
    if not before or before[-1]["platform"] != summary["versions"]["platform"]:
        return None
    return {key: value for key, value in before[-1].items() if key != "at"}


def finished(run_dir: Path) -> bool:
    return (run_dir / "summary.json").is_file() and not (run_dir / "RUNNING.json").exists()


def committed_machine(run_dir: Path) -> dict[str, str] | None:
    """A committed run's ``machine.json`` (``None``: runs committed before it existed)."""
    return json.loads((run_dir / "machine.json").read_text()) if (run_dir / "machine.json").is_file() else None


def same_cpu(a: dict[str, str] | None, b: dict[str, str] | None) -> bool:
    return a is not None and b is not None and all(key in a and a.get(key) == b.get(key) for key in CPU_KEYS)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("worktree", type=Path)
    parser.add_argument(
        "--mixed", action="append", default=[], metavar="SUITE/ENV/SEED", help="also copy this group if its CPUs differ"
    )
    parser.add_argument("--start", action="store_true", help="only prepare the worktree for a start of the sweeps")
    parser.add_argument("--stamp", action="store_true", help="only stamp this machine in the worktree")
    args = parser.parse_args()
    if args.start:
        start(args.worktree)
        return
    if args.stamp:
        stamp(args.worktree)
        return
    stamps, copied, waiting = read_stamps(args.worktree / STAMPS), 0, 0
    for name in SUITES:
        for (env_id, seed), pairs in groups_of(name, args.worktree).items():
            todo = [(source, target) for source, target in pairs if not (target / "summary.json").exists()]
            if not todo:
                continue
            if not all(finished(source) for source, _ in todo):
                waiting += any((source / "summary.json").is_file() for source, _ in todo)
                continue
            group = f"{name}/{env_id}/{seed}"
            summaries = {source: json.loads((source / "summary.json").read_text()) for source, _ in todo}
            if copies := [source for source, summary in summaries.items() if "reused_from" in summary]:
                print(f"collect: {group} left: {copies[0]} is a copy (reused_from); the plan trains every run: delete it")
                continue
            if stray := [(source, why) for source, summary in summaries.items() if (why := not_of_the_tag(summary))]:
                print(f"collect: {group} left: {stray[0][0]} is not a run of the tag ({stray[0][1]}): delete it to rerun it")
                continue
            machines = [machine_of(source, stamps) for source, _ in todo]
            committed = [committed_machine(target) for source, target in pairs if (source, target) not in todo]
            known = machines + committed
            mixed = group in args.mixed
            if not mixed and not all(same_cpu(machine, known[0]) for machine in known):
                cpus = ", ".join(sorted({str((machine or {}).get("model name", "unknown")) for machine in known}))
                print(f"collect: {group} left: its runs' CPUs differ or are unknown ({cpus}; --mixed {group})")
                continue
            for (source, target), machine in zip(todo, machines, strict=True):
                record = machine if machine is not None else {"cpu": "not known"}
                copy_run(source, target, {**record, "mixed": "copied with --mixed (machines.txt)"} if mixed else record)
                copied += 1
    print(f"collect: {copied} finished run(s) copied from {args.worktree}; {waiting} group(s) partly finished there")


if __name__ == "__main__":
    main()
