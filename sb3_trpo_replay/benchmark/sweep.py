"""
Running a suite: which runs are done (skipped), and a fresh ``spawn`` process for each of the others, at most
``jobs`` at a time (a suite spreads over machines with ``--shard`` and a shared results folder; the Ray backend of
0.2.0 was retired: ``git checkout ray-1``).

A run is done when its folder holds ``summary.json``; ``RUNNING.json`` marks it while it goes, so that other sweeps
leave it alone, and any other folder is emptied and its run started again. Sweeps on one results folder claim runs
in turns under its lock file, checking the state again there. A run of the same training key as a finished run is
copied from it (``reused_from``) unless ``reuse=False``. See ``docs/benchmarks/README.md``.
"""

from __future__ import annotations

import contextlib
import json
import math
import multiprocessing
import multiprocessing.connection
import os
import shutil
import socket
import sys
import time
from collections import deque
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, TextIO, cast

from sb3_trpo_replay.atomic import write_json_atomic
from sb3_trpo_replay.benchmark.runner import FAILED_FILE, SUMMARY_FILE, child_main, write_failure
from sb3_trpo_replay.benchmark.suites import RunSpec, Suite
from sb3_trpo_replay.hyperparams import ConfigError

#: Marker of a run in progress: ``{"pid", "hostname", "boot_id", "pid_start", "started_at"}`` of the process whose
#: life covers the run (Linux's boot id and the process's start time, so that a pid reused after a restart of the
#: machine or of its container is not taken for the run's process)
RUNNING_FILE = "RUNNING.json"
BOOT_ID_FILE = Path("/proc/sys/kernel/random/boot_id")

#: Lock file of a results folder (see the module's docstring)
LOCK_FILE = ".sweep.lock"

#: Environment of each run's process: one thread everywhere (torch's own setting is made in the process too)
SINGLE_THREAD_ENV = {"OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1"}


@dataclass
class RunStatus:
    """
    Where a run stands in the results folder.

    :param state: ``done`` (``summary.json``), ``failed`` (``FAILED.json``), ``running`` (in another sweep),
        ``incomplete`` (a folder without any of these: interrupted or killed) or ``new``
    :param stale: ``done`` with another configuration than ``spec`` (see :func:`_is_stale`)
    :param reusable: not done, but this finished run's folder is the same computation (see :func:`reuse_run`)
    :param twin_of: not done, and the same computation as this earlier run of the sweep, also to run: copied
        from it once it is done (see :func:`mark_twins`)
    """

    spec: RunSpec
    state: str
    stale: bool = False
    reusable: Path | None = None
    twin_of: str | None = None


def mark_twins(statuses: list[RunStatus]) -> list[RunStatus]:
    """
    Mark, among the runs to train, each that is the same computation as an earlier one (``replay``'s
    ``trpo_replay-rs3`` and ``core``'s ``trpo_replay`` in one sweep) as its twin, to be copied instead of trained.
    """
    first: dict[str, str] = {}
    for status in statuses:
        if status.state in ("done", "running") or status.reusable is not None:
            continue
        twin = first.setdefault(status.spec.training_key(), status.spec.run_id)
        if twin != status.spec.run_id:
            status.twin_of = twin
    return statuses


def running_elsewhere(run_dir: Path) -> str | None:
    """
    Who runs a run (``pid P on HOST``) when its ``RUNNING.json`` names a live process of this machine or a process
    of another machine (whose life cannot be checked from here); ``None`` when no process runs it.
    """
    try:
        marker = json.loads((run_dir / RUNNING_FILE).read_text())
        pid, hostname = int(marker["pid"]), str(marker["hostname"])
    except (OSError, ValueError, KeyError, TypeError):
        return None
    if hostname == socket.gethostname():
        if marker.get("boot_id") not in (None, _boot_id()) or marker.get("pid_start") not in (None, _pid_start(pid)):
            return None  # written before this machine (or container) restarted: the process is gone
        try:
            os.kill(pid, 0)
        except ProcessLookupError:
            return None  # the process is gone (killed): the run is incomplete
        except PermissionError:
            pass  # alive, another user's
    return f"pid {pid} on {hostname}"


def _boot_id() -> str | None:
    try:
        return BOOT_ID_FILE.read_text().strip()
    except OSError:
        return None  # (not Linux)


