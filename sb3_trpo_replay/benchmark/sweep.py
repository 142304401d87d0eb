"""
Running a suite: which runs are already done (skipped), and two backends for the others:

- ``local``: a pool of at most ``jobs`` processes on this machine, one fresh process per run (started with
  ``spawn``; one torch thread), so that each run's peak memory is its own and a crash (even a killed process)
  loses that run only;
- ``ray``: the same runs as Ray tasks (one CPU each, one worker process per task) on an existing cluster
  (``address``), or on a local Ray instance when no address is given. Each task works in a temporary folder
  on its node and sends its files back; the driver writes them into the results folder.

A run is done when its folder holds ``summary.json`` (written last, atomically). While a run goes, its folder
holds ``RUNNING.json`` (the process that runs it, and the machine): another sweep on the same results folder
leaves that run alone. Any other run folder (``FAILED.json`` of a crash, an interrupted run, or a
``RUNNING.json`` whose process is gone) is emptied and the run is started again from scratch. Sweeps that overlap
on one results folder take turns under its lock file (``.sweep.lock``, :mod:`filelock`) to claim a run: the
state is checked again there, right before the folder is emptied (a run that another sweep started or finished
since this one was planned is left alone), and the claim is marked before the lock is released.

A run that is not done but has the :meth:`~sb3_trpo_replay.benchmark.suites.RunSpec.training_key` of a finished
run elsewhere in the results folder (another suite, or a variant equal to the default) is the same computation:
its files are copied from that run instead of training again (``reused_from`` in its summary says which), unless
``reuse=False`` (``benchmark run --no-reuse``).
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
import tempfile
import time
import traceback
from collections import deque
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, TextIO, cast

from sb3_trpo_replay.atomic import write_json_atomic
from sb3_trpo_replay.benchmark.runner import FAILED_FILE, SUMMARY_FILE, write_failure
from sb3_trpo_replay.benchmark.suites import RunSpec, Suite
from sb3_trpo_replay.hyperparams import ConfigError

__all__ = [
    "RUNNING_FILE",
    "RunStatus",
    "SweepProgress",
    "find_reusable_runs",
    "format_duration",
    "mark_twins",
    "plan_sweep",
    "reuse_run",
    "run_sweep",
    "running_elsewhere",
    "select_shard",
]

#: Marker of a run in progress: ``{"pid", "hostname", "started_at"}`` of the process whose life covers the run
RUNNING_FILE = "RUNNING.json"

#: Lock file of a results folder (see the module's docstring)
LOCK_FILE = ".sweep.lock"

#: Environment of each run's process: one thread everywhere (torch's own setting is made in the process too)
SINGLE_THREAD_ENV = {"OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1"}


@dataclass
class RunStatus:
    """
    Where a run stands in the results folder.

    :param spec: the run
    :param state: ``done`` (``summary.json``), ``failed`` (``FAILED.json`` of an earlier attempt), ``running``
        (in another sweep: see :func:`running_elsewhere`), ``incomplete`` (a folder without any of these:
        interrupted or killed) or ``new``
    :param stale: ``done`` with another configuration than ``spec`` (see :func:`_is_stale`)
    :param reusable: not done, but this finished run's folder is the same computation (see :func:`reuse_run`)
    :param twin_of: not done, and the same computation as this earlier run of the sweep, also to run: it is
        copied from that run once it is done (see :func:`mark_twins`)
    """

    spec: RunSpec
    state: str
    stale: bool = False
    reusable: Path | None = None
    twin_of: str | None = None


def mark_twins(statuses: list[RunStatus]) -> list[RunStatus]:
    """
    Among the runs to train (not done, not reusable), mark each run that is the same computation as an earlier
    one (a sweep over several suites: ``replay``'s ``trpo_replay-rs3`` and ``core``'s ``trpo_replay``) as its
    twin, to be copied instead of trained.

    :param statuses: the sweep's runs (modified)
    :return: ``statuses``
    """
    first: dict[str, str] = {}
    for status in statuses:
        if status.state in ("done", "running") or status.reusable is not None:
            continue
        key = status.spec.training_key()
        if key in first:
            status.twin_of = first[key]
        else:
            first[key] = status.spec.run_id
    return statuses


def running_elsewhere(run_dir: Path) -> str | None:
    """
    :param run_dir: a run's folder
    :return: who runs it (``pid P on HOST``) when its ``RUNNING.json`` names a live process of this machine or a
        process of another machine (whose life cannot be checked from here); ``None`` when no process runs it
    """
    try:
        marker = json.loads((run_dir / RUNNING_FILE).read_text())
        pid, hostname = int(marker["pid"]), str(marker["hostname"])
    except (OSError, ValueError, KeyError, TypeError):
        return None
    if hostname == socket.gethostname():
        try:
            os.kill(pid, 0)
        except ProcessLookupError:
            return None  # the process is gone (killed): the run is incomplete
        except PermissionError:
            pass  # alive, another user's
    return f"pid {pid} on {hostname}"


def _mark_running(run_dir: Path, pid: int) -> None:
    write_json_atomic(run_dir / RUNNING_FILE, {"pid": pid, "hostname": socket.gethostname(), "started_at": time.time()})


def _unmark_running(run_dir: Path) -> None:
    with contextlib.suppress(OSError):
        (run_dir / RUNNING_FILE).unlink()


def _results_lock(results_dir: Path) -> Any:
    """The lock that sweeps on one results folder take to check and claim a run (held for milliseconds)."""
    from filelock import FileLock

    results_dir.mkdir(parents=True, exist_ok=True)
    return FileLock(results_dir / LOCK_FILE)


def _taken(run_dir: Path) -> str | None:
    """:return: why another sweep owns the run (finished, or running), ``None`` when it is free to (re)start"""
    if (run_dir / SUMMARY_FILE).is_file():
        return "finished by another sweep"
    who = running_elsewhere(run_dir)
    return f"running in another sweep ({who})" if who is not None else None


def _claim(spec: RunSpec, results_dir: Path, pid: int) -> tuple[Path | None, str | None]:
    """
    Check again, under the results folder's lock, that no other sweep owns the run; then empty its folder and
    mark it as run by ``pid`` (this process, whose life covers the start of the run).

    :return: the fresh folder (``None`` when another sweep owns the run) and why it was left alone
    """
    with _results_lock(results_dir):
        taken = _taken(spec.run_dir(results_dir))
        if taken is not None:
            return None, taken
        run_dir = _fresh_run_dir(spec, results_dir)
        _mark_running(run_dir, pid)
    return run_dir, None


def find_reusable_runs(results_dir: str | os.PathLike[str]) -> dict[str, Path]:
    """
    :param results_dir: the results folder
    :return: the folders of its finished runs by training key (:meth:`RunSpec.training_key`); a run whose summary
        does not match its own spec (edited, or of an older schema) is left out
    """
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
    Whether a finished run is not ``spec``'s computation: its summary does not match its own spec (edited, or of
    an older schema), or its spec's training (the hyper-parameters in effect, a variant's applied to its
    entry's) differs from ``spec``'s. A variant that spells out what it sets stays fresh when the entry under
    it changes elsewhere.
    """
    try:
        summary = json.loads(summary_path.read_text())
        stored = RunSpec.from_dict(summary["spec"])
        return bool(summary.get("fingerprint") != stored.fingerprint() or stored.training_key() != spec.training_key())
    except (OSError, ValueError, KeyError, TypeError):
        return True


