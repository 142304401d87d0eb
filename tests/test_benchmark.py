"""
Tests of the benchmark suite (``python -m sb3_trpo_replay benchmark``): suite definitions, one run in-process,
the local process backend with resume / skip / failure, and the report. Runs are a few hundred
steps on Pendulum-v1 / CartPole-v1; no test asserts a return or a speed.
"""

from __future__ import annotations

import dataclasses
import inspect
import io
import json
import os
import re
import socket
import subprocess
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import pandas as pd
import pytest
import torch as th
import yaml
from conftest import PNG_SIGNATURE, subprocess_env

from sb3_trpo_replay.benchmark import report as report_module
from sb3_trpo_replay.benchmark import sweep as sweep_module
from sb3_trpo_replay.benchmark.logs import load_monitor
from sb3_trpo_replay.benchmark.runner import (
    BenchmarkEvalCallback,
    PhaseTimers,
    execute_run,
    find_zoo_entry,
    instrument,
    zoo_config_file,
)
from sb3_trpo_replay.benchmark.stats import (
    bootstrap_iqm,
    bootstrap_probability_of_improvement,
    iqm,
    mean_and_standard_error,
    normalize_per_task,
    probability_of_improvement,
    trimmed_mean,
)
from sb3_trpo_replay.benchmark.suites import (
    RunSpec,
    _with_paper_values,
    default_suites_file,
    load_suite,
    make_custom_suite,
    parse_algo_label,
)
from sb3_trpo_replay.benchmark.sweep import (
    RUNNING_FILE,
    SINGLE_THREAD_ENV,
    RunStatus,
    SweepProgress,
    _boot_id,
    _copy_twins,
    _pid_start,
    format_duration,
    plan_sweep,
    run_sweep,
    select_shard,
)
from sb3_trpo_replay.benchmark.tables import markdown_table
from sb3_trpo_replay.cli.main import main
from sb3_trpo_replay.hyperparams import (
    ZOO_ENTRY_KEYS,
    ConfigError,
    default_hyperparams_file,
    eval_expression,
    load_hyperparams_file,
    merge_overrides,
)
from sb3_trpo_replay.kfac import KFAC_DEFAULTS, KFACOptimizer
from sb3_trpo_replay.policies import TRPOReplayPolicy
from sb3_trpo_replay.saved_models import POLICY_DEFAULTS_MOVED
from sb3_trpo_replay.trpo_replay import PAPER_KWARGS, TRPOReplay

th.set_num_threads(1)

#: A TRPOReplay small enough for a test (a segment of 200 steps, few critic and policy steps)
TINY_TRPO_REPLAY = {"n_steps": 200, "n_vf_updates": 2, "vf_batch_size": 100, "n_policy_updates": 2}
#: Evaluation settings of the test suites
TINY_EVAL = {"eval_freq": 200, "n_eval_episodes": 1, "n_final_eval_episodes": 2, "save_model": True}


def write_suites_file(path: Path, suites: dict[str, Any], variants: dict[str, Any] | None = None) -> Path:
    """A suite file with the test's suites (and the tiny TRPOReplay variant)."""
    content = {
        "defaults": TINY_EVAL,
        "variants": {"trpo_replay": {"tiny": TINY_TRPO_REPLAY, **(variants or {})}},
        "suites": suites,
    }
    path.write_text(yaml.safe_dump(content))
    return path


# ---------------------------------------------------------------------------------------------
# Suites
# ---------------------------------------------------------------------------------------------


#: The set `tuning1m` chose (issue 11), TRPOReplay's defaults, and the set chosen before it (the defaults until then)
CHOSEN, BEFORE = "trpo_replay-geppo_logstd_rs_vt_kl3_sistd_std05_vf30", "trpo_replay-geppo_logstd_rs_vt_kl3_sistd"


def test_suite_file_defines_the_suites_of_the_issue():
    core = load_suite("core")
    assert core.n_timesteps == 1_000_000
    # and the lever tuning_replay chose, the defaults with the per-segment advantage baseline
    assert core.labels == ["trpo_replay", BEFORE, "trpo_replay-paper", "ppo", "trpo", f"{CHOSEN}_segadv"]
    assert {run.env_id for run in core.runs} == {"Hopper-v5", "Walker2d-v5", "HalfCheetah-v5"}
    # the evaluation seeds 0-4 (issue 11)
    assert {run.seed for run in core.runs} == {0, 1, 2, 3, 4} and len(core.runs) == 6 * 3 * 5

    replay = load_suite("replay")
    labels = ["trpo_replay-rs3", "trpo_replay-rs1", CHOSEN, f"{CHOSEN}_rs1", BEFORE, f"{BEFORE}_rs1", f"{CHOSEN}_segadv"]
    assert replay.labels == labels
    assert {run.overrides.get("replay_segments", 3) for run in replay.runs} == {1, 3}
    assert {run.env_id for run in replay.runs} == {"Hopper-v5", "Walker2d-v5"}

    ddpg = load_suite("ddpg")
    assert ddpg.n_timesteps == 300_000 and ddpg.labels == ["trpo_replay-paper", "ddpg"]

    # the paper's ablations: each a change of the paper's recipe (`base: paper`), whatever the defaults are
    ablations = load_suite("ablations")
    overrides = {run.label: run.overrides for run in ablations.runs}
    paper = overrides["trpo_replay-paper"]
    assert overrides["trpo_replay-rs5"] == {**paper, "replay_segments": 5}
    assert overrides["trpo_replay-state_independent_std"] == {
        **paper,
        "policy_kwargs": {**paper["policy_kwargs"], "state_dependent_std": False},
    }
    assert overrides["trpo_replay-adam"] == {**paper, "preconditioner": "adam"}
    assert overrides["trpo_replay-no_barrier"] == {**paper, "barrier_coef": 0.0}

    smoke = load_suite("smoke")
    assert smoke.n_timesteps <= 10_000 and {run.env_id for run in smoke.runs} == {"Pendulum-v1", "CartPole-v1"}

    for suite in (core, replay, ddpg, ablations, smoke):
        for run in suite.runs:
            # Evaluation envs never use a training seed; baselines are not given hyper-parameters
            assert run.eval_seed not in {r.seed for r in suite.runs}
            assert run.algo == "trpo_replay" or run.overrides == {}
            assert (run.hyperparams is not None) == (run.algo == "trpo_replay")
            assert RunSpec.from_dict(run.to_dict()) == run
    assert core.runs[0].run_id == "core/trpo_replay/Hopper-v5/seed_0"


def test_markdown_table():
    assert markdown_table(["task", "a", "b"], [["Hopper-v5", 1.5, "**2**"], ["Walker2d-v5", "n/a", None]]) == [
        "| task | a | b |",
        "|---|---|---|",
        "| Hopper-v5 | 1.5 | **2** |",
        "| Walker2d-v5 | n/a | None |",
    ]
    assert markdown_table(["claim"], []) == ["| claim |", "|---|"]


def test_suite_errors(tmp_path):
    with pytest.raises(ConfigError, match="unknown algorithm"):
        parse_algo_label("dqn_x")
    path = write_suites_file(
        tmp_path / "suites.yml",
        {
            "bad_variant": {"n_timesteps": 100, "seeds": [0], "envs": ["CartPole-v1"], "algos": ["trpo_replay-nope"]},
            "seed_clash": {
                "n_timesteps": 100,
                "seeds": [0, 5],
                "eval_seed_offset": 5,
                "envs": ["CartPole-v1"],
                "algos": ["ppo"],
            },
            "twice": {"n_timesteps": 100, "seeds": [0], "envs": ["CartPole-v1"], "algos": ["ppo", "ppo"]},
            "unnamed": {
                "n_timesteps": 100,
                "seeds": [0],
                "envs": ["CartPole-v1"],
                "algos": [{"algo": "ppo", "hyperparams": {"n_steps": 8}}],
            },
            "inline": {
                "n_timesteps": 100,
                "seeds": [0],
                "envs": ["CartPole-v1"],
                "algos": [{"algo": "ppo", "variant": "short", "hyperparams": {"n_steps": 8}, "envs": ["Pendulum-v1"]}],
            },
            "typo": {
                "n_timesteps": 100,
                "seeds": [0],
                "envs": ["CartPole-v1"],
                "algos": [{"algo": "trpo_replay", "variant": "t", "hyperparams": {"n_step": 8}}],
            },
        },
    )
    with pytest.raises(ConfigError, match="unknown variant"):
        load_suite("bad_variant", path)
    with pytest.raises(ConfigError, match="must not be training seeds"):
        load_suite("seed_clash", path)
    with pytest.raises(ConfigError, match="twice"):
        load_suite("twice", path)
    with pytest.raises(ConfigError, match="needs a `variant` name"):
        load_suite("unnamed", path)
    with pytest.raises(ConfigError, match=re.escape("trpo_replay-t: unknown hyper-parameter(s) n_step ")):
        load_suite("typo", path)  # when the suite is read, not as a TypeError inside the run
    with pytest.raises(ConfigError, match="unknown suite"):
        load_suite("missing", path)
    (run,) = load_suite("inline", path).runs
    assert run.label == "ppo-short" and run.overrides == {"n_steps": 8} and run.env_id == "Pendulum-v1"
    assert run.eval_freq == TINY_EVAL["eval_freq"]


