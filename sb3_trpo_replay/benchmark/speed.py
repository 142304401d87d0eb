"""
``benchmark speed``: training throughput of TRPOReplay against RL-Zoo's PPO and TRPO (and SB3's defaults). Every
measurement trains one agent briefly in a fresh process pinned to one core (two for the ``-subproc`` case), with one
torch thread; the cases run interleaved, their order rotated each repetition, so that a machine's load falls on all
of them alike, and the report gives medians of ratios measured in the same repetition.
"""

from __future__ import annotations

import contextlib
import io
import os
import platform
import statistics
import sys
import tempfile
import time
from collections.abc import Callable, Iterable, Mapping, Sequence
from concurrent.futures import ProcessPoolExecutor
from dataclasses import asdict, dataclass, field
from multiprocessing import get_context
from pathlib import Path
from typing import Any

from sb3_trpo_replay.atomic import atomic_path, json_safe, write_json_atomic
from sb3_trpo_replay.benchmark.tables import markdown_table, number_text
from sb3_trpo_replay.hyperparams import ALGO_NAME

#: The label of the raw env rate (random actions, no agent)
RAW_ENV = "env-random-actions"
#: The label every other rate is compared with
REFERENCE = "trpo"
#: The label whose collection rate the envs-scaling cases are compared with
SCALING_REFERENCE = ALGO_NAME


@dataclass(frozen=True)
class SpeedCase:
    """
    One way to train that the speed benchmark measures.

    :param algo: ``trpo_replay``, a zoo algorithm, or :data:`RAW_ENV` (random actions)
    :param overrides: hyper-parameters over the RL-Zoo entry (``hyperparams/trpo_replay.yml`` for TRPOReplay);
        for :data:`RAW_ENV` only ``n_envs``
    :param vec_env: ``dummy`` or ``subproc`` (for :data:`RAW_ENV`: ``dummy`` with one env is the bare ``gym.make``
        env, anything else a ``make_vec_env`` vectorised env stepped with random actions)
    :param sb3_defaults: built as ``ALGO("MlpPolicy", env)`` with SB3's defaults and one env, not from RL-Zoo
    """

    label: str
    algo: str
    overrides: Mapping[str, Any] = field(default_factory=dict)
    vec_env: str = "dummy"
    sb3_defaults: bool = False
    n_cpus: int = 1


#: The cases of a default run: TRPOReplay as configured (1 env), with the paper's 100 critic steps instead of the
#: defaults' 30, with 2 envs of half the steps (the same 1000 steps per segment) in one process and in two, the
#: zoo's tuned PPO and TRPO, SB3's defaults, the raw env, and the raw env behind ``SubprocVecEnv`` with 1 and 2
#: envs (what subprocess envs cost and give with no agent at all: the ceiling of the ``-subproc`` case)
DEFAULT_CASES: dict[str, SpeedCase] = {
    case.label: case
    for case in (
        SpeedCase(ALGO_NAME, ALGO_NAME),
        SpeedCase(f"{ALGO_NAME}-vf100", ALGO_NAME, {"n_vf_updates": 100}),
        SpeedCase(f"{ALGO_NAME}-2envs", ALGO_NAME, {"n_envs": 2, "n_steps": 500}),
        SpeedCase(f"{ALGO_NAME}-2envs-subproc", ALGO_NAME, {"n_envs": 2, "n_steps": 500}, vec_env="subproc", n_cpus=2),
        SpeedCase("trpo", "trpo"),
        SpeedCase("ppo", "ppo"),
        SpeedCase("trpo-sb3-defaults", "trpo", sb3_defaults=True),
        SpeedCase("ppo-sb3-defaults", "ppo", sb3_defaults=True),
        SpeedCase(RAW_ENV, RAW_ENV),
        SpeedCase(f"{RAW_ENV}-subproc", RAW_ENV, {"n_envs": 1}, vec_env="subproc", n_cpus=2),
        SpeedCase(f"{RAW_ENV}-2envs-subproc", RAW_ENV, {"n_envs": 2}, vec_env="subproc", n_cpus=2),
    )
}


