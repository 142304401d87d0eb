"""
One benchmark run: build the agent with RL-Zoo's ``ExperimentManager`` (TRPOReplay as ``train`` builds it, a
baseline from the zoo's tuned hyper-parameters), train it with the common evaluation protocol, time its phases and
write its results into its folder, ``summary.json`` last (the layout is in ``docs/benchmarks/README.md``).
"""

from __future__ import annotations

import argparse
import contextlib
import json
import os
import platform
import re
import resource
import socket
import subprocess
import sys
import time
import traceback
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import torch as th
import yaml
from stable_baselines3.common.callbacks import EvalCallback
from stable_baselines3.common.evaluation import evaluate_policy
from stable_baselines3.common.logger import configure as configure_logger
from stable_baselines3.common.utils import set_random_seed
from stable_baselines3.common.vec_env import VecNormalize, sync_envs_normalization

from sb3_trpo_replay.atomic import json_safe, write_json_atomic
from sb3_trpo_replay.benchmark.logs import EVALUATIONS_FILE, MONITOR_FILE, by_step
from sb3_trpo_replay.benchmark.suites import RunSpec, check_retired, without_retired
from sb3_trpo_replay.hyperparams import ALGO_NAME, merge_overrides
from sb3_trpo_replay.plotting import monitor_episodes

SUMMARY_FILE = "summary.json"
FAILED_FILE = "FAILED.json"
LOG_FILE = "log.txt"
#: Budgets at which the summary (and the report) give the return
CHECKPOINTS = (100_000, 300_000, 1_000_000)
#: Window of the training-return summaries, in environment steps
LAST_STEPS_WINDOW = 100_000
#: Window of the training return "at" a checkpoint, in environment steps
CHECKPOINT_WINDOW = 50_000
#: Packages whose versions every summary records
VERSION_PACKAGES = ("sb3-trpo-replay", "stable-baselines3", "sb3-contrib", "rl_zoo3", "torch", "gymnasium", "mujoco", "numpy")


def _git(repo: Path, *args: str) -> str:
    command = ["git", "-C", str(repo), *args]
    return subprocess.run(command, capture_output=True, text=True, timeout=10, check=True).stdout.strip()


def collect_versions() -> dict[str, Any]:
    """The versions of the packages that matter for the results, Python, the platform and this checkout's commit."""
    from importlib.metadata import PackageNotFoundError, version

    versions: dict[str, Any] = dict.fromkeys(VERSION_PACKAGES)  # None: not installed
    for name in VERSION_PACKAGES:
        with contextlib.suppress(PackageNotFoundError):
            versions[name] = version(name)
    versions.update(
        python=platform.python_version(), platform=platform.platform(), git_commit=None, git_dirty=None, git_tags=None
    )
    repo = Path(__file__).resolve().parents[2]
    if (repo / ".git").exists():
        with contextlib.suppress(OSError, subprocess.SubprocessError):
            commit = _git(repo, "rev-parse", "HEAD")
            dirty = bool(_git(repo, "status", "--porcelain", "--untracked-files=no"))
            tags = _git(repo, "tag", "--points-at", "HEAD").split()
            versions.update(git_commit=commit or None, git_dirty=dirty, git_tags=sorted(tags))
    return versions


def host_info() -> dict[str, Any]:
    return {
        "hostname": socket.gethostname(),
        "cpu_count": os.cpu_count(),
        "processor": platform.processor() or platform.machine(),
    }


@dataclass
class PhaseTimers:
    """Seconds spent in ``collect_rollouts`` (evaluations included), ``train`` and the evaluations."""

    collect: float = 0.0
    train: float = 0.0
    periodic_eval: float = 0.0
    final_eval: float = 0.0
    n_collect_calls: int = 0
    n_train_calls: int = 0


@contextlib.contextmanager
def instrument(model: Any, timers: PhaseTimers) -> Iterator[None]:
    """
    Time ``model.collect_rollouts`` and ``model.train`` into ``timers`` by shadowing them on the instance (SB3's
    ``learn`` loops call both through ``self``); removed on exit, so that ``model.save()`` is not affected.
    """

    def timed(method: Callable[..., Any], phase: str) -> Callable[..., Any]:
        def wrapper(*args: Any, **kwargs: Any) -> Any:
            start = time.perf_counter()
            try:
                return method(*args, **kwargs)
            finally:
                setattr(timers, phase, getattr(timers, phase) + time.perf_counter() - start)
                setattr(timers, f"n_{phase}_calls", getattr(timers, f"n_{phase}_calls") + 1)

        return wrapper

    model.collect_rollouts = timed(model.collect_rollouts, "collect")
    model.train = timed(model.train, "train")
    try:
        yield
    finally:
        del model.collect_rollouts
        del model.train


