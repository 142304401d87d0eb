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
    run_dir.mkdir(parents=True, exist_ok=True)
    summary = {"started_at": started_at, "versions": {"platform": platform}, **extra}
    (run_dir / "summary.json").write_text(json.dumps(summary))


def _stamps(worktree: Path, *stamps: tuple[float, dict]) -> None:
    (worktree / R / "machines.jsonl").write_text("".join(json.dumps({"at": at, **cpu}) + "\n" for at, cpu in stamps))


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
    assert "left" in _collect(monkeypatch, capsys, worktree)
    _stamps(worktree, (100.5, INTEL))
    _finish(runs[1].run_dir(worktree / R), 101)
    assert "left" in _collect(monkeypatch, capsys, worktree)  # runs[0] started at 100
    # --mixed copies it, each run with what is known of its machine
    _stamps(worktree, (50, INTEL), (102.5, AMD))
    assert "4 finished run(s) copied" in _collect(monkeypatch, capsys, worktree, "--mixed")
    assert [_machine(run)["model name"] for run in runs] == ["Intel A", "Intel A", "Intel A", "AMD B"]


def test_an_unfinished_group_is_left_in_the_worktree(folders, monkeypatch, capsys):
    worktree = folders
    runs = _group("paper8", "Walker2d-v5", 11)
    for i, run in enumerate(runs[:3]):
        _finish(run.run_dir(worktree / R), 100 + i)
    _finish(runs[3].run_dir(worktree / R), 103)
    (runs[3].run_dir(worktree / R) / "RUNNING.json").write_text("{}")
    _stamps(worktree, (50, INTEL))
    assert "0 finished run(s) copied" in _collect(monkeypatch, capsys, worktree)


def test_a_reused_run_keeps_its_sources_machine(folders, monkeypatch, capsys):
    worktree = folders
    _stamps(worktree, (50, INTEL))
    hopper = _group("components", "Hopper-v5", 11)
    walker = _group("components", "Walker2d-v5", 11)
    source = "paper8/trpo_replay/Hopper-v5/seed_11"
    (R / source).mkdir(parents=True)
    (R / source / "machine.json").write_text(json.dumps(INTEL))  # committed, with its machine
    for runs, reused in ((hopper, source), (walker, "tuning/x/Walker2d-v5/seed_11")):
        for i, run in enumerate(runs):
            extra = {"reused_from": {"run_id": reused}} if run.label == "trpo_replay" else {}
            _finish(run.run_dir(worktree / R), 1 if extra else 100 + i, **extra)
    out = _collect(monkeypatch, capsys, worktree)
    assert "components Walker2d-v5 seed 11 left" in out and "4 finished run(s) copied" in out
    assert _machine(hopper[0]) == {**INTEL, "reused_from": source}
    # the Walker2d source, run before the stamps, is unknown; trained in the worktree after a stamp, it is known
    _finish(worktree / R / "tuning/x/Walker2d-v5/seed_11", 60)
    assert "4 finished run(s) copied" in _collect(monkeypatch, capsys, worktree)
    assert _machine(walker[0]) == {**INTEL, "reused_from": "tuning/x/Walker2d-v5/seed_11"}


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
    assert "paper8 Humanoid-v5 seed 10 left" in out and "3 finished run(s) copied" in out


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
