"""docs/benchmarks/paper8/collect.py: the finished (task, seed) groups of the evaluation it copies, each run's machine."""

from __future__ import annotations

import importlib.util
import json
import sys
from pathlib import Path

import pytest

from sb3_trpo_replay.benchmark.suites import load_suite

ROOT = Path(__file__).resolve().parents[1]
SPEC = importlib.util.spec_from_file_location("paper8_collect", ROOT / "docs/benchmarks/paper8/collect.py")
assert SPEC is not None and SPEC.loader is not None
collect = importlib.util.module_from_spec(SPEC)
SPEC.loader.exec_module(collect)

R = Path("docs/benchmarks/results")
PLATFORM = "Linux-X"
INTEL = {"cpu family": "6", "model": "106", "model name": "Intel A", "avx512f": "True", "platform": PLATFORM}
AMD = {**INTEL, "cpu family": "25", "model name": "AMD B"}
T0 = collect.EVAL_COMMIT_TIME


@pytest.fixture
def folders(tmp_path, monkeypatch):
    here, worktree = tmp_path / "here", tmp_path / "wt"
    (here / R).mkdir(parents=True)
    (worktree / R).mkdir(parents=True)
    monkeypatch.chdir(here)  # collect.py works in this checkout's results folder
    return worktree


def _group(suite: str, env_id: str, seed: int) -> list:
    return [run for run in load_suite(suite).runs if run.env_id == env_id and run.seed == seed]


def _finish(run_dir: Path, started_at: float, platform: str = PLATFORM, **extra) -> None:
    """A finished run of the tag (its times are offsets from the tag's commit time: the stamps use the same)."""
    run_dir.mkdir(parents=True, exist_ok=True)
    versions = {"platform": platform, "git_commit": collect.EVAL_COMMIT, "git_dirty": False, "git_tags": ["eval-1"]}
    summary = {"started_at": T0 + started_at, "versions": versions, "num_timesteps": 10, "n_timesteps": 10, **extra}
    (run_dir / "summary.json").write_text(json.dumps(summary))


def _stamps(worktree: Path, *stamps: tuple[float, dict]) -> None:
    (worktree / R / "machines.jsonl").write_text("".join(json.dumps({"at": T0 + at, **cpu}) + "\n" for at, cpu in stamps))


def _collect(monkeypatch, capsys, worktree: Path, *args: str) -> str:
    monkeypatch.setattr(sys, "argv", ["collect.py", str(worktree), *args])
    collect.main()
    return capsys.readouterr().out


def _machine(run) -> dict | None:
    path = run.run_dir(R) / "machine.json"
    return json.loads(path.read_text()) if path.is_file() else None


def test_a_group_trained_after_one_stamp_is_copied_with_its_machine(folders, monkeypatch, capsys):
    worktree = folders
    runs = _group("paper8", "Hopper-v5", 11)
    for i, run in enumerate(runs):
        _finish(run.run_dir(worktree / R), 100 + i)
    _stamps(worktree, (50, INTEL))
    assert "4 finished run(s) copied" in _collect(monkeypatch, capsys, worktree)
    assert all(_machine(run) == INTEL for run in runs)


def test_a_group_on_two_machines_or_an_unknown_one_is_left_unless_mixed(folders, monkeypatch, capsys):
    worktree = folders
    runs = _group("paper8", "HalfCheetah-v5", 11)
    for i, run in enumerate(runs):
        _finish(run.run_dir(worktree / R), 100 + i)
    _stamps(worktree, (50, INTEL), (102.5, AMD))  # the last run started after the AMD stamp
    assert "left: its runs' CPUs differ or are unknown (AMD B, Intel A" in _collect(monkeypatch, capsys, worktree)
    assert _machine(runs[0]) is None
    # a platform other than the stamp's, or a run started before any stamp: unknown
    _stamps(worktree, (50, INTEL))
    _finish(runs[1].run_dir(worktree / R), 101, platform="Linux-Y")
    assert "left: its runs' CPUs differ or are unknown (Intel A, unknown;" in _collect(monkeypatch, capsys, worktree)
    _stamps(worktree, (100.5, INTEL))
    _finish(runs[1].run_dir(worktree / R), 101)
    out = _collect(monkeypatch, capsys, worktree)  # runs[0] started at 100, before the only stamp
    assert "left: its runs' CPUs differ or are unknown (Intel A, unknown;" in out
    # --mixed GROUP copies that group only, each run with what is known of its machine, and says so
    _stamps(worktree, (50, INTEL), (102.5, AMD))
    assert "0 finished run(s) copied" in _collect(monkeypatch, capsys, worktree, "--mixed", "paper8/HalfCheetah-v5/10")
    assert "4 finished run(s) copied" in _collect(monkeypatch, capsys, worktree, "--mixed", "paper8/HalfCheetah-v5/11")
    assert [_machine(run)["model name"] for run in runs] == ["Intel A", "Intel A", "Intel A", "AMD B"]
    assert {_machine(run)["mixed"] for run in runs} == {"copied with --mixed (machines.txt)"}