def _pid_start(pid: int) -> str | None:
    """When the process ``pid`` started (clock ticks since boot: ``/proc/PID/stat``'s 22nd field), ``None`` if unknown."""
    try:
        return Path(f"/proc/{pid}/stat").read_text().rpartition(")")[2].split()[19]
    except (OSError, IndexError):
        return None


def _mark_running(run_dir: Path, pid: int | None = None) -> None:
    """Mark the run as run by process ``pid`` (default: this one, whose life covers the start of the run)."""
    pid = os.getpid() if pid is None else pid
    marker = {"pid": pid, "hostname": socket.gethostname(), "boot_id": _boot_id(), "pid_start": _pid_start(pid)}
    write_json_atomic(run_dir / RUNNING_FILE, {**marker, "started_at": time.time()})


def _unmark_running(run_dir: Path) -> None:
    (run_dir / RUNNING_FILE).unlink(missing_ok=True)


def _claim(spec: RunSpec, results_dir: Path, fill: Callable[[Path], None]) -> tuple[Path | None, str | None]:
    """
    Check again, under the results folder's lock (held for milliseconds), that no other sweep owns the run (finished
    or running it); then empty its folder and ``fill`` it. The folder (``None`` when another sweep owns it) and why not.
    """
    from filelock import FileLock

    results_dir.mkdir(parents=True, exist_ok=True)
    with FileLock(results_dir / LOCK_FILE):
        run_dir = spec.run_dir(results_dir)
        if (run_dir / SUMMARY_FILE).is_file():
            return None, "finished by another sweep"
        if (who := running_elsewhere(run_dir)) is not None:
            return None, f"running in another sweep ({who})"
        if run_dir.exists():
            shutil.rmtree(run_dir)
        run_dir.mkdir(parents=True)
        fill(run_dir)
    return run_dir, None


def find_reusable_runs(results_dir: str | os.PathLike[str]) -> dict[str, Path]:
    """The folders of the finished runs whose summary matches its own spec (not edited, not older), by training key."""
    found: dict[str, Path] = {}
    for summary_path in sorted(Path(results_dir).glob(f"*/*/*/seed_*/{SUMMARY_FILE}")):
        try:
            summary = json.loads(summary_path.read_text())
            spec = RunSpec.from_dict(summary["spec"])
        except (OSError, ValueError, KeyError, TypeError):
            continue
        if summary.get("status") == "done" and summary.get("fingerprint") == spec.fingerprint():
            found.setdefault(spec.training_key(), summary_path.parent)
    return found


def _is_stale(summary_path: Path, spec: RunSpec) -> bool:
    """
    Whether a finished run is not ``spec``'s computation: its summary does not match its own spec, or its training
    key differs from ``spec``'s (so a variant that spells out what it sets stays fresh when the entry changes).
    """
    try:
        summary = json.loads(summary_path.read_text())
        stored = RunSpec.from_dict(summary["spec"])
        return bool(summary.get("fingerprint") != stored.fingerprint() or stored.training_key() != spec.training_key())
    except (OSError, ValueError, KeyError, TypeError):
        return True


def plan_sweep(suite: Suite, results_dir: str | os.PathLike[str], reuse: bool = True) -> list[RunStatus]:
    """The status of each of the suite's runs, in order (``reuse``: with the ``reusable`` finished runs)."""
    reusable = find_reusable_runs(results_dir) if reuse else {}
    statuses = []
    for spec in suite.runs:
        run_dir = spec.run_dir(results_dir)
        summary_path = run_dir / SUMMARY_FILE
        if summary_path.is_file():
            state = "done"
        elif (run_dir / FAILED_FILE).is_file():
            state = "failed"
        else:
            state = "running" if running_elsewhere(run_dir) is not None else "incomplete" if run_dir.exists() else "new"
        stale = state == "done" and _is_stale(summary_path, spec)
        source = reusable.get(spec.training_key()) if state not in ("done", "running") else None
        statuses.append(RunStatus(spec, state, stale, source))
    return statuses


def plan_runs(suite: Suite, results_dir: str | os.PathLike[str], reuse: bool, shard: str | None) -> list[RunStatus]:
    """The runs of a sweep (of its ``shard``) and their status, twins marked when it reuses finished runs."""
    statuses = select_shard(plan_sweep(suite, results_dir, reuse=reuse), shard)
    return mark_twins(statuses) if reuse else statuses