class BenchmarkEvalCallback(EvalCallback):
    """
    SB3's ``EvalCallback`` on the benchmark's protocol: a deterministic evaluation every ``eval_freq`` environment
    steps (all envs together, where SB3 counts calls) before the budget, and :meth:`evaluate` once more after
    training. The training env's ``VecNormalize`` statistics are synced into the frozen evaluation env first
    (TRPOReplay keeps its own in its policy, which does not update them when it predicts). Results stay in SB3's
    lists: nothing goes to the model's logger (``progress.csv`` holds training iterations only).
    """

    def __init__(self, eval_env: Any, eval_freq: int, n_eval_episodes: int, total_timesteps: int, timers: PhaseTimers) -> None:
        super().__init__(eval_env, n_eval_episodes=n_eval_episodes, eval_freq=eval_freq, deterministic=True, verbose=0)
        self.total_timesteps = total_timesteps
        self.timers = timers
        self.next_eval = eval_freq

    def _on_step(self) -> bool:
        if self.next_eval <= self.num_timesteps < self.total_timesteps:
            start = time.perf_counter()
            self.evaluate(self.n_eval_episodes)
            self.timers.periodic_eval += time.perf_counter() - start
            self.next_eval = (self.num_timesteps // self.eval_freq + 1) * self.eval_freq
        return True

    def evaluate(self, n_episodes: int) -> tuple[list[float], list[int]]:
        """Run ``n_episodes``; their returns and lengths are returned and appended to the lists, at the current step."""
        if self.training_env is not None:
            sync_envs_normalization(self.training_env, self.eval_env)
        returns, lengths = evaluate_policy(
            self.model,
            self.eval_env,
            n_eval_episodes=n_episodes,
            deterministic=self.deterministic,
            return_episode_rewards=True,
            warn=self.warn,
        )
        returns_list = [float(r) for r in np.asarray(returns).ravel()]
        lengths_list = [int(n) for n in np.asarray(lengths).ravel()]
        self.evaluations_timesteps.append(int(self.num_timesteps))
        self.evaluations_results.append(returns_list)
        self.evaluations_length.append(lengths_list)
        self.last_mean_reward = float(np.mean(returns_list))
        return returns_list, lengths_list


@dataclass
class BuiltRun:
    """An agent ready to train: ``learn(callback)`` trains it for the budget; the summary records ``config``."""

    model: Any
    eval_env: Any
    learn: Callable[[Any], None]
    config: dict[str, Any] = field(default_factory=dict)
    n_envs: int = 1


def find_zoo_entry(entries: dict[str, Any], env_id: str, fallback: str | None = None) -> tuple[str, str | None]:
    """
    The key of the entry of an RL-Zoo hyper-parameter file that serves a task, and a note for the report (``None``
    for its own entry): its own, else the newest older version's (-v4 for -v5), else ``fallback`` (the suite's
    ``zoo_fallback_entry``, e.g. ``Ant-v4``, the zoo's MuJoCo defaults), else the untuned ``default``.
    """
    if env_id in entries:
        return env_id, None
    if match := re.fullmatch(r"(.+)-v(\d+)", env_id):
        base, version = match.group(1), int(match.group(2))
        pattern = re.compile(re.escape(base) + r"-v(\d+)")
        if older := [int(m.group(1)) for m in map(pattern.fullmatch, map(str, entries)) if m and int(m.group(1)) < version]:
            entry = f"{base}-v{max(older)}"
            return entry, f"RL-Zoo has no {env_id} entry: its tuned {entry} entry is used"
    if fallback is not None:
        if fallback not in entries:
            raise KeyError(f"no RL-Zoo hyper-parameters for {env_id}, and no {fallback!r} entry (zoo_fallback_entry)")
        return fallback, f"RL-Zoo has no entry for {env_id}: its {fallback} entry (zoo_fallback_entry) is used"
    if "default" in entries:
        return "default", f"RL-Zoo has no entry for {env_id}: its untuned `default` entry is used"
    raise KeyError(f"no RL-Zoo hyper-parameters for {env_id}")


#: Tasks that RL-Zoo has no entries for, served by :func:`minatar_zoo_entry`
MINATAR_PREFIX = "MinAtar/"
#: ``policy_kwargs`` item that makes a policy use MinAtar's network (RL-Zoo evaluates the string in its module)
MINATAR_FEATURES = "features_extractor_class=__import__('sb3_trpo_replay.minatar', fromlist=['MinAtarCNN']).MinAtarCNN"


def minatar_zoo_entry(entries: dict[str, Any], n_timesteps: int) -> tuple[dict[str, Any], str]:
    """
    A baseline's entry for a MinAtar task (RL-Zoo has none), and a note for the report: its tuned ``atari`` entry
    (else the algorithm's defaults) with ``MinAtarImage`` in place of ``AtariWrapper``, no frame stack (MinAtar's
    channels already show motion) and ``MinAtarCNN`` in place of ``NatureCNN`` (which needs 36x36 images).
    """
    entry = dict(entries.get("atari") or {})
    note = (
        "RL-Zoo has no MinAtar entry: its tuned `atari` entry is used"
        if entry
        else "RL-Zoo has no MinAtar or Atari entry: the algorithm's defaults are used"
    )
    entry.pop("frame_stack", None)
    entry.update(env_wrapper=["sb3_trpo_replay.minatar.MinAtarImage"], policy="CnnPolicy", n_timesteps=n_timesteps)
    policy_kwargs = str(entry.get("policy_kwargs") or "dict()").strip()
    if not (policy_kwargs.startswith("dict(") and policy_kwargs.endswith(")")):
        raise ValueError(f"cannot add MinAtar's network to policy_kwargs {policy_kwargs!r}")
    inner = policy_kwargs[len("dict(") : -1].strip()
    entry["policy_kwargs"] = f"dict({inner + ', ' if inner else ''}{MINATAR_FEATURES})"
    return entry, note + ", with MinAtarImage in place of AtariWrapper, no frame stack and MinAtarCNN features"


def zoo_config_file(algo: str) -> Path:
    """The installed ``rl_zoo3`` package's ``hyperparams/ALGO.yml``."""
    import rl_zoo3

    return Path(rl_zoo3.__file__).resolve().parent / "hyperparams" / f"{algo}.yml"


def _write_zoo_file(spec: RunSpec, run_dir: Path, entry: dict[str, Any]) -> Path:
    """``RUN_DIR/zoo/ALGO.yml``: a hyper-parameter file for RL-Zoo with one entry, the task's."""
    config_path = run_dir / "zoo" / f"{spec.algo}.yml"
    config_path.parent.mkdir(parents=True, exist_ok=True)
    config_path.write_text(yaml.safe_dump({spec.env_id: entry}, sort_keys=True))
    return config_path


def _zoo_entry(spec: RunSpec, run_dir: Path) -> tuple[Path, str, str | None, dict[str, Any] | None]:
    """
    The hyper-parameter file for RL-Zoo (a baseline's own; TRPOReplay's entry, resolved when the sweep was planned,
    in ``RUN_DIR/zoo``), the entry for the task, its note and the variant's values as ``--hyperparams`` (merged).
    """
    if spec.algo == ALGO_NAME:
        if spec.hyperparams is None:
            raise ValueError(f"{spec.run_id}: the {ALGO_NAME} entry was not resolved")
        config_path = _write_zoo_file(spec, run_dir, without_retired(spec.hyperparams, spec.run_id))
    else:
        config_path = zoo_config_file(spec.algo)
    entries = yaml.safe_load(config_path.read_text()) or {}
    minatar_note = None
    if spec.algo != ALGO_NAME and spec.env_id.startswith(MINATAR_PREFIX) and spec.env_id not in entries:
        entry, minatar_note = minatar_zoo_entry(entries, spec.n_timesteps)
        config_path = _write_zoo_file(spec, run_dir, entry)
        entries = {spec.env_id: entry}
    entry_id, entry_note = find_zoo_entry(entries, spec.env_id, spec.zoo_fallback_entry if spec.algo != ALGO_NAME else None)
    custom = None
    overrides = check_retired(spec)  # (the paper variant spells retired options at their neutral values)
    if overrides:
        merged = merge_overrides(dict(entries[entry_id]), overrides)
        custom = {key: merged[key] for key in overrides}
    return config_path, entry_id, minatar_note or entry_note, custom


def _zoo_manager(spec: RunSpec, run_dir: Path, config_path: Path, entry_id: str, custom: dict[str, Any] | None) -> Any:
    """RL-Zoo's ``ExperimentManager`` as ``rl_zoo3.train`` makes it, but for the entry read and the folders written."""
    from huggingface_sb3 import EnvironmentName
    from rl_zoo3.exp_manager import ExperimentManager

    class Manager(ExperimentManager):
        def read_hyperparameters(self) -> tuple[dict[str, Any], dict[str, Any]]:
            # Look the chosen entry up instead of the task's id (the rest of RL-Zoo's method is unchanged)
            real_name = self.env_name
            self.env_name = EnvironmentName(entry_id)
            try:
                return super().read_hyperparameters()
            finally:
                self.env_name = real_name

    args = argparse.Namespace(
        algo=spec.algo,
        env=spec.env_id,
        n_timesteps=spec.n_timesteps,
        seed=spec.seed,
        hyperparams=custom,
        conf_file=str(config_path),
        zoo_entry=entry_id,
        device=spec.device,
        verbose=spec.verbose,
        eval_freq=-1,
        vec_env=spec.vec_env,
        benchmark_suite=spec.suite,
    )
    manager = Manager(
        args,
        spec.algo,
        spec.env_id,
        log_folder=str(run_dir / "zoo"),
        n_timesteps=spec.n_timesteps,
        eval_freq=-1,
        n_eval_episodes=spec.n_eval_episodes,
        save_freq=-1,
        hyperparams=custom,
        seed=spec.seed,
        log_interval=-1,
        verbose=spec.verbose,
        vec_env_type=spec.vec_env,
        n_eval_envs=1,
        device=spec.device,
        config=str(config_path),
    )
    # RL-Zoo's layout inside the run folder: Monitor files in monitor/, its config files in zoo/
    manager.save_path = str(run_dir / "monitor")
    manager.params_path = str(run_dir / "zoo")
    return manager


def build_zoo_run(spec: RunSpec, run_dir: Path) -> BuiltRun:
    """
    Build an agent exactly as ``python -m rl_zoo3.train --algo ALGO --env ENV -n N --seed S`` would (TRPOReplay as
    ``train`` builds it), with :func:`find_zoo_entry`'s entry, no evaluation callback and the run folder for its logs.
    """
    if spec.algo == ALGO_NAME:
        from sb3_trpo_replay.zoo import register

        register()
    if spec.env_id.startswith(MINATAR_PREFIX):
        from sb3_trpo_replay.minatar import register_minatar_envs

        register_minatar_envs()
    config_path, entry_id, entry_note, custom = _zoo_entry(spec, run_dir)
    manager = _zoo_manager(spec, run_dir, config_path, entry_id, custom)
    setup = manager.setup_experiment()
    assert setup is not None
    model, saved_hyperparams = setup
    # The evaluation env, built by the same code (wrappers, frozen VecNormalize), seeded apart
    manager.seed = spec.eval_seed
    eval_env = manager.create_envs(1, eval_env=True)
    manager.seed = spec.seed

    def learn(callback: Any) -> None:
        manager.callbacks.append(callback)
        manager.learn(model)

    config = {
        "builder": "rl_zoo3.exp_manager.ExperimentManager",
        "hyperparams_file": spec.hyperparams_file if spec.algo == ALGO_NAME else str(config_path),
        "hyperparams_entry": entry_id,
        "hyperparams_entry_note": entry_note,
        "hyperparams": json_safe(dict(saved_hyperparams)),
        "variant_overrides": json_safe(spec.overrides),
        "algo_kwargs": json_safe(manager._hyperparams),
        "n_envs": int(manager.n_envs),
        "vec_env_class": manager.vec_env_class.__name__,
        "normalize": bool(manager.normalize),
        "normalize_kwargs": json_safe(manager.normalize_kwargs),
        "frame_stack": manager.frame_stack,
        "env_kwargs": json_safe(manager.env_kwargs),
        "eval_env_normalization": "VecNormalize statistics synced from the training env, training=False, norm_reward=False"
        if isinstance(eval_env, VecNormalize)
        else None,
    }
    return BuiltRun(model=model, eval_env=eval_env, learn=learn, config=config, n_envs=int(manager.n_envs))


def merge_monitor_files(monitor_dir: Path, out: Path, env_id: str, n_envs: int) -> Any:
    """
    Merge a run's per-env Monitor files into ``out`` (SB3's Monitor format, in the order the episodes ended, with
    the ``steps`` and ``env`` columns of :func:`sb3_trpo_replay.plotting.monitor_episodes`); return the data frame.
    """
    merged = monitor_episodes(monitor_dir, n_envs)
    with out.open("w") as file:
        file.write("#" + json.dumps({"t_start": merged.attrs["t_start"], "env_id": env_id, "n_envs": n_envs}) + "\n")
        merged.to_csv(file, index=False)
    return merged


def training_return_stats(steps: np.ndarray, returns: np.ndarray, n_timesteps: int) -> dict[str, Any]:
    """The mean training return over the last 100k steps, and "at" each checkpoint (the 50k steps before it)."""
    last = returns[steps > n_timesteps - LAST_STEPS_WINDOW]
    at: dict[str, float | None] = {}
    for checkpoint in CHECKPOINTS:
        window = returns[(steps > checkpoint - CHECKPOINT_WINDOW) & (steps <= checkpoint)]
        at[str(checkpoint)] = float(np.mean(window)) if len(window) and checkpoint <= n_timesteps else None
    return {
        "train_return_last_100k": float(np.mean(last)) if len(last) else None,
        "n_train_episodes_last_100k": len(last),
        "train_return_at": at,
        "n_train_episodes": len(returns),
    }


def eval_return_at(timesteps: list[int], results: list[list[float]], n_timesteps: int) -> dict[str, float | None]:
    """Per checkpoint within the budget, the mean return of the first evaluation at or after it."""
    at: dict[str, float | None] = {}
    for checkpoint in CHECKPOINTS:
        later = (float(np.mean(result)) for step, result in zip(timesteps, results, strict=True) if step >= checkpoint)
        at[str(checkpoint)] = next(later, None) if checkpoint <= n_timesteps else None
    return at


def _rusage() -> tuple[float, float]:
    usage = resource.getrusage(resource.RUSAGE_SELF)
    return usage.ru_utime + usage.ru_stime, usage.ru_maxrss / 1024.0  # Linux: KiB


def _build(spec: RunSpec, run_dir: Path, sweep: dict[str, Any] | None) -> BuiltRun:
    """Seed everything, build the agent inside its (absolute) folder and point SB3's logger at ``progress.csv``."""
    set_random_seed(spec.seed)
    # RL-Zoo looks for ENV/vecnormalize.pkl in the current directory when it creates envs: the fresh run folder
    with contextlib.chdir(run_dir):
        built = build_zoo_run(spec, run_dir)
    # SB3's own logger keys (rollout/*, train/*, time/*) per iteration, as `progress.csv` in the run folder: the
    # diagnostics of a run (KL, std, losses) beside its returns. Only the output changes, not the training.
    built.model.set_logger(configure_logger(str(run_dir), ["csv"]))
    zoo_command = run_dir / "zoo" / "command.txt"
    if zoo_command.is_file() and sweep and sweep.get("command"):
        # RL-Zoo wrote this process's command line (a worker's); record the sweep's instead
        zoo_command.write_text(str(sweep["command"]) + "\n")
    return built


def _train(built: BuiltRun, spec: RunSpec, timers: PhaseTimers) -> tuple[BenchmarkEvalCallback, float]:
    """Train for the budget with the periodic evaluations; return the callback and the time of ``learn()``."""
    callback = BenchmarkEvalCallback(built.eval_env, spec.eval_freq, spec.n_eval_episodes, spec.n_timesteps, timers)
    start = time.perf_counter()
    with instrument(built.model, timers):
        built.learn(callback)
    learn_time = time.perf_counter() - start
    if built.model.num_timesteps < spec.n_timesteps:
        raise RuntimeError(f"training stopped at {built.model.num_timesteps} of {spec.n_timesteps} steps (interrupted?)")
    return callback, learn_time


def _final_evaluation(built: BuiltRun, callback: BenchmarkEvalCallback, n_episodes: int, timers: PhaseTimers) -> Any:
    """The evaluation after training (at the model's final step); the evaluation env is closed after it."""
    start = time.perf_counter()
    callback.num_timesteps = int(built.model.num_timesteps)
    final = callback.evaluate(n_episodes)
    timers.final_eval = time.perf_counter() - start
    built.eval_env.close()
    return final


def _save_model(model: Any, run_dir: Path) -> None:
    """``model.zip``, and ``vecnormalize.pkl`` for an agent trained on a ``VecNormalize`` env."""
    model.save(run_dir / "model.zip")
    vec_normalize = model.get_vec_normalize_env()
    if isinstance(vec_normalize, VecNormalize):
        vec_normalize.save(str(run_dir / "vecnormalize.pkl"))


def _write_evaluations(path: Path, callback: BenchmarkEvalCallback, n_eval: int) -> None:
    """
    ``evaluations.npz``: RL-Zoo's arrays need as many episodes in every row, so the final row holds the first
    ``n_eval`` episodes of the final evaluation; all of them are in ``final_*``.
    """
    np.savez(
        path,
        timesteps=np.asarray(callback.evaluations_timesteps, dtype=np.int64),
        results=np.asarray([row[:n_eval] for row in callback.evaluations_results], dtype=np.float64).reshape(-1, n_eval),
        ep_lengths=np.asarray([row[:n_eval] for row in callback.evaluations_length], dtype=np.int64).reshape(-1, n_eval),
        final_timestep=np.int64(callback.evaluations_timesteps[-1]),
        final_results=np.asarray(callback.evaluations_results[-1], dtype=np.float64),
        final_ep_lengths=np.asarray(callback.evaluations_length[-1], dtype=np.int64),
    )


def _timing(timers: PhaseTimers, setup_time: float, learn_time: float, wall_time: float, cpu_time: float, steps: int) -> Any:
    """The summary's ``timing``: the phases of ``learn()`` without the periodic evaluations."""
    collect = max(timers.collect - timers.periodic_eval, 0.0)
    training_time = max(learn_time - timers.periodic_eval, 1e-12)
    other = max(training_time - collect - timers.train, 0.0)
    times = {"wall": wall_time, "setup": setup_time, "learn": learn_time, "collect": collect, "train": timers.train}
    times.update(other=other, periodic_eval=timers.periodic_eval, final_eval=timers.final_eval)
    return {
        **{f"{phase}_time_s": value for phase, value in times.items()},
        **{f"{phase}_share": times[phase] / training_time for phase in ("collect", "train", "other")},
        "env_steps_per_second": steps / training_time,
        "cpu_time_s": cpu_time,
        "n_collect_calls": timers.n_collect_calls,
        "n_train_calls": timers.n_train_calls,
        "definition": "times of learn() without the periodic evaluations; collect: model.collect_rollouts, "
        "train: model.train, other: the rest of learn() (logging, setup); env_steps_per_second: "
        "num_timesteps / (learn time - evaluation time)",
    }


def _run_config(spec: RunSpec, built: BuiltRun) -> dict[str, Any]:
    """The summary's ``config``: the run's settings and the builder's exact configuration."""
    evaluation = {key: getattr(spec, key) for key in ("eval_freq", "n_eval_episodes", "n_final_eval_episodes")}
    return {
        **_spec_items(spec, "algo", "variant", "env_id", "seed", "eval_seed", "n_timesteps", "device"),
        "evaluation": {**evaluation, "deterministic": True, "eval_seed": spec.eval_seed},
        **built.config,
    }


def _spec_items(spec: RunSpec, *names: str) -> dict[str, Any]:
    return {name: getattr(spec, name) for name in names}


def execute_run(spec: RunSpec, run_dir: str | os.PathLike[str], sweep: dict[str, Any] | None = None) -> dict[str, Any]:
    """
    Train and evaluate one run in ``run_dir`` (created; should be empty) and write its files, ``summary.json`` (which
    records ``sweep``, facts about the sweep) last, atomically; return the summary. Exceptions propagate.
    """
    run_dir = Path(run_dir).resolve()  # builders work inside run_dir: relative paths would nest
    run_dir.mkdir(parents=True, exist_ok=True)
    if spec.n_final_eval_episodes < spec.n_eval_episodes:
        raise ValueError("n_final_eval_episodes must be at least n_eval_episodes")
    started_at = time.time()
    wall_start = time.perf_counter()
    cpu_start, _ = _rusage()

    built = _build(spec, run_dir, sweep)
    setup_time = time.perf_counter() - wall_start
    timers = PhaseTimers()
    callback, learn_time = _train(built, spec, timers)
    num_timesteps = int(built.model.num_timesteps)
    final_returns, final_lengths = _final_evaluation(built, callback, spec.n_final_eval_episodes, timers)
    if spec.save_model:
        _save_model(built.model, run_dir)
    _write_evaluations(run_dir / EVALUATIONS_FILE, callback, spec.n_eval_episodes)
    steps, returns = by_step(merge_monitor_files(run_dir / "monitor", run_dir / MONITOR_FILE, spec.env_id, built.n_envs))
    cpu_end, peak_memory_mb = _rusage()

    summary: dict[str, Any] = {
        "schema_version": 1,
        "status": "done",
        **_spec_items(spec, "run_id", "suite", "label", "algo", "variant", "env_id", "seed", "eval_seed", "n_timesteps"),
        "num_timesteps": num_timesteps,
        "final_eval": {
            "mean": float(np.mean(final_returns)),
            "std": float(np.std(final_returns)),
            "n_episodes": len(final_returns),
            "timesteps": num_timesteps,
            "returns": final_returns,
            "lengths": final_lengths,
        },
        "eval_return_at": eval_return_at(callback.evaluations_timesteps, callback.evaluations_results, spec.n_timesteps),
        "n_evaluations": len(callback.evaluations_timesteps),
        **training_return_stats(steps, returns, num_timesteps),
        "timing": _timing(
            timers, setup_time, learn_time, time.perf_counter() - wall_start, cpu_end - cpu_start, num_timesteps
        ),
        "peak_memory_mb": peak_memory_mb,
        "peak_memory_source": "resource.getrusage(RUSAGE_SELF).ru_maxrss of the process that ran the training",
        "torch_threads": th.get_num_threads(),
        "versions": collect_versions(),
        "host": host_info(),
        "sweep": json_safe(sweep or {}),
        "config": _run_config(spec, built),
        "spec": spec.to_dict(),
        "fingerprint": spec.fingerprint(),
        "started_at": started_at,
        "finished_at": time.time(),
    }
    summary = json_safe(summary)
    write_json_atomic(run_dir / SUMMARY_FILE, summary)
    return summary


def write_failure(spec: RunSpec, run_dir: str | os.PathLike[str], error: str, trace: str | None) -> dict[str, Any]:
    """Record a crashed run in ``FAILED.json`` (the sweep reports it; the next sweep reruns it)."""
    run_dir = Path(run_dir)
    run_dir.mkdir(parents=True, exist_ok=True)
    record = {
        "status": "failed",
        "run_id": spec.run_id,
        "error": error,
        "traceback": trace,
        "log": LOG_FILE if (run_dir / LOG_FILE).is_file() else None,
        "host": host_info(),
        "finished_at": time.time(),
        "spec": spec.to_dict(),
    }
    write_json_atomic(run_dir / FAILED_FILE, record)
    return record


@contextlib.contextmanager
def redirect_output(path: Path, file_descriptors: bool) -> Iterator[None]:
    """Send stdout and stderr to ``path``, and file descriptors 1 and 2 too with ``file_descriptors`` (own process)."""
    with path.open("a", buffering=1) as log:
        if file_descriptors:
            sys.stdout.flush()
            sys.stderr.flush()
            os.dup2(log.fileno(), 1)
            os.dup2(log.fileno(), 2)
        with contextlib.redirect_stdout(log), contextlib.redirect_stderr(log):
            yield


def run_and_record(
    spec: RunSpec, run_dir: str | os.PathLike[str], sweep: dict[str, Any] | None = None, file_descriptors: bool = False
) -> bool:
    """:func:`execute_run` with the output in ``log.txt`` and any exception in ``FAILED.json``; whether it finished."""
    run_dir = Path(run_dir).resolve()
    run_dir.mkdir(parents=True, exist_ok=True)
    try:
        with redirect_output(run_dir / LOG_FILE, file_descriptors):
            execute_run(spec, run_dir, sweep)
        return True
    except BaseException as e:  # KeyboardInterrupt too: the run is not done
        write_failure(spec, run_dir, f"{type(e).__name__}: {e}", traceback.format_exc())
        if isinstance(e, KeyboardInterrupt):
            raise
        return False


def child_main(spec_data: dict[str, Any], run_dir: str, sweep: dict[str, Any]) -> None:
    """The entry point of a run's own process (local backend): one torch thread, exit status 1 when it failed."""
    th.set_num_threads(1)
    ok = run_and_record(RunSpec.from_dict(spec_data), run_dir, sweep, file_descriptors=True)
    sys.exit(0 if ok else 1)
