"""
Copy the finished runs of the evaluation's suites from the worktree at eval-1 into this checkout's results folder,
one whole (task, seed) group at a time, and write each copied run's ``machine.json`` (the CPU that ran it).

The plan has every algorithm of a (task, seed) from the same kind of machine, whose CPU the summaries do not record
(their ``versions.platform`` is the kernel build, the same on machines that round differently: machines.txt), and
a worktree can outlive its session. So each start of the sweeps goes through start.sh, which calls ``--start``:
clear the stale run markers of an earlier session, copy this checkout's committed runs into the worktree where it
lacks them (the sweep skips finished runs), then append this machine's CPU and the time to the worktree's
``machines.jsonl``. A run the sweep trained ran on the machine of the last stamp before its ``started_at`` (a run
cut off by the end of a session starts again from scratch, with a new ``started_at``), provided that the stamp's
platform is the summary's. A run the sweep reused (``reused_from``: a finished run of the same computation, which
the plan has for components' defaults) keeps its source's machine: the source's ``machine.json``, its stamp if
the worktree trained it, or only its platform for a run made before the stamps.

A group is copied when all of its runs are finished in the worktree, the runs it trained have one CPU, and every
run it reused and every run of it already committed has that CPU too. Otherwise it is left with a message:
``--mixed`` copies it anyway, after a machines.txt entry that says why (for example two CPUs that compute the
same, or a reuse that the plan names). A group left stays in the worktree (its finished runs are not rerun: delete
them there to rerun them). Used by collect.sh and start.sh.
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
    copied = 0
    for name in SUITES:
        for summary in sorted((RESULTS / name).glob("*/*/seed_*/summary.json")):
            target = worktree / summary.parent
            if not (target / "summary.json").is_file():
                shutil.rmtree(target, ignore_errors=True)
                shutil.copytree(summary.parent, target)
                copied += 1
    (worktree / STAMPS).parent.mkdir(parents=True, exist_ok=True)
    with open(worktree / STAMPS, "a") as stamps_file:
        stamps_file.write(json.dumps({"at": time.time(), **cpu()}) + "\n")
    print(f"collect: {copied} committed run(s) copied into {worktree}; this machine stamped in {worktree / STAMPS}")


def read_stamps(path: Path) -> list[dict]:
    lines = path.read_text().splitlines() if path.is_file() else []
    stamps = [json.loads(line) for line in lines if line.strip()]
    if any(later["at"] < earlier["at"] for earlier, later in itertools.pairwise(stamps)):
        raise SystemExit(f"collect: {path}: the stamps are not in time order (did the clock jump?): check them by hand")
    return stamps


def machine_of(run_dir: Path, stamps: list[dict]) -> dict[str, str] | None:
    """The machine of a finished run of the worktree (``None``: not known), as the module's docstring says."""
    summary = json.loads((run_dir / "summary.json").read_text())
    if (reused := summary.get("reused_from")) is not None:
        source = run_dir.parents[3] / reused["run_id"]  # results/suite/label/env/seed_N
        if (known := committed_machine(run_dir) or committed_machine(RESULTS / reused["run_id"])) is None:
            known = machine_of(source, stamps) if (source / "summary.json").is_file() else None
        if known is None:
            known = {"cpu": "not recorded (a run made before the machine stamps)", "platform": summary["versions"]["platform"]}
        return {**known, "reused_from": reused["run_id"]}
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
    parser.add_argument("--mixed", action="store_true", help="also copy groups whose runs' CPUs differ or are unknown")
    parser.add_argument("--start", action="store_true", help="only prepare the worktree for a start of the sweeps")
    args = parser.parse_args()
    if args.start:
        start(args.worktree)
        return
    stamps, copied = read_stamps(args.worktree / STAMPS), 0
    for name in SUITES:
        groups: dict[tuple[str, int], list[tuple[Path, Path]]] = defaultdict(list)
        for run in load_suite(name).runs:
            groups[(run.env_id, run.seed)].append((run.run_dir(args.worktree / RESULTS), run.run_dir(RESULTS)))
        for (env_id, seed), pairs in groups.items():
            todo = [(source, target) for source, target in pairs if not (target / "summary.json").exists()]
            if not todo or not all(finished(source) for source, _ in todo):
                continue
            machines = [machine_of(source, stamps) for source, _ in todo]
            committed = [committed_machine(target) for source, target in pairs if (source, target) not in todo]
            known = machines + committed
            if not args.mixed and not all(same_cpu(machine, known[0]) for machine in known):
                cpus = ", ".join(sorted({str((machine or {}).get("model name", "unknown")) for machine in known}))
                print(f"collect: {name} {env_id} seed {seed} left: its runs' CPUs differ or are unknown ({cpus}; --mixed)")
                continue
            for (source, target), machine in zip(todo, machines, strict=True):
                target.mkdir(parents=True, exist_ok=True)
                shutil.copytree(source, target, dirs_exist_ok=True)
                (target / "model.zip").unlink(missing_ok=True)  # not committed (.gitignore)
                record = machine if machine is not None else {"cpu": "not known (copied with --mixed)"}
                (target / "machine.json").write_text(json.dumps(record, indent=1) + "\n")
                copied += 1
    print(f"collect: {copied} finished run(s) copied from {args.worktree}")


if __name__ == "__main__":
    main()