def reuse_run(spec: RunSpec, source_dir: Path, results_dir: Path) -> Path | None:
    """
    Make ``spec``'s run folder, under the lock, a copy of ``source_dir`` (a finished run of the same training key:
    its measurements), with this run's identity and ``reused_from`` in the summary; ``None`` if another sweep owns it.
    """
    summary = json.loads((source_dir / SUMMARY_FILE).read_text())
    source_spec = RunSpec.from_dict(summary["spec"])
    if source_spec.training_key() != spec.training_key():
        raise ValueError(f"{source_dir} is not the same computation as {spec.run_id}")
    return _claim(spec, results_dir, lambda run_dir: _copy_run(source_dir, run_dir, summary, spec))[0]


def _copy_run(source_dir: Path, run_dir: Path, summary: dict[str, Any], spec: RunSpec) -> None:
    """The files of ``source_dir`` into ``run_dir``, ``summary`` (the source's) made ``spec``'s and written last."""
    ignore = shutil.ignore_patterns(SUMMARY_FILE, FAILED_FILE, RUNNING_FILE)
    shutil.copytree(source_dir, run_dir, ignore=ignore, dirs_exist_ok=True)
    reused_from = {"run_id": summary["run_id"], "fingerprint": summary["fingerprint"], "training_key": spec.training_key()}
    summary["reused_from"] = reused_from
    summary.update({key: getattr(spec, key) for key in ("run_id", "suite", "label", "variant")})
    summary.update(spec=spec.to_dict(), fingerprint=spec.fingerprint())
    summary.get("config", {}).update(variant=spec.variant, variant_overrides=spec.overrides)
    write_json_atomic(run_dir / SUMMARY_FILE, summary)


def select_shard(runs: list[RunStatus], shard: str | None) -> list[RunStatus]:
    """The runs ``K, K + N, K + 2N, ...`` (0-based) of ``shard`` ``K/N`` (all for ``None``), to spread a suite."""
    if shard is None:
        return runs
    try:
        index, count = (int(part) for part in shard.split("/"))
        ok = 0 <= index < count
    except ValueError:
        ok = False
    if not ok:
        raise ConfigError(f"--shard must be K/N with 0 <= K < N, got {shard!r}")
    return [run for position, run in enumerate(runs) if position % count == index]


def format_duration(seconds: float | None) -> str:
    """A duration as ``H:MM:SS`` (``?`` for ``None``)."""
    if seconds is None or not math.isfinite(seconds):
        return "?"
    seconds = round(max(seconds, 0.0))
    return f"{seconds // 3600}:{seconds % 3600 // 60:02d}:{seconds % 60:02d}"


@dataclass
class SweepProgress:
    """
    Progress of a sweep on ``stream`` (default: stderr): a line per started / finished / failed run and, every
    ``interval`` seconds, a status line with the elapsed time and an ETA (the mean duration of the finished runs,
    spread over the ``jobs`` slots, minus what the running ones have done). ``total``: the runs to do.
    """

    name: str
    total: int
    skipped: int = 0
    reused: int = 0
    busy: int = 0
    jobs: int = 1
    stream: TextIO | None = None
    interval: float = 60.0
    done: int = 0
    failed: int = 0
    running: dict[str, float] = field(default_factory=dict)
    durations: list[float] = field(default_factory=list)
    failures: list[str] = field(default_factory=list)
    start_time: float = field(default_factory=time.monotonic)
    last_line: float = field(default_factory=time.monotonic)

    @property
    def pending(self) -> int:
        return self.total - self.done - self.failed - len(self.running)

    def eta(self) -> float | None:
        """Estimated seconds until the sweep ends (``None`` before the first run ends)."""
        if not self.durations:
            return None
        mean = sum(self.durations) / len(self.durations)
        now = time.monotonic()
        left = self.pending * mean + sum(max(mean - (now - start), 0.0) for start in self.running.values())
        return left / max(1, min(self.jobs, self.pending + len(self.running)))

    def status_line(self) -> str:
        """``done / running / failed / pending`` counts, the elapsed time and the ETA."""
        elapsed = time.monotonic() - self.start_time
        return (
            f"[{self.name}] {self.done}/{self.total} done, {len(self.running)} running, {self.failed} failed, "
            f"{self.pending} pending ({self.skipped} done before) | elapsed {format_duration(elapsed)} "
            f"| ETA {format_duration(self.eta())}"
        )

    def write(self, text: str) -> None:
        stream = self.stream if self.stream is not None else sys.stderr
        print(text, file=stream, flush=True)
        self.last_line = time.monotonic()

    def started(self, run_id: str) -> None:
        self.running[run_id] = time.monotonic()
        self.write(f"  start  {run_id}")

    def finished(self, run_id: str, ok: bool, detail: str = "") -> None:
        start = self.running.pop(run_id, time.monotonic())
        duration = time.monotonic() - start
        self.durations.append(duration)
        if ok:
            self.done += 1
        else:
            self.failed += 1
            self.failures.append(run_id)
        word = "done  " if ok else "FAILED"
        self.write(f"  {word} {run_id} in {format_duration(duration)}{' ' + detail if detail else ''}")
        self.write(self.status_line())

    def left_alone(self, run_id: str, why: str) -> None:
        """A run of this sweep that another sweep started or finished (``why``) since this one was planned."""
        self.total -= 1
        if why.startswith("running"):
            self.busy += 1
        else:
            self.skipped += 1
        self.write(f"  busy   {run_id}: {why} since this sweep was planned; left alone")

    def tick(self) -> None:
        """Write the status line if nothing was written for ``interval`` seconds."""
        if time.monotonic() - self.last_line >= self.interval:
            self.write(self.status_line())


