"""docs/benchmarks/paper8/fit.py: the evaluation's (task, seed) groups that fit in what is left of a session."""

from __future__ import annotations

import importlib.util
import json
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
SPEC = importlib.util.spec_from_file_location("paper8_fit", ROOT / "docs/benchmarks/paper8/fit.py")
assert SPEC is not None and SPEC.loader is not None
fit = importlib.util.module_from_spec(SPEC)
sys.modules[SPEC.name] = fit  # (its dataclass looks its module up)
SPEC.loader.exec_module(fit)

LISTING = """\
done       paper8/trpo_replay/Hopper-v5/seed_11 (1000000 steps)
new        paper8/ppo/Hopper-v5/seed_11 (1000000 steps)
running    paper8/trpo_replay/Humanoid-v5/seed_11 (1000000 steps)
new        paper8/ppo/Humanoid-v5/seed_11 (1000000 steps)
new        paper8/trpo_replay/Reacher-v5/seed_11 (1000000 steps)
new        paper8/ppo/Reacher-v5/seed_11 (1000000 steps)
new        components/trpo_replay/Hopper-v5/seed_10 (1000000 steps) (reusable: the same computation as x)
new        components/trpo_replay-seg5/Hopper-v5/seed_10 (1000000 steps)
new        barrier/trpo_replay/Hopper-v5/seed_101 (300000 steps)
6 runs, 1 done, 0 to copy, 5 to run, in docs/benchmarks/results/paper8
"""


def test_the_dry_run_listing_is_parsed_in_order():
    runs = fit.parse_dry_run(LISTING)
    assert [(r.suite, r.label, r.env_id, r.seed, r.steps, r.status) for r in runs[:3]] == [
        ("paper8", "trpo_replay", "Hopper-v5", 11, 1_000_000, "done"),
        ("paper8", "ppo", "Hopper-v5", 11, 1_000_000, "new"),
        ("paper8", "trpo_replay", "Humanoid-v5", 11, 1_000_000, "running"),
    ]
    assert [r.reusable for r in runs[6:8]] == [True, False]
    assert len(runs) == 9


def test_makespan_packs_runs_on_the_first_free_slot():
    assert fit.makespan([], 2) == 0.0
    assert fit.makespan([45, 37, 31, 24], 2) == 69  # 45 | 37+31=68, then 24 on the slot free at 45
    assert fit.makespan([10, 10, 10], 1) == 30


def test_estimates_come_from_committed_runs_else_the_algorithms_or_the_slowest_label_on_the_task(tmp_path):
    for label, seed, seconds in (("ppo", 10, 3000), ("ppo", 11, 3600), ("trpo", 10, 1200)):
        run_dir = tmp_path / "paper8" / label / "Hopper-v5" / f"seed_{seed}"
        run_dir.mkdir(parents=True)
        summary = {"label": label, "env_id": "Hopper-v5", "num_timesteps": 1_000_000, "timing": {"wall_time_s": seconds}}
        (run_dir / "summary.json").write_text(json.dumps(summary))
    reused = tmp_path / "paper8" / "trpo" / "Hopper-v5" / "seed_11"
    reused.mkdir(parents=True)
    reused_summary = {"label": "trpo", "env_id": "Hopper-v5", "num_timesteps": 1_000_000, "reused_from": {"run_id": "x"}}
    (reused / "summary.json").write_text(json.dumps({**reused_summary, "timing": {"wall_time_s": 1}}))
    known = fit.committed_minutes(tmp_path)
    assert known == {("paper8", "ppo", "Hopper-v5"): 55.0, ("paper8", "trpo", "Hopper-v5"): 20.0}
    runs = fit.parse_dry_run(LISTING)
    assert fit.estimate(runs[1], known, 60.0) == 55.0  # paper8 ppo on Hopper: the median
    assert fit.estimate(runs[7], known, 60.0) == 55.0  # components seg5 on Hopper: the slowest label there
    with_algorithm = {**known, ("paper8", "trpo_replay", "Hopper-v5"): 10.0, ("paper8", "trpo_replay-seg1", "Hopper-v5"): 8.0}
    assert fit.estimate(runs[7], with_algorithm, 60.0) == 15.0  # now 1.5 times its algorithm's slowest label there
    assert fit.estimate(runs[6], known, 60.0) == 0.0  # reused
    assert fit.estimate(runs[4], known, 60.0) == 60.0  # Reacher: no committed run
    assert fit.estimate(runs[8], known, 60.0) == 55.0 * 0.3  # scaled by the budget