def test_the_pre_registered_suites_are_the_plans():
    # docs/benchmarks/paper8_plan.md: eight tasks, fresh seeds (10-14 on the core tasks, 10-12 elsewhere), 1M steps
    paper8 = load_suite("paper8")
    assert paper8.labels == ["trpo_replay", "trpo_replay-seg1", "ppo", "trpo"] and paper8.n_timesteps == 1_000_000
    core_tasks = {"Hopper-v5", "Walker2d-v5", "HalfCheetah-v5"}
    seeds = {env_id: sorted({run.seed for run in paper8.runs if run.env_id == env_id}) for env_id in paper8_tasks()}
    assert seeds == {env_id: [10, 11, 12, 13, 14] if env_id in core_tasks else [10, 11, 12] for env_id in paper8_tasks()}
    assert len(paper8.runs) == 4 * (3 * 5 + 5 * 3)
    # seed by seed, task by task: the four algorithms of a (task, seed) one after the other
    first = [(run.label, run.env_id, run.seed) for run in paper8.runs[:5]]
    assert first == [(label, "Hopper-v5", 10) for label in paper8.labels] + [("trpo_replay", "Walker2d-v5", 10)]
    assert [run.seed for run in paper8.runs] == sorted(run.seed for run in paper8.runs)
    assert {run.zoo_fallback_entry for run in paper8.runs} == {"Ant-v4"}
    assert {run.label: run.overrides for run in paper8.runs}["trpo_replay-seg1"] == {"replay_segments": 1}

    components = load_suite("components")
    overrides = {run.label: run.overrides for run in components.runs}
    assert overrides == {
        "trpo_replay": {},
        "trpo_replay-adamopt": {"preconditioner": "adam", "kfac_kwargs": None},
        "trpo_replay-seg5": {"replay_segments": 5},
        "trpo_replay-sdstd": {"policy_kwargs": {"state_dependent_std": True}},
    }
    assert len(components.runs) == 4 * 3 * 3 and {run.seed for run in components.runs} == {10, 11, 12}
    # its defaults' runs are paper8's (the fallback entry only concerns the baselines)
    twins = {run.training_key() for run in paper8.runs} & {run.training_key() for run in components.runs}
    assert len(twins) == 9

    barrier = load_suite("barrier")
    assert barrier.n_timesteps == 300_000 and {run.seed for run in barrier.runs} == {101, 102} and len(barrier.runs) == 30
    for run in barrier.runs:
        assert run.algo == "trpo_replay" and run.hyperparams is not None
    # nothing of the evaluation runs on the published evaluation seeds
    assert not {run.seed for suite in (paper8, components, barrier) for run in suite.runs} & {0, 1, 2, 3, 4}


def paper8_tasks() -> list[str]:
    """The paper's eight MuJoCo tasks that Gymnasium ships as -v5 (issue 28)."""
    return [f"{name}-v5" for name in "Hopper Walker2d HalfCheetah Ant Humanoid HumanoidStandup Reacher Pusher".split()]


def test_seeds_by_env_errors(tmp_path):
    common = {"n_timesteps": 100, "seeds": [0], "envs": ["CartPole-v1"], "algos": ["ppo"]}
    path = write_suites_file(
        tmp_path / "suites.yml",
        {
            "other_task": {**common, "seeds_by_env": {"Pendulum-v1": [1]}},
            "not_a_list": {**common, "seeds_by_env": {"CartPole-v1": 3}},
            "fine": {**common, "envs": ["CartPole-v1", "Pendulum-v1"], "seeds_by_env": {"Pendulum-v1": [2, 1]}},
            "bad_fallback": {**common, "zoo_fallback_entry": 3},
        },
    )
    with pytest.raises(ConfigError, match="not in `envs`: Pendulum-v1"):
        load_suite("other_task", path)
    with pytest.raises(ConfigError, match="seeds_by_env CartPole-v1: seeds must be"):
        load_suite("not_a_list", path)
    with pytest.raises(ConfigError, match="zoo_fallback_entry must be"):
        load_suite("bad_fallback", path)
    runs = [(run.env_id, run.seed) for run in load_suite("fine", path).runs]
    assert runs == [("CartPole-v1", 0), ("Pendulum-v1", 1), ("Pendulum-v1", 2)]  # seed by seed


def test_merge_overrides_merges_dict_kwargs():
    base = {"policy_kwargs": "dict(net_arch=dict(pi=[32], vf=[32]))", "n_steps": 100}
    merged = merge_overrides(base, {"policy_kwargs": {"state_dependent_std": False}, "n_steps": 50})
    assert merged == {"policy_kwargs": {"net_arch": {"pi": [32], "vf": [32]}, "state_dependent_std": False}, "n_steps": 50}
    assert base["n_steps"] == 100


def test_zoo_entry_lookup():
    ppo = yaml.safe_load(zoo_config_file("ppo").read_text())
    entry, note = find_zoo_entry(ppo, "Hopper-v5")
    assert entry == "Hopper-v4" and "Hopper-v4" in note
    assert find_zoo_entry(ppo, "CartPole-v1") == ("CartPole-v1", None)
    entry, note = find_zoo_entry(ppo, "NoSuchTask-v0")
    assert entry == "default" and "untuned" in note
    # a suite's zoo_fallback_entry (the zoo's MuJoCo defaults) serves a task without an entry, and only such a task
    entry, note = find_zoo_entry(ppo, "Pusher-v5", "Ant-v4")
    assert entry == "Ant-v4" and "zoo_fallback_entry" in note
    assert find_zoo_entry(ppo, "Reacher-v5", "Ant-v4")[0] == "Reacher-v2"
    with pytest.raises(KeyError, match="NoSuch-v1"):
        find_zoo_entry(ppo, "Pusher-v5", "NoSuch-v1")
    with pytest.raises(KeyError, match="no RL-Zoo hyper-parameters for Hopper-v5"):
        find_zoo_entry({}, "Hopper-v5")


def test_shard_and_progress():
    suite = make_custom_suite("custom", ["ppo"], ["CartPole-v1"], [0, 1, 2, 3, 4], 100, path=default_suites_file())
    statuses = plan_sweep(suite, "/nonexistent")
    assert [s.spec.seed for s in select_shard(statuses, "1/2")] == [1, 3]
    with pytest.raises(ConfigError, match="--shard must be K/N with 0 <= K < N, got '2/2'"):
        select_shard(statuses, "2/2")
    assert format_duration(3725) == "1:02:05" and format_duration(None) == "?"
    stream = io.StringIO()
    progress = SweepProgress("s", total=3, jobs=1, stream=stream)
    progress.started("a")
    assert progress.eta() is None
    progress.finished("a", True)
    progress.started("b")
    progress.finished("b", False, "boom")
    assert progress.eta() is not None and progress.failures == ["b"]
    text = stream.getvalue()
    assert "FAILED b" in text and "1/3 done, 0 running, 1 failed, 1 pending" in text and "ETA" in text