def _outcome(spec: RunSpec, run_dir: Path, no_result: str) -> tuple[bool, str]:
    """
    Whether a run whose process ended is done, and a detail for the progress display; a run that wrote neither
    ``summary.json`` nor ``FAILED.json`` (killed: out of memory, a signal) gets a ``FAILED.json`` saying ``no_result``.
    """
    summary_path = run_dir / SUMMARY_FILE
    if summary_path.is_file():
        summary = json.loads(summary_path.read_text())
        final = summary.get("final_eval", {}).get("mean")
        speed = summary.get("timing", {}).get("env_steps_per_second")
        return True, f"(final eval {final:.1f}, {speed:.0f} steps/s)" if final is not None and speed else ""
    failed_path = run_dir / FAILED_FILE
    if failed_path.is_file():
        error = json.loads(failed_path.read_text()).get("error", "")
        return False, f"{error} (see {failed_path})"
    write_failure(spec, run_dir, no_result, None)
    return False, no_result


def _run_local(runs: list[RunSpec], results_dir: Path, jobs: int, progress: SweepProgress, sweep: dict[str, Any]) -> None:
    """Run each spec in its own process, at most ``jobs`` at a time."""
    context = multiprocessing.get_context("spawn")
    pending = deque(runs)
    running: dict[int, tuple[Any, RunSpec, Path]] = {}
    try:
        while pending or running:
            while pending and len(running) < jobs:
                spec = pending.popleft()
                run_dir, taken = _claim(spec, results_dir, _mark_running)
                if run_dir is None:
                    progress.left_alone(spec.run_id, str(taken))
                    continue
                process = context.Process(
                    target=child_main, args=(spec.to_dict(), str(run_dir), sweep), name=f"benchmark:{spec.run_id}"
                )
                with _child_environment():
                    process.start()
                assert process.pid is not None
                _mark_running(run_dir, process.pid)  # the run's own process from now on (it outlives a killed sweep)
                running[process.sentinel] = (process, spec, run_dir)
                progress.started(spec.run_id)
            ready = multiprocessing.connection.wait(list(running), timeout=min(progress.interval, 5.0))
            for sentinel in ready:
                process, spec, run_dir = running.pop(cast(int, sentinel))
                process.join()
                no_result = f"the run's process ended with exit code {process.exitcode} without a result"
                ok, detail = _outcome(spec, run_dir, no_result)
                _unmark_running(run_dir)
                progress.finished(spec.run_id, ok, detail)
            progress.tick()
    finally:
        # Interrupted (or crashed): stop the runs still going; their folders have no summary, so they rerun
        for process, _, _ in running.values():
            process.terminate()
        for process, _, run_dir in running.values():
            process.join(timeout=30)
            if process.is_alive():
                process.kill()
                process.join(timeout=30)
            _unmark_running(run_dir)


@contextlib.contextmanager
def _child_environment() -> Iterator[None]:
    """Set :data:`SINGLE_THREAD_ENV` while a child process is started (it inherits ``os.environ``), then restore it."""
    previous = {key: os.environ.get(key) for key in SINGLE_THREAD_ENV}
    os.environ.update(SINGLE_THREAD_ENV)
    try:
        yield
    finally:
        for key, value in previous.items():
            if value is None:
                os.environ.pop(key, None)
            else:
                os.environ[key] = value