def test_estimates_prefer_this_cpus_runs_and_scale_the_others_by_its_speed(tmp_path):
    fast, slow = {"cpu family": "26", "model": "2", "model name": "AMD EPYC", "avx512f": "True"}, {"model name": "Xeon"}
    runs = (("ppo", 10, 6000, slow), ("ppo", 11, 3000, fast), ("trpo", 10, 1800, slow), ("trpo_replay", 10, 2400, None))
    for label, seed, seconds, machine in runs:
        run_dir = tmp_path / "paper8" / label / "Hopper-v5" / f"seed_{seed}"
        run_dir.mkdir(parents=True)
        summary = {"label": label, "env_id": "Hopper-v5", "num_timesteps": 1_000_000, "timing": {"wall_time_s": seconds}}
        (run_dir / "summary.json").write_text(json.dumps(summary))
        if machine is not None:
            (run_dir / "machine.json").write_text(json.dumps({**machine, "platform": "Linux"}))
    known, speed = fit.known_minutes(tmp_path, {**fast, "platform": "another kernel"})
    assert speed == 0.5  # PPO: 50 minutes here, 100 elsewhere
    assert known == {
        ("paper8", "ppo", "Hopper-v5"): 50.0,  # measured here
        ("paper8", "trpo", "Hopper-v5"): 15.0,  # 30 elsewhere, at this CPU's speed
        ("paper8", "trpo_replay", "Hopper-v5"): 20.0,  # a run without machine.json counts as elsewhere
    }
    assert fit.known_minutes(tmp_path, {"model name": "never seen"})[1] == 1.0


def test_whole_groups_first_fit_and_a_later_suite_only_after_the_earlier_one():
    runs = fit.parse_dry_run(LISTING)
    minutes = {"Hopper-v5": 50.0, "Humanoid-v5": 100.0, "Reacher-v5": 20.0}
    lengths = {run: 0.0 if run.reusable else minutes[run.env_id] * run.steps / 1e6 for run in runs}
    # 34 minutes: Hopper's ppo (50) and Humanoid's two runs (100 | 100) do not fit, Reacher's (20 | 20) does;
    # barrier's Hopper run (15 minutes) would fill the time left, but 20 + 15 > 34
    chosen = fit.choose(runs, lengths, 34, jobs=2, margin=1.0)
    assert [(r.label, r.env_id) for r in chosen] == [("trpo_replay", "Reacher-v5"), ("ppo", "Reacher-v5")]
    # 45 minutes: the same, and barrier's run after them, in the time no paper8 group fits; components waits
    chosen = fit.choose(runs, lengths, 45, jobs=2, margin=1.0)
    assert [(r.suite, r.env_id) for r in chosen] == [("paper8", "Reacher-v5")] * 2 + [("barrier", "Hopper-v5")]
    # 60 minutes: Reacher beside Hopper in one command (50 | 20+20); components waits for Humanoid, and barrier's
    # run does not fit after them
    chosen = fit.choose(runs, lengths, 60, jobs=2, margin=1.0)
    assert {r.env_id for r in chosen} == {"Hopper-v5", "Reacher-v5"} and {r.suite for r in chosen} == {"paper8"}
    assert fit.plan_length(chosen, lengths, 2) == 50
    # the margin scales the estimate: 50 * 1.3 > 60, and barrier's run fills the time after Reacher's: 35 * 1.3 <= 60
    chosen = fit.choose(runs, lengths, 60, jobs=2, margin=1.3)
    assert {(r.suite, r.env_id) for r in chosen} == {("paper8", "Reacher-v5"), ("barrier", "Hopper-v5")}
    # once all of paper8 is taken, components' groups come next, then barrier's (each command one suite and seed)
    chosen = fit.choose(runs, lengths, 1000, jobs=2, margin=1.0)
    assert [r.suite for r in chosen][-3:] == ["components", "components", "barrier"]
    assert [(suite, seed, env_ids) for suite, seed, env_ids, _ in fit.commands(chosen)] == [
        ("paper8", 11, ["Hopper-v5", "Humanoid-v5", "Reacher-v5"]),
        ("components", 10, ["Hopper-v5"]),
        ("barrier", 101, ["Hopper-v5"]),
    ]
    assert fit.command_line("paper8", 11, ["Hopper-v5", "Reacher-v5"], 2)[-8:] == [
        "Hopper-v5", "Reacher-v5", "--seeds", "11", "--jobs", "2", "--results", "docs/benchmarks/results",
    ]  # fmt: skip
    # barrier's trpo_replay is trained from the tag, not copied from the tuning run made before it
    assert fit.command_line("barrier", 101, ["Hopper-v5"], 2)[-2:] == ["docs/benchmarks/results", "--no-reuse"]