def test_an_unfinished_group_is_left_in_the_worktree(folders, monkeypatch, capsys):
    worktree = folders
    runs = _group("paper8", "Walker2d-v5", 11)
    for i, run in enumerate(runs[:3]):
        _finish(run.run_dir(worktree / R), 100 + i)
    _finish(runs[3].run_dir(worktree / R), 103)
    (runs[3].run_dir(worktree / R) / "RUNNING.json").write_text("{}")
    _stamps(worktree, (50, INTEL))
    assert "0 finished run(s) copied" in _collect(monkeypatch, capsys, worktree)


def test_a_copied_run_is_never_collected(folders, monkeypatch, capsys):
    worktree = folders
    _stamps(worktree, (50, INTEL))
    runs = _group("components", "Hopper-v5", 11)
    for i, run in enumerate(runs):
        extra = {"reused_from": {"run_id": "paper8/trpo_replay/Hopper-v5/seed_11"}} if run.label == "trpo_replay" else {}
        _finish(run.run_dir(worktree / R), 100 + i, **extra)
    out = _collect(monkeypatch, capsys, worktree, "--mixed", "components/Hopper-v5/11")
    assert "is a copy (reused_from); the plan trains every run" in out and "0 finished run(s) copied" in out


def test_a_run_is_copied_whole_or_not_at_all(folders, monkeypatch, capsys):
    worktree = folders
    _stamps(worktree, (50, INTEL))
    runs = _group("paper8", "Ant-v5", 11)
    for i, run in enumerate(runs):
        _finish(run.run_dir(worktree / R), 100 + i)
        (run.run_dir(worktree / R) / "model.zip").write_text("x")
    real_copytree = collect.shutil.copytree

    def interrupted(source, target, **kwargs):  # the session ends during the second copy
        if "trpo_replay-seg1" in str(source):
            raise KeyboardInterrupt
        return real_copytree(source, target, **kwargs)

    monkeypatch.setattr(collect.shutil, "copytree", interrupted)
    with pytest.raises(KeyboardInterrupt):
        _collect(monkeypatch, capsys, worktree)
    assert _machine(runs[0]) == INTEL and not (runs[0].run_dir(R) / "model.zip").exists()
    assert not runs[1].run_dir(R).exists()  # nothing of the interrupted copy under its name
    monkeypatch.setattr(collect.shutil, "copytree", real_copytree)
    assert "3 finished run(s) copied" in _collect(monkeypatch, capsys, worktree)  # the rest, next time


def test_committed_runs_of_a_group_count_with_their_machine_json(folders, monkeypatch, capsys):
    worktree = folders
    _stamps(worktree, (50, INTEL))
    for env_id, committed_machine in (("Ant-v5", INTEL), ("Humanoid-v5", None)):
        runs = _group("paper8", env_id, 10)
        for i, run in enumerate(runs):
            _finish(run.run_dir(worktree / R), 100 + i)
        _finish(run_dir := runs[0].run_dir(R), 1)
        if committed_machine is not None:
            (run_dir / "machine.json").write_text(json.dumps(committed_machine))
    out = _collect(monkeypatch, capsys, worktree)
    assert "paper8/Humanoid-v5/10 left" in out and "3 finished run(s) copied" in out


def test_stamps_out_of_time_order_stop_the_collection(folders, monkeypatch, capsys):
    worktree = folders
    _stamps(worktree, (50, INTEL), (40, INTEL))
    with pytest.raises(SystemExit, match="not in time order"):
        _collect(monkeypatch, capsys, worktree)