def run_sweep(
    suite: Suite,
    results_dir: str | os.PathLike[str],
    jobs: int | None = 1,
    shard: str | None = None,
    stream: TextIO | None = None,
    progress_interval: float = 60.0,
    reuse: bool = True,
) -> SweepProgress:
    """
    Run the suite's runs that are not done yet, on ``jobs`` concurrent processes (``None``: 1); return the final
    progress.
    """
    jobs = 1 if jobs is None else jobs
    if jobs < 1:
        raise ConfigError(f"--jobs must be at least 1, got {jobs}")
    results_dir = Path(results_dir)
    statuses = plan_runs(suite, results_dir, reuse, shard)
    _copy_reusable(statuses, results_dir)
    todo = [status.spec for status in statuses if status.state not in ("done", "reused", "running") and status.twin_of is None]
    progress = SweepProgress(suite.name, len(todo), jobs=jobs, stream=stream, interval=progress_interval)
    _announce(progress, statuses, results_dir)
    if not todo:
        return progress
    results_dir.mkdir(parents=True, exist_ok=True)
    command = " ".join(getattr(sys, "orig_argv", sys.argv))
    sweep = {"backend": "local", "jobs": jobs, "suite": suite.name, "shard": shard, "command": command}
    _run_local(todo, results_dir, jobs, progress, sweep)
    _copy_twins([status for status in statuses if status.twin_of is not None], suite, results_dir, progress)
    return progress


def _copy_reusable(statuses: list[RunStatus], results_dir: Path) -> None:
    """Copy each run not done that has a finished run of the same computation (its state becomes ``reused``)."""
    for status in statuses:
        if status.state != "done" and status.reusable is not None:
            if reuse_run(status.spec, status.reusable, results_dir) is not None:
                status.state = "reused"
            else:  # another sweep took it since the plan
                status.state = "running" if running_elsewhere(status.spec.run_dir(results_dir)) else "done"


def _announce(progress: SweepProgress, statuses: list[RunStatus], results_dir: Path) -> None:
    """Count the runs not to train in ``progress`` and write a line per run stale, reused, busy elsewhere or a twin."""
    twins = [status for status in statuses if status.twin_of is not None]
    busy = [status for status in statuses if status.state == "running"]
    reused = [status for status in statuses if status.state == "reused"]
    stale = [status.spec.run_id for status in statuses if status.stale]
    progress.skipped = len(statuses) - progress.total - len(reused) - len(twins) - len(busy)
    progress.reused, progress.busy = len(reused), len(busy)
    if stale:
        progress.write(
            f"warning: {len(stale)} finished run(s) were made with another configuration than the suite's now; "
            "they are kept and skipped (delete their folders to rerun them): " + ", ".join(stale)
        )
    for status in reused:
        progress.write(f"  reused {status.spec.run_id}: the same computation as {status.reusable} (copied)")
    for status in busy:
        who = running_elsewhere(status.spec.run_dir(results_dir))
        progress.write(f"  busy   {status.spec.run_id}: running in another sweep ({who}); left alone")
    for status in twins:
        progress.write(f"  twin   {status.spec.run_id}: the same computation as {status.twin_of} (copied after it)")
    progress.write(progress.status_line())


def _copy_twins(twins: list[RunStatus], suite: Suite, results_dir: Path, progress: SweepProgress) -> None:
    """Copy each twin from its run, now done; a twin of a failed run is reported as failed (not run)."""
    specs = {spec.run_id: spec for spec in suite.runs}
    for status in twins:
        assert status.twin_of is not None
        source = specs[status.twin_of].run_dir(results_dir)
        if not (source / SUMMARY_FILE).is_file() and not (source / FAILED_FILE).is_file():  # another sweep took it
            progress.busy += 1
            progress.write(f"  busy   {status.spec.run_id}: its twin {status.twin_of} is another sweep's; rerun to copy it")
            continue
        if (source / SUMMARY_FILE).is_file():
            if reuse_run(status.spec, source, results_dir) is None:
                progress.skipped += 1
                progress.write(f"  busy   {status.spec.run_id}: taken by another sweep; left alone")
                continue
            progress.reused += 1
            progress.write(f"  reused {status.spec.run_id}: the same computation as {source} (copied)")
        else:
            progress.total += 1
            progress.failed += 1
            progress.failures.append(status.spec.run_id)
            progress.write(f"  FAILED {status.spec.run_id}: not run, its twin {status.twin_of} failed")