def plan_sweep(suite: Suite, results_dir: str | os.PathLike[str], reuse: bool = True) -> list[RunStatus]:
    """
    :param suite: the suite
    :param results_dir: the results folder
    :param reuse: look for finished runs that are the same computation as a run not done (``reusable``)
    :return: the status of each of the suite's runs, in order
    """
    reusable = find_reusable_runs(results_dir) if reuse else {}
    statuses = []
    for spec in suite.runs:
        run_dir = spec.run_dir(results_dir)
        summary_path = run_dir / SUMMARY_FILE
        if summary_path.is_file():
            statuses.append(RunStatus(spec, "done", _is_stale(summary_path, spec)))
        elif (run_dir / FAILED_FILE).is_file():
            statuses.append(RunStatus(spec, "failed"))
        elif running_elsewhere(run_dir) is not None:
            statuses.append(RunStatus(spec, "running"))
        elif run_dir.exists():
            statuses.append(RunStatus(spec, "incomplete"))
        else:
            statuses.append(RunStatus(spec, "new"))
        status = statuses[-1]
        source = reusable.get(spec.training_key())
        if status.state not in ("done", "running") and source is not None:
            status.reusable = source
    return statuses


def reuse_run(spec: RunSpec, source_dir: Path, results_dir: Path) -> Path | None:
    """
    Make ``spec``'s run folder a copy of ``source_dir``, a finished run of the same training key: every file, and
    its summary with this run's identity (``run_id``, ``suite``, ``label``, ``variant``, ``spec``,
    ``fingerprint``) and ``reused_from`` (the source's ``run_id`` and fingerprint). The measurements (returns,
    timing, versions, the sweep that ran it) are the source's.

    :param spec: the run
    :param source_dir: the finished run's folder
    :param results_dir: the results folder
    :return: the run's folder, ``None`` when another sweep owns the run (checked under the results folder's lock,
        held while the files are copied)
    """
    summary = json.loads((source_dir / SUMMARY_FILE).read_text())
    source_spec = RunSpec.from_dict(summary["spec"])
    if source_spec.training_key() != spec.training_key():
        raise ValueError(f"{source_dir} is not the same computation as {spec.run_id}")
    with _results_lock(results_dir):
        if _taken(spec.run_dir(results_dir)) is not None:
            return None
        run_dir = _fresh_run_dir(spec, results_dir)
        _copy_run(source_dir, run_dir, summary, spec)
    return run_dir


