"""
``python -m sb3_trpo_replay resume RUN_DIR``: continue a ``train --save-freq N`` run from its newest complete
checkpoint (``RUN_DIR/rl_model_{steps}_steps/``) to the run's budget, then save ``RUN_DIR/{ENV}.zip`` and redraw
``learning_curve.png``, as ``train`` does.
"""

import argparse
import pathlib
import pickle
from typing import Any

import yaml

from sb3_trpo_replay.cli.base import Subcommand
from sb3_trpo_replay.hyperparams import ALGO_NAME, ConfigError, as_int

#: Prefix of the checkpoint folders the zoo's ``--save-freq`` creates
CHECKPOINT_PREFIX = "rl_model"


def add_resume_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("run_dir", type=pathlib.Path, help="a run folder of `train`, e.g. logs/trpo_replay/Hopper-v5_1")
    parser.add_argument(
        "-n",
        "--n-timesteps",
        type=int,
        help="total budget of the run (default: the run's own, from its args.yml / config.yml)",
    )
    parser.add_argument("--save-freq", type=int, help="checkpoint every N steps (default: the run's own --save-freq)")
    parser.add_argument("--no-progress-bar", action="store_true", help="no progress bar")


def _run_settings(run_dir: pathlib.Path) -> tuple[str, dict[str, Any], dict[str, Any]]:
    """The env id, the zoo's args.yml and the hyperparameters (config.yml) of a run folder."""
    for params_dir in sorted(p for p in run_dir.iterdir() if p.is_dir() and (p / "args.yml").is_file()):
        try:
            with open(params_dir / "args.yml") as args_file, open(params_dir / "config.yml") as config_file:
                # the zoo writes OrderedDicts
                args, config = (dict(yaml.load(file, Loader=yaml.UnsafeLoader)) for file in (args_file, config_file))
            return str(args["env"]), args, config
        except (OSError, yaml.YAMLError, KeyError, TypeError, ValueError) as error:
            raise ConfigError(f"cannot read the run's settings in {params_dir}: {error}") from None
    raise ConfigError(f"{run_dir} is not a run folder of `train` (no */args.yml in it)")


def run_resume(args: argparse.Namespace) -> int:
    import torch as th
    from stable_baselines3.common.callbacks import BaseCallback

    from sb3_trpo_replay.checkpoint import ENV_FILE, CheckpointCallback, latest_checkpoint, load_checkpoint
    from sb3_trpo_replay.plotting import plot_learning_curve

    run_dir: pathlib.Path = args.run_dir
    if not run_dir.is_dir():
        raise ConfigError(f"no run folder {run_dir}")
    env_id, zoo_args, config = _run_settings(run_dir)
    checkpoint = latest_checkpoint(run_dir, CHECKPOINT_PREFIX)
    if checkpoint is None:
        raise ConfigError(f"no complete checkpoint in {run_dir} (train with --save-freq N to write them)")
    for option, value in (("-n/--n-timesteps", args.n_timesteps), ("--save-freq", args.save_freq)):
        if value is not None and value < 1:
            raise ConfigError(f"{option} must be at least 1, got {value}")
    total = args.n_timesteps
    if total is None:
        total = int(zoo_args.get("n_timesteps", -1))
        if total <= 0:
            total = as_int("n_timesteps", config["n_timesteps"])
    save_freq = args.save_freq if args.save_freq is not None else int(zoo_args.get("save_freq", -1))

    if int(zoo_args.get("num_threads", -1)) > 0:
        th.set_num_threads(int(zoo_args["num_threads"]))
    if not (checkpoint / ENV_FILE).is_file():
        raise ConfigError(
            f"{checkpoint} holds no pickled env (the run's VecEnv did not pickle, as with --vec-env subproc), so resume "
            "cannot continue its episodes; in Python, load_checkpoint(path, env=...) continues it on new ones"
        )
    try:
        model = load_checkpoint(checkpoint, device=str(zoo_args.get("device", "auto")))
    except (OSError, ValueError, TypeError, EOFError, pickle.UnpicklingError) as error:
        raise ConfigError(f"cannot resume from {checkpoint}: {error}") from None
    if model.num_timesteps >= total:  # (the run's final model stays as it is)
        print(f"Nothing to train: {checkpoint.name} has {model.num_timesteps} steps, the budget is {total}")
        return 0
    print(f"Resuming {run_dir} from {checkpoint.name} ({model.num_timesteps} of {total} steps)")
    every = max(save_freq // model.n_envs, 1)
    # (as `train` writes them: every checkpoint kept, each with the model alone beside it for `enjoy --load-checkpoint`)
    checkpoints = CheckpointCallback(every, run_dir, CHECKPOINT_PREFIX, keep_last=None, save_model_zip=True, verbose=1)
    callbacks: list[BaseCallback] = [checkpoints] if save_freq > 0 else []
    remaining = total - model.num_timesteps
    model.learn(remaining, callback=callbacks, reset_num_timesteps=False, progress_bar=not args.no_progress_bar)
    try:  # the zoo's name of the task (`MinAtar/Breakout-v1` -> `MinAtar-Breakout-v1`)
        from huggingface_sb3 import EnvironmentName

        env_name = str(EnvironmentName(env_id))
    except ImportError:  # (the zoo extra brings it)
        env_name = env_id.replace("/", "-")
    final = run_dir / f"{env_name}.zip"
    model.save(final)
    if (vec_normalize := model.get_vec_normalize_env()) is not None:  # (where the zoo's enjoy reads its statistics)
        vec_normalize.save(str(run_dir / env_name / "vecnormalize.pkl"))
    if (env := model.get_env()) is not None:
        env.close()  # flushes the Monitor files
    print(f"Saved agent to {final}")
    if any(run_dir.glob("*monitor.csv")):
        curve = plot_learning_curve(run_dir, run_dir / "learning_curve.png", title=f"{ALGO_NAME} on {env_id}")
        print(f"Learning curve: {curve}")
    return 0


RESUME = Subcommand(
    name="resume",
    help="continue a `train --save-freq N` run from its newest checkpoint, exactly",
    add_arguments=add_resume_arguments,
    run=run_resume,
)