def test_a_run_process_starts_with_one_thread_and_the_sweep_environment_is_left_as_it_was(tmp_path, monkeypatch):
    """Each run's process inherits SINGLE_THREAD_ENV; the sweep's own os.environ is restored after the start."""
    monkeypatch.setenv("OMP_NUM_THREADS", "7")
    monkeypatch.delenv("MKL_NUM_THREADS", raising=False)
    seen = []

    class Started(Exception):
        pass

    class FakeProcess:
        def __init__(self, **kwargs: Any) -> None:
            pass

        def start(self) -> None:
            seen.append({key: os.environ.get(key) for key in SINGLE_THREAD_ENV})
            raise Started

    class FakeContext:
        Process = FakeProcess

    monkeypatch.setattr(sweep_module.multiprocessing, "get_context", lambda method: FakeContext())
    suite = make_custom_suite("custom", ["ppo"], ["CartPole-v1"], [0], 100, path=default_suites_file())
    with pytest.raises(Started):
        run_sweep(suite, tmp_path, jobs=1, stream=io.StringIO())
    assert seen == [SINGLE_THREAD_ENV]
    assert os.environ["OMP_NUM_THREADS"] == "7" and "MKL_NUM_THREADS" not in os.environ


# ---------------------------------------------------------------------------------------------
# One run, in-process
# ---------------------------------------------------------------------------------------------


def test_execute_run_trpo_replay_variant(tmp_path, monkeypatch):
    suite = make_custom_suite(
        "unit", ["trpo_replay-tiny"], ["Pendulum-v1"], [3], 600, path=write_suites_file(tmp_path / "s.yml", {})
    )
    (spec,) = suite.runs
    monkeypatch.chdir(tmp_path)  # a relative results folder, as `--results docs/benchmarks/results` gives
    summary = execute_run(spec, spec.run_dir(Path("results")), {"backend": "test"})
    run_dir = tmp_path / "results" / "unit" / "trpo_replay-tiny" / "Pendulum-v1" / "seed_3"
    assert sorted(p.name for p in run_dir.iterdir() if p.is_dir()) == ["monitor", "zoo"]  # nothing nested
    for name in ("summary.json", "monitor.csv", "evaluations.npz", "model.zip", "zoo/config.yml", "zoo/trpo_replay.yml"):
        assert (run_dir / name).is_file(), name
    assert summary["config"]["builder"] == "rl_zoo3.exp_manager.ExperimentManager"
    assert json.loads((run_dir / "summary.json").read_text()) == summary
    assert summary["config"]["algo_kwargs"]["n_steps"] == 200 and summary["eval_seed"] == 10_003
    assert summary["num_timesteps"] == 600 and summary["final_eval"]["n_episodes"] == 2
    timing = summary["timing"]
    assert timing["collect_time_s"] > 0 and timing["train_time_s"] > 0 and timing["env_steps_per_second"] > 0
    assert timing["collect_share"] + timing["train_share"] + timing["other_share"] == pytest.approx(1.0, abs=1e-6)
    assert summary["peak_memory_mb"] > 0
    assert {"sb3-trpo-replay", "stable-baselines3", "torch", "gymnasium", "mujoco"} <= set(summary["versions"])
    # the commit and the tags on it (a run of the pre-registered evaluation must carry eval-1)
    repo = Path(__file__).resolve().parents[1]
    head = subprocess.run(["git", "-C", str(repo), "rev-parse", "HEAD"], capture_output=True, text=True).stdout.strip()
    tags = subprocess.run(["git", "-C", str(repo), "tag", "--points-at", "HEAD"], capture_output=True, text=True).stdout
    assert summary["versions"]["git_commit"] == head and summary["versions"]["git_tags"] == sorted(tags.split())
    assert summary["fingerprint"] == spec.fingerprint()
    evaluations = np.load(run_dir / "evaluations.npz")
    # Periodic evaluations at 200 and 400 steps, the final one at 600
    assert list(evaluations["timesteps"]) == [200, 400, 600]
    assert evaluations["results"].shape == (3, 1) and evaluations["final_results"].shape == (2,)
    steps, returns = load_monitor(run_dir / "monitor.csv")
    assert len(returns) == 3 and list(steps) == [200, 400, 600]  # Pendulum episodes: 200 steps
    # SB3's logger keys, one row per iteration (600 steps of 200)
    progress = pd.read_csv(run_dir / "progress.csv")
    assert len(progress) == 3 and list(progress["time/total_timesteps"]) == [200, 400, 600]
    assert {"train/kl", "train/barrier_active", "train/std_mean", "rollout/ep_rew_mean"} <= set(progress.columns)


def test_trpo_replay_is_built_as_train_builds_it(tmp_path):
    """RL-Zoo's ExperimentManager builds TRPOReplay: its schedules, normalize, frame_stack and wrappers work in suites."""
    from rl_zoo3.utils import SimpleLinearSchedule
    from stable_baselines3.common.vec_env import VecFrameStack, VecNormalize

    from sb3_trpo_replay.benchmark.runner import build_zoo_run

    # the zoo turns clip_range into a schedule, as it does for PPO (a float into a constant one)
    zoo = {**TINY_TRPO_REPLAY, "learning_rate": "lin_1e-2", "clip_range": "lin_0.4", "normalize": True, "frame_stack": 2}
    variants = {"zoo": zoo}
    suites_file = write_suites_file(tmp_path / "s.yml", {}, variants)
    (spec,) = make_custom_suite("unit", ["trpo_replay-zoo"], ["Pendulum-v1"], [0], 400, path=suites_file).runs
    run_dir = tmp_path / "run"
    run_dir.mkdir()
    built = build_zoo_run(spec, run_dir)
    assert type(built.model).__name__ == "ZooTRPOReplay" and built.model.n_steps == 200
    assert isinstance(built.model.learning_rate, SimpleLinearSchedule)
    assert built.model.lr_schedule(1.0) == pytest.approx(1e-2) and built.model.lr_schedule(0.25) == pytest.approx(2.5e-3)
    assert built.model.clip_range_schedule(1.0) == pytest.approx(0.4) and built.model.clip_range_schedule(
        0.5
    ) == pytest.approx(0.2)
    assert isinstance(built.model.get_vec_normalize_env(), VecNormalize) and isinstance(built.model.get_env(), VecFrameStack)
    assert isinstance(built.eval_env, VecFrameStack) and not built.eval_env.venv.training
    assert built.config["normalize"] is True and built.config["frame_stack"] == 2
    assert built.config["hyperparams_file"] == spec.hyperparams_file and built.config["hyperparams_entry"] == "Pendulum-v1"
    saved = yaml.safe_load((run_dir / "zoo" / "trpo_replay.yml").read_text())
    assert saved == {"Pendulum-v1": spec.hyperparams}  # the entry of the plan, not the file as it is now


def test_zoo_baseline_with_vecnormalize_has_frozen_synced_eval_env(tmp_path):
    from stable_baselines3.common.vec_env import VecNormalize

    from sb3_trpo_replay.benchmark.runner import build_zoo_run

    suites_file = write_suites_file(tmp_path / "s.yml", {})
    (spec,) = make_custom_suite("unit", ["a2c"], ["Pendulum-v1"], [0], 128, path=suites_file).runs
    run_dir = tmp_path / "run"
    run_dir.mkdir()
    built = build_zoo_run(spec, run_dir)
    # RL-Zoo's a2c Pendulum-v1 entry: normalize: True, 8 envs
    assert built.config["normalize"] is True and built.n_envs == 8 and built.config["hyperparams_entry"] == "Pendulum-v1"
    assert isinstance(built.eval_env, VecNormalize)
    assert not built.eval_env.training and not built.eval_env.norm_reward
    timers = PhaseTimers()
    callback = BenchmarkEvalCallback(built.eval_env, 10_000, 1, spec.n_timesteps, timers)
    with instrument(built.model, timers):
        built.learn(callback)
    assert "collect_rollouts" not in vars(built.model) and "train" not in vars(built.model)
    assert timers.n_collect_calls > 0 and timers.n_train_calls > 0
    callback.evaluate(1)
    training_env = built.model.get_vec_normalize_env()
    np.testing.assert_allclose(built.eval_env.obs_rms.mean, training_env.obs_rms.mean)
    assert (run_dir / "zoo" / "config.yml").is_file() and len(list((run_dir / "monitor").glob("*.monitor.csv"))) == 8


