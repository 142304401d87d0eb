"""
``benchmark speed``: its summary against hand-computed medians and same-repetition ratios, the report, one tiny
measurement per kind of case end to end, and the ``vec_env`` setting of suites (``SubprocVecEnv`` runs, the
fingerprints of runs made before the setting existed unchanged). No test asserts a speed.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest
import yaml
from conftest import REPO_ROOT, subprocess_env

from sb3_trpo_replay.benchmark.speed import DEFAULT_CASES, RAW_ENV, SpeedCase, speed_summary, write_speed_report
from sb3_trpo_replay.benchmark.suites import RunSpec, load_suite
from sb3_trpo_replay.cli.main import main
from sb3_trpo_replay.hyperparams import ConfigError


def measurement(label, repeat, steps_per_s, collect=None, train=None, env_id="Hopper-v5"):
    m = {"label": label, "repeat": repeat, "env_id": env_id, "steps_per_s": steps_per_s}
    if collect is not None:
        m.update(collect_steps_per_s=collect, train_s_per_1k_steps=train)
    return m


def test_summary_takes_medians_of_same_repetition_ratios():
    data = {
        "env_ids": ["Hopper-v5"],
        "measurements": [
            # repetition 0: a loaded machine (everything slow), repetition 1: a quiet one, repetition 2 quieter
            measurement("trpo", 0, 500.0, 1000.0, 0.5),
            measurement("trpo_replay", 0, 400.0, 800.0, 0.7),
            measurement(RAW_ENV, 0, 2000.0),
            measurement("trpo", 1, 1000.0, 2000.0, 0.25),
            measurement("trpo_replay", 1, 1200.0, 2400.0, 0.3),
            measurement(RAW_ENV, 1, 5000.0),
            measurement("trpo", 2, 1100.0, 2200.0, 0.2),
            measurement("trpo_replay", 2, 1210.0, 2000.0, 0.3),
            measurement(RAW_ENV, 2, 5500.0),
            measurement("trpo_replay", 0, 9.0, env_id="Walker2d-v5"),  # another task: not mixed in
        ],
    }
    rows = speed_summary(data)["Hopper-v5"]
    replay = rows["trpo_replay"]
    assert replay["n"] == 3 and replay["steps_per_s"] == 1200.0
    assert (replay["steps_per_s_min"], replay["steps_per_s_max"]) == (400.0, 1210.0)
    # ratios 0.8, 1.2, 1.1: the median of the paired ratios, not the ratio of the medians (1200 / 1000)
    assert replay["ratio_to_trpo"] == pytest.approx(1.1)
    assert replay["share_of_raw_env"] == pytest.approx(0.22)  # 0.2, 0.24, 0.22
    assert replay["collect_ratio_to_1env"] == 1.0 and replay["train_s_per_1k_steps"] == 0.3
    assert rows["trpo"]["ratio_to_trpo"] == 1.0
    assert rows[RAW_ENV]["collect_steps_per_s"] is None and rows[RAW_ENV]["ratio_to_trpo"] == 5.0  # 4, 5, 5


def test_report_has_one_table_per_task(tmp_path):
    data = {
        "env_ids": ["Hopper-v5"],
        "n_timesteps": 100,
        "repeats": 1,
        "seed": 0,
        "command": "python -m sb3_trpo_replay benchmark speed -n 100",
        "host": {"processor": "cpu", "cpu_count": 2, "platform": "linux", "versions": {"torch": "2.13.0"}},
        "load_average_start": [1.0, 1.0, 1.0],
        "measurements": [measurement("trpo", 0, 1000.0, 2000.0, 0.25), measurement(RAW_ENV, 0, 4000.0)],
    }
    write_speed_report(data, tmp_path / "speed.md")
    text = (tmp_path / "speed.md").read_text()
    assert "## Hopper-v5" in text and "`python -m sb3_trpo_replay benchmark speed -n 100`" in text
    assert "| trpo | 1.00x | 0.25 | 1000 (1000-1000) | 2000 | - | 0.250 | 1 |" in text
    assert f"| {RAW_ENV} | 4.00x | 1.00 | 4000 (4000-4000) | - | - | - | 1 |" in text


def test_a_stopped_speed_run_leaves_the_earlier_report_whole(tmp_path, monkeypatch):
    from sb3_trpo_replay.benchmark import speed

    (tmp_path / "speed.json").write_text('{"published": true}')
    calls = []

    def measure(case, env_id, n_timesteps, seed):
        if calls:
            raise KeyboardInterrupt
        calls.append(case.label)
        return {"label": case.label, "env_id": env_id, "steps_per_s": 1000.0}

    monkeypatch.setattr(speed, "_measure_in_child", measure)
    cases = [DEFAULT_CASES[RAW_ENV], DEFAULT_CASES["trpo_replay"]]
    with pytest.raises(KeyboardInterrupt):
        speed.run_speed_benchmark(["CartPole-v1"], cases, 100, 1, tmp_path)
    assert json.loads((tmp_path / "speed.json").read_text()) == {"published": True}
    partial = json.loads((tmp_path / "speed.partial.json").read_text())  # what it measured
    assert [m["label"] for m in partial["measurements"]] == [RAW_ENV]


def test_speed_command_end_to_end(tmp_path):
    """Each kind of case once (zoo-built TRPOReplay and a baseline, SB3 defaults, subprocess envs, raw env bare and
    behind SubprocVecEnv)."""
    cases = ["trpo_replay", "trpo_replay-2envs-subproc", "ppo-sb3-defaults", RAW_ENV, f"{RAW_ENV}-2envs-subproc"]
    command = [sys.executable, "-m", "sb3_trpo_replay", "benchmark", "speed", "--env", "CartPole-v1", "-n", "300"]
    command += ["--repeats", "1", "--out", str(tmp_path), "--cases", *cases]
    done = subprocess.run(command, cwd=REPO_ROOT, env=subprocess_env(), capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr[-3000:]
    data = json.loads((tmp_path / "speed.json").read_text())
    assert not (tmp_path / "speed.partial.json").exists()
    by_label = {m["label"]: m for m in data["measurements"]}
    assert list(by_label) == cases and data["command"].startswith("python -m sb3_trpo_replay benchmark speed")
    assert by_label["trpo_replay"]["n_envs"] == 1 and by_label["trpo_replay-2envs-subproc"]["n_envs"] == 2
    assert len(by_label["trpo_replay"]["cpus"]) == 1  # pinned to one core; two for subprocess envs
    assert len(by_label["trpo_replay-2envs-subproc"]["cpus"]) == min(2, len(os.sched_getaffinity(0)))
    assert by_label["trpo_replay"]["num_timesteps"] >= 300 and by_label[RAW_ENV]["num_timesteps"] == 300
    # the raw env behind SubprocVecEnv: 2 envs stepped together, on two cores
    raw_subproc = by_label[f"{RAW_ENV}-2envs-subproc"]
    assert raw_subproc["n_envs"] == 2 and raw_subproc["num_timesteps"] == 300
    assert len(raw_subproc["cpus"]) == min(2, len(os.sched_getaffinity(0)))
    assert all(m["steps_per_s"] > 0 for m in data["measurements"])
    assert "## CartPole-v1" in (tmp_path / "speed.md").read_text()


def test_speed_command_errors(capsys):
    assert main(["benchmark", "speed", "--cases", "nope"]) == 2
    assert "unknown speed case" in capsys.readouterr().err
    assert main(["benchmark", "speed", "--repeats", "0"]) == 2
    assert "--repeats must be at least 1, got 0" in capsys.readouterr().err
    assert set(DEFAULT_CASES) >= {"trpo_replay", "trpo", "ppo", RAW_ENV}
    assert all(isinstance(case, SpeedCase) for case in DEFAULT_CASES.values())


def test_vec_env_setting(tmp_path):
    suites = {
        "sub": {"n_timesteps": 100, "seeds": [0], "envs": ["CartPole-v1"], "algos": ["ppo"], "vec_env": "subproc"},
        "bad": {"n_timesteps": 100, "seeds": [0], "envs": ["CartPole-v1"], "algos": ["ppo"], "vec_env": "ray"},
        "shm": {"n_timesteps": 100, "seeds": [0], "envs": ["CartPole-v1"], "algos": ["ppo"], "vec_env": "shm"},
    }
    path = tmp_path / "s.yml"
    path.write_text(yaml.safe_dump({"suites": suites}))
    (run,) = load_suite("sub", path).runs
    assert run.vec_env == "subproc"
    dummy = RunSpec.from_dict({**run.to_dict(), "vec_env": "dummy"})
    assert run.fingerprint() != dummy.fingerprint() and run.training_key() != dummy.training_key()
    with pytest.raises(ConfigError, match="vec_env"):
        load_suite("bad", path)
    # SharedMemoryVecEnv was retired: the error says where it is
    with pytest.raises(ConfigError, match=r"vec_env: shm .* `git checkout levers-1` has it"):
        load_suite("shm", path)


def test_fingerprints_of_committed_runs_are_unchanged():
    """
    Every committed run is still its own configuration (not stale): settings added after it was made
    (``vec_env``, ``zoo_fallback_entry``) are left out of the fingerprint at their defaults.
    """
    summaries = sorted(Path(REPO_ROOT, "docs", "benchmarks", "results").glob("*/*/*/seed_*/summary.json"))
    suites = {path.relative_to(REPO_ROOT / "docs" / "benchmarks" / "results").parts[0] for path in summaries}
    assert {"core", "replay", "tuning", "tuning1m", "pixels", "ddpg"} <= suites, suites
    for path in summaries:
        summary = json.loads(path.read_text())
        assert RunSpec.from_dict(summary["spec"]).fingerprint() == summary["fingerprint"], path