def _copy_run(source_dir: Path, run_dir: Path, summary: dict[str, Any], spec: RunSpec) -> None:
    """The files of ``source_dir`` into ``run_dir``, ``summary`` (the source's) made ``spec``'s and written last."""
    for item in sorted(source_dir.iterdir()):
        if item.name in (SUMMARY_FILE, FAILED_FILE, RUNNING_FILE):
            continue
        if item.is_dir():
            shutil.copytree(item, run_dir / item.name)
        else:
            shutil.copy2(item, run_dir / item.name)
    summary["reused_from"] = {
        "run_id": summary["run_id"],
        "fingerprint": summary["fingerprint"],
        "training_key": spec.training_key(),
    }
    summary.update(
        run_id=spec.run_id,
        suite=spec.suite,
        label=spec.label,
        variant=spec.variant,
        spec=spec.to_dict(),
        fingerprint=spec.fingerprint(),
    )
    config = summary.get("config", {})
    config.update(variant=spec.variant, variant_overrides=spec.overrides)
    write_json_atomic(run_dir / SUMMARY_FILE, summary)


def select_shard(runs: list[RunStatus], shard: str | None) -> list[RunStatus]:
    """
    :param runs: the suite's runs, in order
    :param shard: ``K/N``: keep runs ``K, K + N, K + 2N, ...`` (0-based), to spread a suite over N machines
    :return: the selected runs
    """
    if shard is None:
        return runs
    try:
        index_text, count_text = shard.split("/")
        index, count = int(index_text), int(count_text)
        ok = 0 <= index < count
    except ValueError:
        ok = False
    if not ok:
        raise ConfigError(f"--shard must be K/N with 0 <= K < N, got {shard!r}")
    return [run for position, run in enumerate(runs) if position % count == index]


def format_duration(seconds: float | None) -> str:
    """
    :param seconds: a duration
    :return: ``H:MM:SS`` (``?`` for ``None``)
    """
    if seconds is None or not math.isfinite(seconds):
        return "?"
    seconds = round(max(seconds, 0.0))
    return f"{seconds // 3600}:{seconds % 3600 // 60:02d}:{seconds % 60:02d}"