# ---------------------------------------------------------------------------------------------
# Sweeps: local processes (resume, skip, failures)
# ---------------------------------------------------------------------------------------------


def test_local_sweep_resume_failure_and_report(tmp_path, capsys):
    suites_file = write_suites_file(
        tmp_path / "suites.yml",
        {
            "tiny": {
                "n_timesteps": 400,
                "seeds": [0],
                "envs": ["Pendulum-v1"],
                # ddpg on CartPole crashes (RL-Zoo: action noise needs a Box action space)
                "algos": ["trpo_replay-tiny", "ppo", {"algo": "ddpg", "envs": ["CartPole-v1"]}],
            }
        },
    )
    results = tmp_path / "results"
    # An interrupted earlier attempt: its folder is emptied and the run starts again
    stale_dir = results / "tiny" / "ppo" / "Pendulum-v1" / "seed_0"
    stale_dir.mkdir(parents=True)
    (stale_dir / "junk.txt").write_text("left by a killed run")
    assert [s.state for s in plan_sweep(load_suite("tiny", suites_file), results)] == ["new", "incomplete", "new"]

    argv = ["benchmark", "run", "--suite", "tiny", "--suites-file", str(suites_file), "--results", str(results)]
    assert main([*argv, "--jobs", "2"]) == 1
    captured = capsys.readouterr()
    assert "FAILED tiny/ddpg/CartPole-v1/seed_0" in captured.err and "ETA" in captured.err
    done = [results / "tiny" / "trpo_replay-tiny" / "Pendulum-v1" / "seed_0", stale_dir]
    for run_dir in done:
        assert (run_dir / "summary.json").is_file() and (run_dir / "log.txt").is_file()
        assert not (run_dir / RUNNING_FILE).exists()  # the marker of a run in progress is gone
    assert not (stale_dir / "junk.txt").exists()
    failed_dir = results / "tiny" / "ddpg" / "CartPole-v1" / "seed_0"
    failure = json.loads((failed_dir / "FAILED.json").read_text())
    assert "Box action space" in failure["error"] and "Traceback" in failure["traceback"]
    assert not (failed_dir / "summary.json").exists()
    summary = json.loads((stale_dir / "summary.json").read_text())
    assert summary["sweep"]["jobs"] == 2 and summary["config"]["builder"].startswith("rl_zoo3")
    # A baseline's SB3 log too (one PPO iteration: SB3 dumps before train(), so no train/* row yet)
    assert list(pd.read_csv(stale_dir / "progress.csv")["time/total_timesteps"]) == [4096]

    # Resume: the finished runs are skipped (untouched), the crashed one runs again
    mtimes = [os.stat(run_dir / "summary.json").st_mtime_ns for run_dir in done]
    assert main(argv) == 1
    captured = capsys.readouterr()
    assert "0 run(s) done, 1 failed, 2 done before" in captured.out
    assert mtimes == [os.stat(run_dir / "summary.json").st_mtime_ns for run_dir in done]
    assert main([*argv, "--dry-run"]) == 0
    assert "done       tiny/ppo/Pendulum-v1/seed_0" in capsys.readouterr().out

    out = tmp_path / "report"
    assert main(["benchmark", "report", "--results", str(results), "--out", str(out), "--suites-file", str(suites_file)]) == 0
    text = (out / "tiny.md").read_text()
    assert "| Pendulum-v1 |" in text and "FAILED: tiny/ddpg/CartPole-v1/seed_0" in text
    assert (out / "tiny" / "curves_Pendulum-v1.png").read_bytes().startswith(PNG_SIGNATURE)
    # TRPOReplay's diagnostics from its progress.csv (the baselines' logs have other keys)
    assert (out / "tiny" / "diagnostics_Pendulum-v1.png").read_bytes().startswith(PNG_SIGNATURE)
    assert "Pendulum-v1: 1 of 1 TRPOReplay run(s) have a `progress.csv`." in text
    # ... and their numbers, one row per run, in the Markdown and in the JSON
    per_run = json.loads((out / "tiny.json").read_text())["diagnostics"]["Pendulum-v1"]["per_run"]
    assert [(run["label"], run["seed"]) for run in per_run] == [("trpo_replay-tiny", 0)]
    assert "| Pendulum-v1 | trpo_replay-tiny | 0 | " in text

    # Compressed logs: the same report, byte for byte (the failed run's folder is left as it is)
    curve = load_monitor(done[0] / "monitor.csv")
    logs = [
        path for run_dir in done for name in ("progress.csv", "monitor.csv", "monitor/*.csv") for path in run_dir.glob(name)
    ]
    # (a marker left by a killed sweep whose run finished anyway is no run in progress)
    (done[0] / RUNNING_FILE).write_text(json.dumps({"pid": 1, "hostname": socket.gethostname(), "boot_id": "gone"}))
    assert main(["benchmark", "compress", "--results", str(results)]) == 0
    assert f"compressed {len(logs)} log file(s) of 2 finished run(s)" in capsys.readouterr().out
    (done[0] / RUNNING_FILE).unlink()
    for run_dir in done:
        assert not (run_dir / "progress.csv").exists() and (run_dir / "progress.csv.gz").is_file()
        assert not list(run_dir.glob("monitor/*.monitor.csv")) and list(run_dir.glob("monitor/*.monitor.csv.gz"))
    assert not list(failed_dir.glob("*.gz"))
    np.testing.assert_array_equal(load_monitor(done[0] / "monitor.csv")[0], curve[0])
    np.testing.assert_array_equal(load_monitor(done[0] / "monitor.csv")[1], curve[1])
    again = tmp_path / "report_again"
    assert (
        main(["benchmark", "report", "--results", str(results), "--out", str(again), "--suites-file", str(suites_file)]) == 0
    )
    for name in ("tiny.md", "tiny.json"):
        assert (again / name).read_bytes() == (out / name).read_bytes().replace(str(out).encode(), str(again).encode())


def test_a_variant_may_change_another_one(tmp_path):
    variants = {
        "small": {"n_steps": 64, "policy_kwargs": {"min_std": 0.1}},
        "smaller": {"base": "small", "n_steps": 32, "policy_kwargs": {"max_std": 2.0}},
        "loop_a": {"base": "loop_b"},
        "loop_b": {"base": "loop_a"},
    }
    suites = {"s": {"n_timesteps": 400, "seeds": [0], "envs": ["Pendulum-v1"], "algos": ["trpo_replay-smaller"]}}
    (run,) = load_suite("s", write_suites_file(tmp_path / "suites.yml", suites, variants)).runs
    # applied over the base's, dicts key by key
    assert run.overrides == {"n_steps": 32, "policy_kwargs": {"min_std": 0.1, "max_std": 2.0}}
    suites["s"]["algos"] = ["trpo_replay-loop_a"]
    with pytest.raises(ConfigError, match="cycle"):
        load_suite("s", write_suites_file(tmp_path / "loop.yml", suites, variants))
    suites["s"]["algos"] = ["trpo_replay-orphan"]
    variants["orphan"] = {"base": "nope"}
    with pytest.raises(ConfigError, match="unknown variant 'nope'"):
        load_suite("s", write_suites_file(tmp_path / "orphan.yml", suites, variants))