def test_start_clears_stale_markers_copies_the_committed_runs_and_stamps(folders, monkeypatch, capsys):
    worktree = folders
    committed = _group("paper8", "Hopper-v5", 10)[0]
    _finish(committed.run_dir(R), 1)
    partial = committed.run_dir(worktree / R)
    partial.mkdir(parents=True)
    (partial / "progress.csv").write_text("partial")
    (partial / "RUNNING.json").write_text(json.dumps({"pid": 2**22 + 1, "hostname": "vm", "started_at": 1}))  # no such pid
    _collect(monkeypatch, capsys, worktree, "--start")
    assert (partial / "summary.json").is_file() and not (partial / "progress.csv").exists()
    assert not (partial / "RUNNING.json").exists()
    (stamp,) = collect.read_stamps(worktree / R / "machines.jsonl")
    assert set(collect.CPU_KEYS) <= set(stamp) and stamp["platform"]
    # a marker of a process that works in the worktree: a sweep runs there, nothing is touched
    marker = worktree / R / "paper8/ppo/Hopper-v5/seed_10/RUNNING.json"
    marker.parent.mkdir(parents=True)
    marker.write_text(json.dumps({"pid": 12345, "hostname": "vm", "started_at": 1}))
    monkeypatch.setattr(collect, "runs_here", lambda pid, where: pid == 12345)
    with pytest.raises(SystemExit, match="is running"):
        _collect(monkeypatch, capsys, worktree, "--start")
    assert marker.is_file()


def test_start_moves_aside_the_finished_runs_of_another_machine_in_a_group_still_to_run(folders, monkeypatch, capsys):
    worktree = folders
    monkeypatch.setattr(collect, "cpu", lambda: AMD)  # this session's machine
    _stamps(worktree, (50, INTEL))
    cut = _group("paper8", "Hopper-v5", 12)  # two runs finished on the Intel, two cut off by the end of its session
    for i, run in enumerate(cut[:2]):
        _finish(run.run_dir(worktree / R), 100 + i)
    whole = _group("paper8", "Walker2d-v5", 12)  # all finished on the Intel, not collected yet: left to collect
    for i, run in enumerate(whole):
        _finish(run.run_dir(worktree / R), 100 + i)
    ours = _group("paper8", "Ant-v5", 12)  # one finished on this kind of machine: kept
    _stamps(worktree, (50, INTEL), (200, AMD))
    _finish(ours[0].run_dir(worktree / R), 300)
    out = _collect(monkeypatch, capsys, worktree, "--start")
    assert "2 run(s) of another machine moved aside" in out
    assert not any(run.run_dir(worktree / R).exists() for run in cut[:2])
    assert len(list((worktree / R / "_superseded").glob("*/paper8/*/Hopper-v5/seed_12/summary.json"))) == 2
    assert all((run.run_dir(worktree / R) / "summary.json").is_file() for run in (*whole, ours[0]))
    assert collect.read_stamps(worktree / R / "machines.jsonl")[-1]["model name"] == "AMD B"
    # --stamp only stamps
    _collect(monkeypatch, capsys, worktree, "--stamp")
    assert len(collect.read_stamps(worktree / R / "machines.jsonl")) == 4


def test_start_ignores_its_own_process_in_a_stale_marker(folders, monkeypatch, capsys):
    worktree = folders
    marker = worktree / R / "paper8/ppo/Hopper-v5/seed_10/RUNNING.json"
    marker.parent.mkdir(parents=True)
    marker.write_text(json.dumps({"pid": collect.os.getpid(), "hostname": "vm", "started_at": 1}))
    _collect(monkeypatch, capsys, worktree, "--start")  # this process names the worktree on its command line
    assert not marker.exists()


def test_a_run_not_of_the_tag_is_never_collected(folders, monkeypatch, capsys):
    worktree = folders
    _stamps(worktree, (50, INTEL))
    for seed, extra in ((10, {"num_timesteps": 5}), (11, {}), (12, {"versions": {"platform": PLATFORM}})):
        for i, run in enumerate(_group("paper8", "Reacher-v5", seed)):
            started = -1 if seed == 11 and i == 0 else 100 + i  # seed 11: one run started before the tag's commit
            _finish(run.run_dir(worktree / R), started, **(extra if i == 0 else {}))
    out = _collect(monkeypatch, capsys, worktree)
    assert out.count("is not a run of the tag") == 3 and "0 finished run(s) copied" in out


def test_the_tags_commit_is_the_one_git_records():
    import subprocess

    found = subprocess.run(["git", "-C", str(ROOT), "log", "-1", "--format=%H %ct", collect.EVAL_COMMIT], capture_output=True)
    if found.returncode == 0:  # (a checkout without the history has nothing to compare)
        assert found.stdout.decode().split() == [collect.EVAL_COMMIT, str(collect.EVAL_COMMIT_TIME)]