def _pin(n_cpus: int) -> list[int]:
    """Pin this process (and the processes it starts) to the first ``n_cpus`` cores it may use."""
    available = sorted(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else []
    if available:
        os.sched_setaffinity(0, available[:n_cpus])
    return available[:n_cpus]


def _raw_env_rate(case: SpeedCase, env_id: str, n_timesteps: int, seed: int) -> dict[str, Any]:
    n_envs = int(case.overrides.get("n_envs", 1))
    if case.vec_env != "dummy" or n_envs != 1:
        return _raw_vec_env_rate(env_id, n_envs, case.vec_env, n_timesteps, seed)
    import gymnasium as gym

    env = gym.make(env_id)
    env.action_space.seed(seed)
    env.reset(seed=seed)
    start = time.perf_counter()
    for _ in range(n_timesteps):
        _, _, terminated, truncated, _ = env.step(env.action_space.sample())
        if terminated or truncated:
            env.reset()
    elapsed = time.perf_counter() - start
    env.close()
    return {"num_timesteps": n_timesteps, "learn_time_s": elapsed, "steps_per_s": n_timesteps / elapsed}


def _raw_vec_env_rate(env_id: str, n_envs: int, vec_env: str, n_timesteps: int, seed: int) -> dict[str, Any]:
    """The rate of ``make_vec_env``'s env (as the training cases build it) stepped with random actions."""
    import numpy as np
    from stable_baselines3.common.env_util import make_vec_env
    from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv

    env = make_vec_env(env_id, n_envs=n_envs, seed=seed, vec_env_cls=SubprocVecEnv if vec_env == "subproc" else DummyVecEnv)
    env.action_space.seed(seed)
    env.reset()
    for _ in range(10):  # the workers' first steps (their imports are done, their caches not warm)
        env.step(np.stack([env.action_space.sample() for _ in range(n_envs)]))
    steps, start = 0, time.perf_counter()
    while steps < n_timesteps:
        env.step(np.stack([env.action_space.sample() for _ in range(n_envs)]))
        steps += n_envs
    elapsed = time.perf_counter() - start
    env.close()
    return {"num_timesteps": steps, "n_envs": n_envs, "learn_time_s": elapsed, "steps_per_s": steps / elapsed}


def _build(case: SpeedCase, env_id: str, n_timesteps: int, seed: int, work_dir: Path) -> tuple[Any, Callable[[], None]]:
    """The agent and a function that trains it for the budget (and closes what it built)."""
    from stable_baselines3.common.callbacks import CallbackList
    from stable_baselines3.common.env_util import make_vec_env
    from stable_baselines3.common.utils import set_random_seed

    if case.sb3_defaults:
        from rl_zoo3.utils import ALGOS

        env = make_vec_env(env_id, n_envs=1, seed=seed)
        algo_class: Any = ALGOS[case.algo]
        model = algo_class("MlpPolicy", env, seed=seed, device="cpu")

        def learn() -> None:
            model.learn(n_timesteps)
            env.close()

        return model, learn

    from sb3_trpo_replay.benchmark.runner import build_zoo_run
    from sb3_trpo_replay.benchmark.suites import DEFAULT_SETTINGS, make_runs

    settings = {**DEFAULT_SETTINGS, "save_model": False, "vec_env": case.vec_env}
    (spec,) = make_runs("speed", [(case.algo, None, dict(case.overrides), [env_id])], [seed], n_timesteps, settings)
    set_random_seed(seed)
    with contextlib.chdir(work_dir):
        built = build_zoo_run(spec, work_dir)
    built.eval_env.close()

    def learn_zoo() -> None:
        built.learn(CallbackList([]))
        built.model.get_env().close()

    return built.model, learn_zoo


def measure(case_data: dict[str, Any], env_id: str, n_timesteps: int, seed: int) -> dict[str, Any]:
    """Train one case (``asdict(SpeedCase)``) for the budget in this process (pinned, one torch thread) and time it."""
    import torch as th

    case = SpeedCase(**case_data)
    cpus = _pin(case.n_cpus)
    th.set_num_threads(1)
    result: dict[str, Any] = {"label": case.label, "env_id": env_id, "seed": seed, "cpus": cpus}
    if case.algo == RAW_ENV:
        from sb3_trpo_replay.minatar import register_minatar_envs

        register_minatar_envs()  # (the agents' cases register them as the runner builds them)
        return {**result, **_raw_env_rate(case, env_id, n_timesteps, seed)}

    from stable_baselines3.common.logger import configure as configure_logger

    from sb3_trpo_replay.benchmark.runner import PhaseTimers, instrument

    with (
        tempfile.TemporaryDirectory(prefix="sb3-trpo-replay-speed-") as tmp,
        contextlib.redirect_stdout(io.StringIO()),  # RL-Zoo prints the hyper-parameters
    ):
        model, learn = _build(case, env_id, n_timesteps, seed, Path(tmp))
        # a logger of our own: SB3's default would leave an empty SB3-* folder in the system's temporary folder
        model.set_logger(configure_logger(tmp, [""]))
        timers = PhaseTimers()
        start = time.perf_counter()
        with instrument(model, timers):
            learn()
        elapsed = time.perf_counter() - start
    steps = int(model.num_timesteps)
    return {
        **result,
        "num_timesteps": steps,
        "n_envs": int(model.n_envs),
        "learn_time_s": elapsed,
        "collect_time_s": timers.collect,
        "train_time_s": timers.train,
        "steps_per_s": steps / elapsed,
        "collect_steps_per_s": steps / max(timers.collect, 1e-12),
        "train_s_per_1k_steps": 1000.0 * timers.train / steps,
    }


def _measure_in_child(case: SpeedCase, env_id: str, n_timesteps: int, seed: int) -> dict[str, Any]:
    """:func:`measure` in a fresh process (nothing warm, nothing shared with the other cases)."""
    with ProcessPoolExecutor(max_workers=1, mp_context=get_context("spawn")) as pool:
        return pool.submit(measure, asdict(case), env_id, n_timesteps, seed).result()


def _host() -> dict[str, Any]:
    from sb3_trpo_replay.benchmark.runner import collect_versions

    return {
        "platform": platform.platform(),
        "processor": platform.processor() or platform.machine(),
        "cpu_count": os.cpu_count(),
        "python": sys.version.split()[0],
        "versions": collect_versions(),
    }


def run_speed_benchmark(
    env_ids: Sequence[str],
    cases: Sequence[SpeedCase],
    n_timesteps: int,
    repeats: int,
    out_dir: Path,
    seed: int = 0,
    command: str | None = None,
) -> dict[str, Any]:
    """
    Measure every case on every task ``repeats`` times, interleaved; write ``OUT/speed.partial.json`` after each
    measurement (a stopped run keeps what it measured there, and an earlier report stays whole) and ``OUT/speed.json``
    and ``OUT/speed.md`` at the end. Return the content of ``speed.json``.
    """
    out_dir.mkdir(parents=True, exist_ok=True)
    data: dict[str, Any] = {
        "schema_version": 1,
        "command": command,
        "n_timesteps": n_timesteps,
        "repeats": repeats,
        "seed": seed,
        "env_ids": list(env_ids),
        "cases": [json_safe(asdict(case)) for case in cases],
        "host": _host(),
        "load_average_start": list(os.getloadavg()),
        "started_at": time.time(),
        "measurements": [],
    }
    for repeat in range(repeats):
        for env_id in env_ids:
            shift = repeat % len(cases)
            for case in [*cases[shift:], *cases[:shift]]:
                result = _measure_in_child(case, env_id, n_timesteps, seed + repeat)
                result["repeat"] = repeat
                data["measurements"].append(result)
                write_json_atomic(out_dir / "speed.partial.json", json_safe(data))
                print(f"[{repeat + 1}/{repeats}] {env_id:16s} {case.label:28s} {result['steps_per_s']:8.0f} steps/s")
    data.update(load_average_end=list(os.getloadavg()), finished_at=time.time())
    data["summary"] = speed_summary(data)
    write_json_atomic(out_dir / "speed.json", json_safe(data))
    write_speed_report(data, out_dir / "speed.md")
    (out_dir / "speed.partial.json").unlink(missing_ok=True)
    return data


def _median(values: Iterable[float]) -> float | None:
    values = list(values)
    return statistics.median(values) if values else None


def _paired_ratios(by_repeat: dict[int, dict[str, Any]], label: str, reference: str, key: str) -> list[float]:
    """Rate of ``label`` over rate of ``reference`` (``key``), per repetition in which both were measured."""
    pairs = [(row[label], row[reference]) for row in by_repeat.values() if label in row and reference in row]
    return [rate[key] / reference_rate[key] for rate, reference_rate in pairs if rate.get(key) and reference_rate.get(key)]


def speed_summary(data: dict[str, Any]) -> dict[str, Any]:
    """
    Per task and case of ``speed.json``'s content: the median rates and the medians of the ratios measured in the
    same repetition (to sb3-contrib TRPO, to the raw env, and for collection to TRPOReplay with one env).
    """
    summary: dict[str, Any] = {}
    for env_id in data["env_ids"]:
        by_repeat: dict[int, dict[str, Any]] = {}
        for m in data["measurements"]:
            if m["env_id"] == env_id:
                by_repeat.setdefault(m["repeat"], {})[m["label"]] = m
        labels = list(dict.fromkeys(m["label"] for row in by_repeat.values() for m in row.values()))
        rows = summary[env_id] = {}
        for label in labels:
            runs = [row[label] for row in by_repeat.values() if label in row]
            rows[label] = {
                "n": len(runs),
                "steps_per_s": _median(m["steps_per_s"] for m in runs),
                "steps_per_s_min": min(m["steps_per_s"] for m in runs),
                "steps_per_s_max": max(m["steps_per_s"] for m in runs),
                "collect_steps_per_s": _median(m["collect_steps_per_s"] for m in runs if "collect_steps_per_s" in m),
                "train_s_per_1k_steps": _median(m["train_s_per_1k_steps"] for m in runs if "train_s_per_1k_steps" in m),
                "ratio_to_trpo": _median(_paired_ratios(by_repeat, label, REFERENCE, "steps_per_s")),
                "share_of_raw_env": _median(_paired_ratios(by_repeat, label, RAW_ENV, "steps_per_s")),
                "collect_ratio_to_1env": _median(_paired_ratios(by_repeat, label, SCALING_REFERENCE, "collect_steps_per_s")),
            }
    return summary


def write_speed_report(data: dict[str, Any], path: Path) -> None:
    """Write ``speed.md`` from ``speed.json``'s content: one table per task, the ratios first."""
    summary = data.get("summary") or speed_summary(data)
    versions = data["host"]["versions"]
    lines = [
        "# Training throughput",
        "",
        "Env steps per second of `learn()` for a short budget, every case in a fresh process pinned to the same core "
        "(two cores for `-subproc`), one torch thread, the cases interleaved and their order rotated each "
        "repetition. **Ratios are medians of rates measured in the same repetition**; absolute rates depend on "
        "the machine and its load and are given only for orientation.",
        "",
        f"- Command: `{data.get('command') or 'python -m sb3_trpo_replay benchmark speed'}`",
        f"- Budget: {data['n_timesteps']} steps per measurement, {data['repeats']} repetitions, seed {data['seed']} "
        "+ repetition",
        f"- Machine: {data['host']['processor']}, {data['host']['cpu_count']} cores, {data['host']['platform']}; "
        f"load average (1, 5, 15 min) {_loads(data.get('load_average_start'))} at the start, "
        f"{_loads(data.get('load_average_end'))} at the end",
        f"- Versions: sb3-trpo-replay {versions.get('sb3-trpo-replay')} (git {versions.get('git_commit')}), "
        f"stable-baselines3 {versions.get('stable-baselines3')}, sb3-contrib {versions.get('sb3-contrib')}, "
        f"rl_zoo3 {versions.get('rl_zoo3')}, torch {versions.get('torch')}",
        "",
        "Cases: `trpo_replay` is `hyperparams/trpo_replay.yml`'s entry (1 env); `-vf100` the same with the "
        "paper's `n_vf_updates: 100` (the defaults: 30); `-2envs` the same with `n_envs: 2, "
        "n_steps: 500` (1000 steps per segment, as with 1 env), `-subproc` with `SubprocVecEnv`; `trpo` and `ppo` "
        "are RL-Zoo's tuned entries (TRPO: 2 envs and VecNormalize); `-sb3-defaults` are `ALGO('MlpPolicy', env)`; "
        f"`{RAW_ENV}` is the task alone (`gym.make`, random actions), the ceiling; `{RAW_ENV}-subproc` and "
        f"`{RAW_ENV}-2envs-subproc` the same behind `make_vec_env`'s `SubprocVecEnv` with 1 and 2 envs "
        "(no agent: what the vectorised envs alone cost and give).",
        "",
    ]
    header = ["case", "steps/s vs trpo", "share of raw env rate", "steps/s (median, min-max)", "collection steps/s"]
    header += ["collection vs trpo_replay", "train s per 1k steps", "n"]
    for env_id, rows in summary.items():
        table = [
            [
                label,
                number_text(row["ratio_to_trpo"], ".2f", "-", "x"),
                number_text(row["share_of_raw_env"], ".2f", "-"),
                f"{row['steps_per_s']:.0f} ({row['steps_per_s_min']:.0f}-{row['steps_per_s_max']:.0f})",
                number_text(row["collect_steps_per_s"], ".0f", "-"),
                number_text(row["collect_ratio_to_1env"], ".2f", "-", "x"),
                number_text(row["train_s_per_1k_steps"], ".3f", "-"),
                row["n"],
            ]
            for label, row in rows.items()
        ]
        lines += [f"## {env_id}", "", *markdown_table(header, table), ""]
    with atomic_path(path) as tmp:
        tmp.write_text("\n".join(lines))


def _loads(values: Sequence[float] | None) -> str:
    return "?" if not values else ", ".join(f"{value:.1f}" for value in values)