def test_run_takes_the_first_command_then_plans_again_until_nothing_fits(monkeypatch, tmp_path, capsys):
    state = {"done": set()}
    listing = [line for line in LISTING.splitlines() if "running" not in line and "seed_" in line]

    def dry_run(worktree):
        lines = [line.replace("new ", "done", 1) if line.split()[1] in state["done"] else line for line in listing]
        return fit.parse_dry_run("\n".join(lines))

    ran = []
    stamps = []

    def run(command, cwd, check):
        suite, seed, envs = command[6], command[command.index("--seeds") + 1], command[8 : command.index("--seeds")]
        ran.append((suite, seed, envs))
        state["done"] |= {line.split()[1] for line in listing if line.split()[1].startswith(suite) and f"seed_{seed}" in line}

    monkeypatch.setattr(fit, "dry_run", dry_run)
    monkeypatch.setattr(fit.subprocess, "run", run)
    monkeypatch.setattr(fit, "known_minutes", lambda results, machine: ({}, 1.0))
    monkeypatch.setattr(fit, "cpu", lambda: {})  # (platform.platform() would call the patched subprocess.run)
    monkeypatch.setattr(fit, "stamp", lambda worktree: stamps.append(len(ran)))
    starts = []
    monkeypatch.setattr(fit, "start", starts.append)  # collect.py --start's work, once per fit.py --run
    monkeypatch.chdir(tmp_path)
    argv = ["fit.py", str(tmp_path), "--minutes", "70", "--unknown", "30", "--margin", "1"]
    monkeypatch.setattr("sys.argv", argv)
    fit.main()  # without --run: the plan only; paper8's groups (30 | 30 then 30 | 30) fit, components' 30 more do not,
    # barrier's 9 fill the time left
    assert ran == [] and "5 run(s) in 2 command(s), about 69 of 70 minutes" in capsys.readouterr().out
    monkeypatch.setattr("sys.argv", [*argv, "--run"])
    fit.main()
    # paper8's runs end at once here, so the next plan has the time for components (seg5; the reused run takes none)
    # and barrier
    assert ran == [
        ("paper8", "11", ["Hopper-v5", "Humanoid-v5", "Reacher-v5"]),
        ("components", "10", ["Hopper-v5"]),
        ("barrier", "101", ["Hopper-v5"]),
    ]
    assert stamps == [0, 1, 2]  # this machine stamped before each command
    assert starts == [tmp_path.resolve()] and Path.cwd() == fit.ROOT

    # a run that fails in this session stops it (it would be planned again and again)
    state["done"], ran[:] = set(), []
    listing[:] = [line.replace("new ", "failed", 1) if "paper8/ppo/Hopper" in line else line for line in listing]
    with pytest.raises(SystemExit, match="failed in this session"):
        fit.main()
    assert ran == [("paper8", "11", ["Hopper-v5", "Humanoid-v5", "Reacher-v5"])]