def test_the_paper_variant_and_the_defaults_have_their_own_training_keys():
    # `paper` spells out PAPER_KWARGS, and the defaults are the chosen set: replay's chosen-set runs are copies of
    # core's trpo_replay, replay's rs3 runs copies of core's trpo_replay-paper, and the set chosen before is one
    # computation in both suites (whatever the defaults now are)
    core, replay = load_suite("core", default_suites_file()), load_suite("replay", default_suites_file())
    by_label = {(run.label, run.env_id, run.seed): run for run in [*core.runs, *replay.runs]}
    for env_id in ("Hopper-v5", "Walker2d-v5"):
        defaults, paper = by_label["trpo_replay", env_id, 0], by_label["trpo_replay-paper", env_id, 0]
        assert defaults.training_key() == by_label[CHOSEN, env_id, 0].training_key() != paper.training_key()
        assert paper.training_key() == by_label["trpo_replay-rs3", env_id, 0].training_key()
        keys = {
            run.training_key()
            for run in [*core.runs, *replay.runs]
            if (run.label, run.env_id, run.seed) == (BEFORE, env_id, 0)
        }
        assert len(keys) == 1 and not keys & {defaults.training_key(), paper.training_key()}
    # ... a value that differs from the paper's, spelled or not, is another computation
    paper = by_label["trpo_replay-paper", "Hopper-v5", 0]
    changed = dataclasses.replace(paper, overrides={**paper.overrides, "kfac_kwargs": {"kl_clip": 0.03}})
    assert changed.training_key() != paper.training_key()
    # ... and a key at the paper's value, spelled or omitted, the same one (here options retired in 0.2.0, which
    # the paper variant spells at their neutral values)
    omitted = ("min_segment_ess", "reset_momentum")
    assert not set(omitted) & set(paper.hyperparams)
    reduced = dataclasses.replace(paper, overrides={k: v for k, v in paper.overrides.items() if k not in omitted})
    assert reduced.training_key() == paper.training_key()
    # (K-FAC's conv setting: omitted is False, every run's value until now)
    kfac = paper.overrides["kfac_kwargs"]
    off = dataclasses.replace(paper, overrides={**paper.overrides, "kfac_kwargs": {**kfac, "precondition_conv": False}})
    on = dataclasses.replace(paper, overrides={**paper.overrides, "kfac_kwargs": {**kfac, "precondition_conv": True}})
    assert off.training_key() == paper.training_key() != on.training_key()


@pytest.mark.parametrize("env_id", list(load_hyperparams_file(default_hyperparams_file())))
def test_hyperparams_entries_spell_out_every_default_that_is_not_the_papers(env_id):
    # The training key fills an omitted key with the paper's value (above): that holds only if what the entry
    # trains with (the constructor's defaults for what it omits) is that value (one case per entry: a task that
    # cannot be made here skips its own entry only)
    import sb3_trpo_replay.minatar  # noqa: F401  (registers the MinAtar tasks)

    policy_defaults = inspect.signature(TRPOReplayPolicy.__init__).parameters
    entry = load_hyperparams_file(default_hyperparams_file())[env_id]
    kwargs = {k: v for k, v in entry.items() if k not in ZOO_ENTRY_KEYS}
    for key in ("policy_kwargs",):
        if isinstance(kwargs.get(key), str):
            kwargs[key] = eval_expression(key, kwargs[key])
    filled = _with_paper_values(kwargs)
    try:
        env = gym.make(env_id)
    except gym.error.Error:
        pytest.skip(f"{env_id} is not installed")
    model = TRPOReplay(entry.get("policy", "MlpPolicy"), env, **kwargs, _init_setup_model=False)
    for key, paper_value in PAPER_KWARGS.items():
        if key == "kfac_kwargs":
            conv_default = inspect.signature(KFACOptimizer.__init__).parameters["precondition_conv"].default
            trained = {**KFAC_DEFAULTS, "precondition_conv": conv_default, **model.kfac_kwargs}
            if entry.get("policy") == "CnnPolicy":  # (it acts on convolutions only: MlpPolicy's entries omit it)
                paper_value = {**paper_value, "precondition_conv": filled[key]["precondition_conv"]}
        elif key == "policy_kwargs":
            trained = {k: model.policy_kwargs.get(k, policy_defaults[k].default) for k in paper_value}
            if not isinstance(env.action_space, gym.spaces.Box):  # the std settings act on Box actions only
                paper_value = {k: v for k, v in paper_value.items() if k not in POLICY_DEFAULTS_MOVED}
        else:
            assert getattr(model, key) == filled[key], (env_id, key)
            continue
        assert {k: trained[k] for k in paper_value} == {k: filled[key][k] for k in paper_value}, (env_id, key)
    env.close()


def test_a_run_of_the_same_computation_is_reused(tmp_path, capsys):
    # rs3 is the default: trpo_replay-tiny_rs3 is trpo_replay-tiny; tiny_rs1 is not
    variants = {"tiny_rs3": {**TINY_TRPO_REPLAY, "replay_segments": 3}, "tiny_rs1": {**TINY_TRPO_REPLAY, "replay_segments": 1}}
    common = {"n_timesteps": 400, "seeds": [0], "envs": ["Pendulum-v1"]}
    suites = {
        "first": {**common, "algos": ["trpo_replay-tiny"]},
        "second": {**common, "algos": ["trpo_replay-tiny_rs3", "trpo_replay-tiny_rs1"]},
    }
    suites_file = write_suites_file(tmp_path / "suites.yml", suites, variants)
    results = tmp_path / "results"
    second = load_suite("second", suites_file)
    rs3, rs1 = second.runs
    assert rs3.training_key() == load_suite("first", suites_file).runs[0].training_key() != rs1.training_key()
    assert rs3.fingerprint() != load_suite("first", suites_file).runs[0].fingerprint()

    assert run_sweep(load_suite("first", suites_file), results, stream=io.StringIO()).done == 1
    source_dir = results / "first" / "trpo_replay-tiny" / "Pendulum-v1" / "seed_0"
    statuses = plan_sweep(second, results)
    assert [s.reusable for s in statuses] == [source_dir, None]
    assert [s.reusable for s in plan_sweep(second, results, reuse=False)] == [None, None]

    argv = ["benchmark", "run", "--suite", "second", "--suites-file", str(suites_file), "--results", str(results)]
    assert main(argv) == 0
    assert "1 run(s) done, 1 reused, 0 failed, 0 done before" in capsys.readouterr().out
    reused_dir = rs3.run_dir(results)
    source, reused = (json.loads((d / "summary.json").read_text()) for d in (source_dir, reused_dir))
    assert reused["reused_from"]["run_id"] == "first/trpo_replay-tiny/Pendulum-v1/seed_0"
    assert (
        reused["run_id"] == rs3.run_id
        and reused["fingerprint"] == rs3.fingerprint()
        and reused["label"] == "trpo_replay-tiny_rs3"
    )
    assert reused["final_eval"] == source["final_eval"] and (reused_dir / "monitor.csv").is_file()
    assert [s.state for s in plan_sweep(second, results)] == ["done", "done"]  # a copy is a finished run

    # The claim behind the copy: training that run gives the same results
    trained = execute_run(rs3, tmp_path / "trained", {"backend": "test"})
    assert trained["final_eval"]["returns"] == source["final_eval"]["returns"]
    np.testing.assert_array_equal(
        np.load(tmp_path / "trained" / "evaluations.npz")["results"], np.load(source_dir / "evaluations.npz")["results"]
    )

    out = tmp_path / "report"
    assert main(["benchmark", "report", "--results", str(results), "--out", str(out), "--suites-file", str(suites_file)]) == 0
    assert "second/trpo_replay-tiny_rs3/Pendulum-v1/seed_0 = first/trpo_replay-tiny" in (out / "second.md").read_text()

    # One sweep over both suites (second named first): first's run is second's rs3 run's twin, copied after it
    both = tmp_path / "both"
    argv = ["benchmark", "run", "--suite", "second", "first", "--suites-file", str(suites_file), "--results", str(both)]
    assert main([*argv, "--dry-run"]) == 0
    assert (
        "(the same computation as second/trpo_replay-tiny_rs3/Pendulum-v1/seed_0: copied after it)" in capsys.readouterr().out
    )
    assert main(argv) == 0
    captured = capsys.readouterr()
    assert "2 run(s) done, 1 reused, 0 failed" in captured.out and "twin   first/trpo_replay-tiny" in captured.err
    copied = json.loads((both / "first" / "trpo_replay-tiny" / "Pendulum-v1" / "seed_0" / "summary.json").read_text())
    assert copied["reused_from"]["run_id"] == rs3.run_id and copied["final_eval"] == source["final_eval"]