@dataclass
class SweepProgress:
    """
    Progress of a sweep on a text stream: one line per started / finished / failed run and, every ``interval``
    seconds, a status line ``done / running / failed / pending`` with the elapsed time and an ETA (the mean
    duration of the runs finished so far, spread over the ``jobs`` slots, minus what the running ones have done).

    :param name: the suite
    :param total: runs to do in this sweep
    :param skipped: runs already done
    :param reused: runs copied from a finished run of the same computation
    :param jobs: concurrent runs
    :param stream: where to write (default: stderr)
    :param interval: seconds between status lines when nothing happens
    """

    name: str
    total: int
    skipped: int = 0
    reused: int = 0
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
        """Runs not started yet."""
        return self.total - self.done - self.failed - len(self.running)

    def eta(self) -> float | None:
        """:return: estimated seconds until the sweep ends (``None`` before the first run ends)"""
        if not self.durations:
            return None
        mean = sum(self.durations) / len(self.durations)
        now = time.monotonic()
        left = self.pending * mean + sum(max(mean - (now - start), 0.0) for start in self.running.values())
        return left / max(1, min(self.jobs, self.pending + len(self.running)))

    def status_line(self) -> str:
        """:return: the status line"""
        elapsed = time.monotonic() - self.start_time
        return (
            f"[{self.name}] {self.done}/{self.total} done, {len(self.running)} running, {self.failed} failed, "
            f"{self.pending} pending ({self.skipped} done before) | elapsed {format_duration(elapsed)} "
            f"| ETA {format_duration(self.eta())}"
        )

    def write(self, text: str) -> None:
        """:param text: a line for the display"""
        stream = self.stream if self.stream is not None else sys.stderr
        print(text, file=stream, flush=True)
        self.last_line = time.monotonic()

    def begin(self) -> None:
        """Announce the sweep."""
        self.write(self.status_line())

    def started(self, run_id: str) -> None:
        """:param run_id: a run that started"""
        self.running[run_id] = time.monotonic()
        self.write(f"  start  {run_id}")

    def finished(self, run_id: str, ok: bool, detail: str = "") -> None:
        """
        :param run_id: a run that ended
        :param ok: whether it is done (else failed)
        :param detail: shown after the run's id
        """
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
        """
        :param run_id: a run of this sweep that another sweep started or finished since this one was planned
        :param why: what the other sweep does with it
        """
        self.total -= 1
        self.skipped += 1
        self.write(f"  busy   {run_id}: {why} since this sweep was planned; left alone")

    def tick(self) -> None:
        """Write the status line if nothing was written for ``interval`` seconds."""
        if time.monotonic() - self.last_line >= self.interval:
            self.write(self.status_line())