def test_a_sweep_of_several_suites_goes_seed_by_seed(tmp_path, capsys):
    argv = ["benchmark", "run", "--suite", "core", "replay", "--results", str(tmp_path), "--dry-run"]
    assert main([*argv, "--seeds", "1", "2"]) == 0
    lines = capsys.readouterr().out.splitlines()
    seeds = [int(line.split("seed_")[1][0]) for line in lines[:-1]]
    assert len(seeds) == 2 * (18 + 14) and seeds == sorted(seeds)
    assert {line.split()[1].split("/")[0] for line in lines[:-1]} == {"core", "replay"}
    # per seed, copies of a twin: replay's rs3 (= core's trpo_replay-paper), replay's chosen set (= core's
    # trpo_replay, the defaults), the set chosen before and segadv (= core's runs of them)
    assert lines[-1] == f"64 runs, 0 done, 16 to copy, 48 to run, in {tmp_path}"


def test_a_run_in_progress_in_another_sweep_is_left_alone(tmp_path):
    import socket
    import subprocess

    suites_file = write_suites_file(tmp_path / "s.yml", {})
    suite = make_custom_suite("busy", ["ppo"], ["CartPole-v1"], [0], 256, path=suites_file)
    run_dir = suite.runs[0].run_dir(tmp_path)
    run_dir.mkdir(parents=True)
    (run_dir / "monitor.csv").write_text("another sweep's run, half way\n")
    dead = subprocess.Popen(["true"])
    dead.wait()
    cases = [
        (os.getpid(), socket.gethostname(), "running"),  # a live process of this machine
        (dead.pid, socket.gethostname(), "incomplete"),  # its process is gone: rerun it
        (dead.pid, "another-machine", "running"),  # another machine's: cannot be checked, left alone
    ]
    for pid, hostname, state in cases:
        (run_dir / RUNNING_FILE).write_text(json.dumps({"pid": pid, "hostname": hostname, "started_at": 0.0}))
        assert plan_sweep(suite, tmp_path)[0].state == state, (pid, hostname)
    # a live pid of a marker written before this machine restarted is another process: the run is incomplete
    marker = {"pid": os.getpid(), "hostname": socket.gethostname(), "started_at": 0.0}
    for boot_id, state in (("before-the-restart", "incomplete"), (_boot_id(), "running")):
        (run_dir / RUNNING_FILE).write_text(json.dumps({**marker, "boot_id": boot_id}))
        assert plan_sweep(suite, tmp_path)[0].state == state, boot_id
    # ... and so is one whose process started at another time (a restarted container keeps the boot id)
    for pid_start, state in (("1", "incomplete"), (_pid_start(os.getpid()), "running")):
        (run_dir / RUNNING_FILE).write_text(json.dumps({**marker, "boot_id": _boot_id(), "pid_start": pid_start}))
        assert plan_sweep(suite, tmp_path)[0].state == state, pid_start
    stream = io.StringIO()
    progress = run_sweep(suite, tmp_path, stream=stream)
    assert progress.total == 0 and progress.busy == 1 and "running in another sweep (pid" in stream.getvalue()
    assert (run_dir / "monitor.csv").read_text() == "another sweep's run, half way\n"  # nothing lost


def test_a_twin_whose_run_another_sweep_took_is_left_alone(tmp_path):
    # (before: reported FAILED, "its twin failed", with no FAILED.json anywhere, and the sweep exited 1)
    suite = make_custom_suite("twins", ["ppo"], ["CartPole-v1"], [0, 1], 256, path=write_suites_file(tmp_path / "s.yml", {}))
    source, twin = suite.runs
    source.run_dir(tmp_path).mkdir(parents=True)
    marker = {"pid": os.getpid(), "hostname": socket.gethostname(), "started_at": 0.0}
    (source.run_dir(tmp_path) / RUNNING_FILE).write_text(json.dumps(marker))
    progress = SweepProgress("twins", 0, stream=io.StringIO())
    _copy_twins([RunStatus(twin, "new", twin_of=source.run_id)], suite, tmp_path, progress)
    assert progress.busy == 1 and progress.failed == 0 and not progress.failures
    (source.run_dir(tmp_path) / "FAILED.json").write_text("{}")  # its twin failed: not run, and said so
    _copy_twins([RunStatus(twin, "new", twin_of=source.run_id)], suite, tmp_path, progress)
    assert progress.failures == [twin.run_id]


def test_two_overlapping_sweeps_on_one_folder_lose_nothing(tmp_path, monkeypatch):
    """
    Sweep A was planned (both runs new) before sweep B, another process, finished the first run and started the
    second: when A gets to them it checks again under the folder's lock and leaves both alone.
    """
    import subprocess
    import sys
    import time

    suites_file = write_suites_file(
        tmp_path / "s.yml", {"overlap": {"n_timesteps": 256, "seeds": [0, 1], "envs": ["CartPole-v1"], "algos": ["ppo"]}}
    )
    results = tmp_path / "results"
    suite = load_suite("overlap", suites_file)
    first, second = (spec.run_dir(results) for spec in suite.runs)
    stale_plan = plan_sweep(suite, results)
    assert [status.state for status in stale_plan] == ["new", "new"]

    command = [sys.executable, "-m", "sb3_trpo_replay", "benchmark", "run", "--suite", "overlap", "--jobs", "1"]
    command += ["--suites-file", str(suites_file), "--results", str(results)]
    other = subprocess.Popen(command, cwd=tmp_path, env=subprocess_env(), stdout=subprocess.PIPE, stderr=subprocess.STDOUT)
    try:
        deadline = time.monotonic() + 240  # a polling limit, not a speed check
        while not ((first / "summary.json").is_file() and (second / RUNNING_FILE).is_file()):
            assert other.poll() is None and time.monotonic() < deadline, "sweep B did not get to its second run"
            time.sleep(0.05)
        finished = (first / "summary.json").stat().st_mtime_ns

        monkeypatch.setattr(sweep_module, "plan_sweep", lambda *args, **kwargs: stale_plan)
        stream = io.StringIO()
        progress = run_sweep(suite, results, stream=stream)
        counts = (progress.total, progress.done, progress.failed, progress.skipped, progress.busy)
        assert counts == (0, 0, 0, 1, 1), stream.getvalue()  # (one finished by B, one still running there)
        assert "finished by another sweep since this sweep was planned; left alone" in stream.getvalue()
        assert "running in another sweep (pid" in stream.getvalue()
        output, _ = other.communicate(timeout=240)
    finally:
        if other.poll() is None:
            other.kill()
    assert other.returncode == 0, output.decode()[-3000:]
    assert (first / "summary.json").stat().st_mtime_ns == finished
    for run_dir, spec in zip((first, second), suite.runs, strict=True):
        summary = json.loads((run_dir / "summary.json").read_text())
        assert summary["fingerprint"] == spec.fingerprint() and summary["sweep"]["command"].endswith(str(results))
        assert not (run_dir / "FAILED.json").exists() and not (run_dir / RUNNING_FILE).exists()
        assert (run_dir / "monitor.csv").is_file() and (run_dir / "evaluations.npz").is_file()


def test_cli_errors(tmp_path, capsys):
    for argv, message in (
        (["--suite", "core", "--n-timesteps", "1e3"], "--n-timesteps and the evaluation options are set by the suite"),
        (["--algo", "ppo"], "give --suite NAME, or --algo, --env and --n-timesteps"),
        (["--suite", "nope"], "nope"),
    ):
        assert main(["benchmark", "run", *argv]) == 2
        assert message in capsys.readouterr().err
    # runs named on the command line: a task Gymnasium does not know, a folder name of the suite file's, a
    # progress interval that would spin: one line each, nothing run
    custom = ["benchmark", "run", "--algo", "ppo", "-n", "256", "--results", str(tmp_path / "r")]
    for extra, message in (
        (["--env", "CartPol-v1"], "unknown Gymnasium environment 'CartPol-v1'"),
        (["--env", "CartPole-v1", "--name", "core"], "--name core: a suite of the suite file has that name"),
        (["--env", "CartPole-v1", "--progress-interval", "0"], "--progress-interval must be a positive number"),
    ):
        assert main([*custom, *extra]) == 2
        assert message in capsys.readouterr().err
    assert not (tmp_path / "r").exists()
    # the retired Ray backend: a message that names its tag and what replaces it, nothing run
    assert main(["benchmark", "run", "--suite", "core", "--backend", "ray", "--results", str(tmp_path / "r")]) == 2
    error = capsys.readouterr().err
    assert "git checkout ray-1" in error and "--shard" in error and not (tmp_path / "r").exists()
    assert main(["benchmark", "report", "--results", str(tmp_path)]) == 2
    assert f"no finished run under {tmp_path}" in capsys.readouterr().err
    assert main(["benchmark", "list", "--results", str(tmp_path)]) == 0
    assert "core: 90 runs" in capsys.readouterr().out