def _outcome(run_dir: Path) -> tuple[bool, str]:
    """
    :param run_dir: a run's folder after its process ended
    :return: whether it is done, and a detail for the progress display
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
    return False, ""


@contextlib.contextmanager
def _child_environment() -> Iterator[None]:
    """Set :data:`SINGLE_THREAD_ENV` while a child process is started (it inherits ``os.environ``)."""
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


def _fresh_run_dir(spec: RunSpec, results_dir: Path) -> Path:
    run_dir = spec.run_dir(results_dir)
    if run_dir.exists():
        shutil.rmtree(run_dir)
    run_dir.mkdir(parents=True)
    return run_dir


def _run_local(runs: list[RunSpec], results_dir: Path, jobs: int, progress: SweepProgress, sweep: dict[str, Any]) -> None:
    """
    Run each spec in its own process, at most ``jobs`` at a time.
    """
    from sb3_trpo_replay.benchmark.runner import child_main

    context = multiprocessing.get_context("spawn")
    pending = deque(runs)
    running: dict[int, tuple[Any, RunSpec, Path]] = {}
    try:
        while pending or running:
            while pending and len(running) < jobs:
                spec = pending.popleft()
                claimed, taken = _claim(spec, results_dir, os.getpid())
                if claimed is None:
                    progress.left_alone(spec.run_id, str(taken))
                    continue
                run_dir = claimed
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
                ok, detail = _outcome(run_dir)
                if not ok and not (run_dir / FAILED_FILE).is_file():
                    # Killed (out of memory, signal) before it could write anything
                    error = f"the run's process ended with exit code {process.exitcode} without a result"
                    write_failure(spec, run_dir, error, None)
                    detail = error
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


def _ray_task(spec_data: dict[str, Any], sweep: dict[str, Any]) -> dict[str, bytes]:
    """
    A run as a Ray task: work in a temporary folder of the node, return the files.

    :param spec_data: :meth:`RunSpec.to_dict`
    :param sweep: facts about the sweep
    :return: the run's files by path relative to its folder
    """
    import torch as th

    from sb3_trpo_replay.benchmark.runner import run_and_record

    th.set_num_threads(1)
    spec = RunSpec.from_dict(spec_data)
    with tempfile.TemporaryDirectory(prefix="sb3-trpo-replay-benchmark-") as tmp:
        run_dir = Path(tmp) / "run"
        run_and_record(spec, run_dir, sweep, file_descriptors=False)
        return {str(path.relative_to(run_dir)): path.read_bytes() for path in sorted(run_dir.rglob("*")) if path.is_file()}


def _write_ray_files(spec: RunSpec, results_dir: Path, files: dict[str, bytes]) -> Path:
    """Write a Ray task's files into the run's folder, ``summary.json`` last and atomically."""
    run_dir = spec.run_dir(results_dir)
    summary = files.pop(SUMMARY_FILE, None)
    for relative, content in files.items():
        path = run_dir / relative
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_bytes(content)
    if summary is not None:
        write_json_atomic(run_dir / SUMMARY_FILE, json.loads(summary))
    return run_dir


def _run_ray(
    runs: list[RunSpec],
    results_dir: Path,
    jobs: int | None,
    progress: SweepProgress,
    sweep: dict[str, Any],
    address: str | None,
) -> None:
    """
    Run each spec as a Ray task (``num_cpus=1``, ``max_calls=1``: a fresh worker process per run, so that its
    peak memory is its own; no retries: a crash is reported). At most ``jobs`` tasks are submitted at a time
    (all of them when ``None``: Ray queues them by free CPUs).
    """
    try:
        import ray
    except ImportError as e:
        raise ConfigError("the ray backend needs Ray: pip install 'sb3-trpo-replay[dist]'") from e

    started_here = not ray.is_initialized()
    if started_here:
        ray.init(
            address=address,
            runtime_env={"env_vars": dict(SINGLE_THREAD_ENV)},
            include_dashboard=False,
            log_to_driver=False,
            configure_logging=False,
        )
    if jobs is None:
        progress.jobs = max(1, int(ray.cluster_resources().get("CPU", 1)))
    remote = ray.remote(num_cpus=1, max_calls=1, max_retries=0)(_ray_task)
    pending = deque(runs)
    in_flight: dict[Any, RunSpec] = {}
    limit = jobs if jobs is not None else len(runs)
    try:
        while pending or in_flight:
            while pending and len(in_flight) < limit:
                spec = pending.popleft()
                claimed, taken = _claim(spec, results_dir, os.getpid())  # this driver writes its files
                if claimed is None:
                    progress.left_alone(spec.run_id, str(taken))
                    continue
                in_flight[remote.remote(spec.to_dict(), sweep)] = spec
                progress.started(spec.run_id)
            ready, _ = ray.wait(list(in_flight), num_returns=1, timeout=min(progress.interval, 5.0))
            for ref in ready:
                spec = in_flight.pop(ref)
                run_dir = spec.run_dir(results_dir)
                try:
                    _write_ray_files(spec, results_dir, ray.get(ref))
                    ok, detail = _outcome(run_dir)
                    if not ok and not (run_dir / FAILED_FILE).is_file():
                        detail = "the Ray task returned no result"
                        write_failure(spec, run_dir, detail, None)
                except Exception as e:  # the task's worker died, the node was lost, ...
                    detail = f"{type(e).__name__}: {e}"
                    write_failure(spec, run_dir, f"Ray task failed: {detail}", traceback.format_exc())
                    ok = False
                _unmark_running(run_dir)
                progress.finished(spec.run_id, ok, detail.splitlines()[0] if detail else "")
            progress.tick()
    finally:
        for ref, spec in in_flight.items():
            with contextlib.suppress(Exception):
                ray.cancel(ref, force=True)
            _unmark_running(spec.run_dir(results_dir))
        if started_here:
            ray.shutdown()


def run_sweep(
    suite: Suite,
    results_dir: str | os.PathLike[str],
    jobs: int | None = 1,
    backend: str = "local",
    address: str | None = None,
    shard: str | None = None,
    stream: TextIO | None = None,
    progress_interval: float = 60.0,
    reuse: bool = True,
) -> SweepProgress:
    """
    Run the suite's runs that are not done yet.

    :param suite: the suite
    :param results_dir: the results folder
    :param jobs: concurrent runs (``None`` with the ray backend: as many as the cluster has CPUs)
    :param backend: ``local`` or ``ray``
    :param address: the Ray cluster's address (ray backend; ``None``: start a local Ray instance)
    :param shard: ``K/N``: only this share of the suite (see :func:`select_shard`)
    :param stream: where the progress goes (default: stderr)
    :param progress_interval: seconds between status lines
    :param reuse: copy a run not done from a finished run of the same computation (see :func:`reuse_run`)
    :return: the sweep's final progress (``failures`` lists the runs that crashed)
    """
    if backend not in ("local", "ray"):
        raise ConfigError(f"unknown backend {backend!r} (local or ray)")
    if jobs is not None and jobs < 1:
        raise ConfigError(f"--jobs must be at least 1, got {jobs}")
    if backend == "local" and jobs is None:
        jobs = 1
    results_dir = Path(results_dir)
    statuses = select_shard(plan_sweep(suite, results_dir, reuse=reuse), shard)
    if reuse:
        mark_twins(statuses)
    _copy_reusable(statuses, results_dir)
    todo = [status.spec for status in statuses if status.state not in ("done", "reused", "running") and status.twin_of is None]
    progress = _announce(suite, statuses, results_dir, len(todo), jobs or max(1, len(todo)), stream, progress_interval)
    if not todo:
        return progress
    results_dir.mkdir(parents=True, exist_ok=True)
    sweep = {
        "backend": backend,
        "jobs": jobs,
        "address": address,
        "suite": suite.name,
        "shard": shard,
        "command": " ".join(getattr(sys, "orig_argv", sys.argv)),
    }
    if backend == "local":
        assert jobs is not None
        _run_local(todo, results_dir, jobs, progress, sweep)
    else:
        _run_ray(todo, results_dir, jobs, progress, sweep, address)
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


def _announce(
    suite: Suite,
    statuses: list[RunStatus],
    results_dir: Path,
    n_todo: int,
    jobs: int,
    stream: TextIO | None,
    interval: float,
) -> SweepProgress:
    """
    The sweep's progress display, after a line for each run that is stale, reused, busy in another sweep or a twin.

    :return: the progress of the ``n_todo`` runs to train
    """
    twins = [status for status in statuses if status.twin_of is not None]
    busy = [status for status in statuses if status.state == "running"]
    reused = [status for status in statuses if status.state == "reused"]
    stale = [status.spec.run_id for status in statuses if status.stale]
    progress = SweepProgress(
        name=suite.name,
        total=n_todo,
        skipped=len(statuses) - n_todo - len(reused) - len(twins) - len(busy),
        reused=len(reused),
        jobs=jobs,
        stream=stream,
        interval=interval,
    )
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
    progress.begin()
    return progress


def _copy_twins(twins: list[RunStatus], suite: Suite, results_dir: Path, progress: SweepProgress) -> None:
    """Copy each twin from its run, now done; a twin of a failed run is reported as failed (not run)."""
    specs = {spec.run_id: spec for spec in suite.runs}
    for status in twins:
        assert status.twin_of is not None
        source = specs[status.twin_of].run_dir(results_dir)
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