# ---------------------------------------------------------------------------------------------
# Report and statistics
# ---------------------------------------------------------------------------------------------


def test_diagnostics_summary_against_a_hand_count():
    # 10 iterations of 1000 steps; the first has no train/* keys yet (SB3 dumps before train())
    nan = float("nan")
    frame = pd.DataFrame(
        {
            "time/total_timesteps": np.arange(1, 11) * 1000,
            "train/kl": [nan, 0.05, 0.3, 0.02, 0.12, 0.08, 0.2, 0.01, 0.09, 0.15],
            "train/barrier_active": [nan, 0.0, 1.0, 0.0, 0.5, 0.0, 1.0, 0.0, 0.0, 0.5],
            "train/explained_variance": [nan, -1.0, 0.1, 0.5, 0.6, 0.7, 0.8, 0.9, 0.95, 0.99],
            "train/std_min": [nan, 1.0, 0.5, 0.25, 0.209, 0.22, 0.201, 0.2, 0.2, 0.2],
            "train/std_mean": [nan, 1.0, 0.8, 0.6, 0.5, 0.4, 0.3, 0.25, 0.22, 0.21],
        }
    )
    summary = report_module.diagnostics_summary(frame, kl_radius=0.1, min_std=0.2, from_steps=4000)
    # from 4000 steps on: kl 0.02 0.12 0.08 0.2 0.01 0.09 0.15, of which 3 are above 0.1
    assert summary["iterations"] == 7
    assert summary["kl_above_radius"] == pytest.approx(3 / 7)
    assert summary["kl_max"] == pytest.approx(0.2)
    assert summary["barrier_active"] == pytest.approx(2.0 / 7)
    assert summary["explained_variance_median"] == pytest.approx(0.8)
    # within 5% of 0.2 (<= 0.21), over the whole run: std_min at 5000 steps (0.209), std_mean at 10000 (0.21)
    assert summary["std_min_near_floor"] == 5000
    assert summary["std_mean_near_floor"] == 10000
    # A std that never gets there, unknown bounds and a log without the keys
    assert report_module.diagnostics_summary(frame.assign(**{"train/std_mean": 1.0}), 0.1, 0.2)["std_mean_near_floor"] is None
    unknown = report_module.diagnostics_summary(frame, kl_radius=None, min_std=None, from_steps=0)
    assert unknown["kl_above_radius"] is None and unknown["std_min_near_floor"] is None and unknown["iterations"] == 9
    bare = report_module.diagnostics_summary(frame[["time/total_timesteps"]], 0.1, 0.2)
    assert bare["iterations"] == 0 and bare["kl_max"] is None and bare["std_mean_near_floor"] is None
    assert bare["replay_kl_oldest"] is None and bare["replay_ess_oldest"] is None
    # the replay diagnostics of the oldest segment age in the log (age 2 here, age 1 ignored)
    replay = frame.assign(
        **{
            "replay/kl_age1": 9.0,
            "replay/kl_age2": [nan, 0.5, 0.4, 0.3, 0.2, 0.25, 0.35, 0.1, 0.15, 0.05],
            "replay/ess_age2": [nan, 0.1, 0.2, 0.9, 0.8, 0.7, 0.6, 0.5, 0.4, 0.3],
        }
    )
    summary = report_module.diagnostics_summary(replay, 0.1, 0.2, from_steps=4000)
    assert summary["replay_kl_oldest"] == pytest.approx(0.2)  # median of 0.3 0.2 0.25 0.35 0.1 0.15 0.05
    assert summary["replay_ess_oldest"] == pytest.approx(0.6)  # median of 0.9 0.8 0.7 0.6 0.5 0.4 0.3
    assert report_module.oldest_age_key(replay, "replay/ess_age*") == "replay/ess_age2"
    assert report_module.oldest_age_key(replay, "replay/clip_fraction") is None


def test_stats():
    values = np.array([5.0, 1.0, 2.0, 3.0, 4.0, 100.0, -50.0, 0.0])
    assert trimmed_mean(values) == pytest.approx(np.mean(np.sort(values)[2:6]))
    assert iqm([np.array([1.0, 2.0]), np.array([3.0, 4.0])]) == pytest.approx(2.5)
    mean, se, n = mean_and_standard_error([1.0, 2.0, 3.0])
    assert (mean, n) == (2.0, 3) and se == pytest.approx(np.std([1, 2, 3], ddof=1) / np.sqrt(3))
    assert mean_and_standard_error([4.0])[1] is None
    high, low = [np.array([10.0, 11.0, 12.0])], [np.array([0.0, 1.0, 2.0])]
    assert probability_of_improvement(high, low) == 1.0 and probability_of_improvement(low, high) == 0.0
    assert probability_of_improvement(high, high) == pytest.approx(0.5)
    point, lower, upper = bootstrap_iqm([np.arange(10.0), np.arange(10.0) + 1], reps=500)
    assert lower <= point <= upper
    point, lower, upper = bootstrap_probability_of_improvement(high, low, reps=200)
    assert point == lower == upper == 1.0
    normalized = normalize_per_task({"a": [np.array([0.0, 10.0])], "b": [np.array([5.0])]})
    np.testing.assert_allclose(normalized["a"][0], [0.0, 1.0])
    np.testing.assert_allclose(normalized["b"][0], [0.5])


def fake_run(results: Path, label: str, env_id: str, seed: int, final: float, speed: float) -> None:
    """A finished run's files with made-up numbers (what the report reads)."""
    algo = label.split("-")[0]
    run_dir = results / "fake" / label / env_id / f"seed_{seed}"
    run_dir.mkdir(parents=True)
    steps = np.arange(1, 51) * 2000
    with (run_dir / "monitor.csv").open("w") as file:
        file.write("#" + json.dumps({"t_start": 0, "env_id": env_id, "n_envs": 1}) + "\nr,l,t,steps,env\n")
        for step in steps:
            file.write(f"{final * step / steps[-1]},2000,{step / 1000},{step},0\n")
    summary = {
        "suite": "fake",
        "label": label,
        "algo": algo,
        "variant": None,
        "env_id": env_id,
        "seed": seed,
        "eval_seed": seed + 10_000,
        "n_timesteps": 100_000,
        "final_eval": {"mean": final},
        "eval_return_at": {"100000": final, "300000": None, "1000000": None},
        "train_return_last_100k": final / 2,
        "timing": {"env_steps_per_second": speed, "collect_share": 0.6, "train_share": 0.4},
        "peak_memory_mb": 400.0,
        "versions": {"rl_zoo3": "2.9.2", "git_commit": "abc"},
        "host": {"hostname": "test"},
        "sweep": {"jobs": 2},
        "config": {
            "evaluation": {"eval_freq": 50_000, "n_eval_episodes": 5, "n_final_eval_episodes": 10},
            "hyperparams_file": "/x/ppo.yml",
            "hyperparams_entry_note": "RL-Zoo has no Hopper-v5 entry: its tuned Hopper-v4 entry is used"
            if algo == "ppo" and env_id == "Hopper-v5"
            else None,
        },
    }
    (run_dir / "summary.json").write_text(json.dumps(summary))


def test_report_tables_and_plots(tmp_path):
    results = tmp_path / "results"
    finals = {"trpo_replay": [300.0, 320.0, 340.0], "ppo": [200.0, 210.0, 220.0], "trpo": [100.0, 400.0, 250.0]}
    for env_id in ("Hopper-v5", "Walker2d-v5"):
        for label, values in finals.items():
            for seed, final in enumerate(values):
                fake_run(results, label, env_id, seed, final, speed={"trpo_replay": 500.0, "ppo": 1000.0}.get(label, 800.0))
    out = tmp_path / "out"
    written = report_module.write_reports(results, out, bootstrap_reps=200)
    assert out / "fake.md" in written and out / "fake.json" in written
    text = (out / "fake.md").read_text()
    mean, se, _ = mean_and_standard_error(finals["trpo_replay"])
    # Mean +- standard error (seeds), best in bold, ratio to the best baseline, budget, throughput ratio to PPO
    assert f"**{mean:.1f} ± {se:.1f} (3)**" in text
    assert "| task | trpo_replay | ppo | trpo | trpo_replay / best baseline |" in text
    assert f"| {320 / 250:.2f} |" in text
    assert "Budget: 100k environment steps" in text and "Evaluation return at 100k steps" in text
    assert "500 (0.50x PPO)" in text and "Hopper-v4 entry is used" in text
    assert "P(trpo_replay > algorithm)" in text
    for name in ("curves_Hopper-v5.png", "curves_Walker2d-v5.png", "aggregate.png"):
        assert (out / "fake" / name).read_bytes().startswith(PNG_SIGNATURE), name
    numbers = json.loads((out / "fake.json").read_text())
    assert numbers["tables"]["final"]["Hopper-v5"]["cells"]["ppo"]["mean"] == pytest.approx(210.0)
    # trpo_replay is better than ppo on every seed of every task
    assert numbers["aggregate"]["probability_of_improvement"]["ppo"][0] == 1.0
    assert set(numbers["aggregate"]["iqm"]) == set(finals)
    assert "late_eval" not in numbers["tables"]  # no run has its evaluations.npz


def test_aggregate_leaves_out_an_algorithm_missing_a_task(tmp_path):
    # a third algorithm with runs on Hopper only: the aggregate keeps both tasks and leaves it out
    results = tmp_path / "results"
    finals = {"trpo_replay": [300.0, 320.0, 340.0], "ppo": [200.0, 210.0, 220.0]}
    for env_id in ("Hopper-v5", "Walker2d-v5"):
        for label, values in finals.items():
            for seed, final in enumerate(values):
                fake_run(results, label, env_id, seed, final, speed=500.0)
    report_module.write_reports(results, tmp_path / "before", bootstrap_reps=50)
    before = json.loads((tmp_path / "before" / "fake.json").read_text())["aggregate"]
    fake_run(results, "trpo", "Hopper-v5", 0, 1000.0, speed=500.0)
    report_module.write_reports(results, tmp_path / "out", bootstrap_reps=50)
    numbers = json.loads((tmp_path / "out" / "fake.json").read_text())["aggregate"]
    assert numbers["tasks"] == ["Hopper-v5", "Walker2d-v5"] and numbers["left_out"] == ["trpo"]
    assert set(numbers["iqm"]) == set(finals) and before["left_out"] == []
    # the left-out run moves nothing (not the normalisation either)
    for label in finals:
        assert numbers["iqm"][label][0] == pytest.approx(before["iqm"][label][0])
    markdown = (tmp_path / "out" / "fake.md").read_text()
    assert "Left out (no finished run on some of these tasks): trpo." in markdown
    # and every algorithm over the tasks where each has runs (Hopper-v5): trpo's one run is the best there
    every = numbers["every_label"]
    assert every["tasks"] == ["Hopper-v5"] and every["labels"] == [*finals, "trpo"]
    assert every["iqm"]["trpo"][0] == pytest.approx(1.0) and every["iqm"]["ppo"][0] < every["iqm"]["trpo_replay"][0]
    assert "Every algorithm over the 1 task(s) where each has runs (Hopper-v5)" in markdown
    assert "every_label" not in before


def test_report_late_evaluation_mean(tmp_path):
    # the mean of every periodic evaluation from 60% of the budget (100k) on, all episodes, the last one included
    results = tmp_path / "results"
    evaluations = {"trpo_replay": [10.0, 20.0, 30.0, 40.0, 50.0], "ppo": [5.0, 5.0, 1.0, 3.0, 8.0]}
    for label, means in evaluations.items():
        fake_run(results, label, "Hopper-v5", 0, means[-1], speed=500.0)
        rows = np.asarray(means)[:, None] + np.array([[-1.0, 1.0]])  # two episodes per evaluation
        np.savez(
            results / "fake" / label / "Hopper-v5" / "seed_0" / "evaluations.npz",
            timesteps=np.arange(1, 6) * 20_000,
            results=rows,
        )
    fake_run(results, "trpo", "Hopper-v5", 0, 7.0, speed=500.0)  # no evaluations.npz: no value
    report_module.write_reports(results, tmp_path / "out", bootstrap_reps=50)
    cells = json.loads((tmp_path / "out" / "fake.json").read_text())["tables"]["late_eval"]["Hopper-v5"]["cells"]
    assert cells["trpo_replay"]["values"] == [pytest.approx(40.0)] and cells["ppo"]["values"] == [pytest.approx(4.0)]
    assert cells["trpo"]["n"] == 0
    assert "## Mean periodic evaluation return over the last 40% of the budget" in (tmp_path / "out" / "fake.md").read_text()


def test_report_marks_partial_results(tmp_path):
    results = tmp_path / "results"
    for seed in range(3):
        fake_run(results, "trpo_replay", "Hopper-v5", seed, 300.0 + seed, speed=500.0)
    suite = {"envs": ["Hopper-v5", "Walker2d-v5"], "algos": ["trpo_replay", "ppo"], "seeds": [0, 1, 2], "n_timesteps": 100000}
    suites_file = write_suites_file(tmp_path / "s.yml", {"fake": suite})
    report_module.write_reports(results, tmp_path / "out", suites_file=suites_file, bootstrap_reps=50)
    assert "**Partial results: 3 of the suite's 12 runs have finished**" in (tmp_path / "out" / "fake.md").read_text()
    numbers = json.loads((tmp_path / "out" / "fake.json").read_text())
    assert (numbers["finished_runs"], numbers["planned_runs"]) == (3, 12)


def test_report_names_the_cpus_that_machine_json_records(tmp_path):
    results = tmp_path / "results"
    for seed in range(2):
        fake_run(results, "trpo_replay", "Hopper-v5", seed, 300.0, speed=500.0)
    cpu = {"model name": "AMD X", "cpu family": "26", "model": "2"}
    (results / "fake" / "trpo_replay" / "Hopper-v5" / "seed_0" / "machine.json").write_text(json.dumps(cpu))
    report_module.write_reports(results, tmp_path / "out", bootstrap_reps=50)
    text = (tmp_path / "out" / "fake.md").read_text()
    assert "Runs measured on 2 machine(s) (test: AMD X, family 26 model 2, test: CPU not recorded)" in text


def test_a_finished_run_is_stale_when_its_training_differs(tmp_path):
    """Stale: the hyper-parameters in effect (entry plus variant) differ, or the summary does not match its spec."""
    from sb3_trpo_replay.benchmark.suites import Suite

    def spec(entry, overrides):
        return RunSpec("s", "trpo_replay", "v", "Pendulum-v1", 0, 100, overrides=overrides, hyperparams=entry)

    made = spec({"n_steps": 100, "gamma": 0.99}, {"gamma": 0.9})
    run_dir = made.run_dir(tmp_path)
    run_dir.mkdir(parents=True)
    summary = {"status": "done", "spec": made.to_dict(), "fingerprint": made.fingerprint()}
    (run_dir / "summary.json").write_text(json.dumps(summary))

    def stale(now):
        (status,) = plan_sweep(Suite(name="s", runs=[now]), tmp_path, reuse=False)
        assert status.state == "done"
        return status.stale

    assert not stale(made)
    # the entry under the variant changed where the variant sets the value: the same training
    assert not stale(spec({"n_steps": 100, "gamma": 0.95}, {"gamma": 0.9}))
    assert stale(spec({"n_steps": 200, "gamma": 0.99}, {"gamma": 0.9}))  # changed where it does not
    assert stale(spec({"n_steps": 100, "gamma": 0.99}, {"gamma": 0.8}))
    (run_dir / "summary.json").write_text(json.dumps({**summary, "fingerprint": "edited"}))
    assert stale(made)
