"""Tests of the RL-Zoo integration: registration, hyperparameter file, ``zoo`` command line, Optuna tuning."""

from __future__ import annotations

import argparse
import inspect
import subprocess
import sys
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import pytest
import yaml

pytest.importorskip("rl_zoo3")
optuna = pytest.importorskip("optuna")

from conftest import HYPERPARAMS_FILE, MINATAR_ENVS, MUJOCO_ENVS, REPO_ROOT, subprocess_env  # noqa: E402
from rl_zoo3 import hyperparams_opt, utils  # noqa: E402
from rl_zoo3.exp_manager import ExperimentManager  # noqa: E402
from torch import nn  # noqa: E402

from sb3_trpo_replay import PAPER_KWARGS as PAPER  # noqa: E402
from sb3_trpo_replay import TRPOReplay  # noqa: E402
from sb3_trpo_replay.cli.main import main  # noqa: E402
from sb3_trpo_replay.cli.zoo import (  # noqa: E402
    TRAIN_DEFAULTS,
    default_storage,
    default_study_name,
    train_argv,
    zoo_argv,
)
from sb3_trpo_replay.zoo import (  # noqa: E402
    ALGO_NAME,
    TrainingDivergedError,
    ZooTRPOReplay,
    convert_trpo_replay_params,
    is_registered,
    register,
    sample_trpo_replay_params,
)

BOX2D_ENVS = ["LunarLander-v3", "LunarLanderContinuous-v3"]
#: TRPOReplay's numeric hyper-parameters (the paper's, except the corrections' n_vf_updates)
NUMERIC_KWARGS = (
    "learning_rate",
    "n_steps",
    "replay_segments",
    "gamma",
    "gae_lambda",
    "vf_learning_rate",
    "n_vf_updates",
    "vf_batch_size",
    "n_policy_updates",
    "kl_radius",
    "barrier_coef",
)
#: The zoo's own algorithms, as rl_zoo3 2.9 registers them
ZOO_ALGOS = ("a2c", "ddpg", "dqn", "ppo", "sac", "td3", "ars", "crossq", "qrdqn", "tqc", "trpo", "ppo_lstm")


def _run_cli(args: list[str], cwd: Path) -> subprocess.CompletedProcess[str]:
    """
    Run ``python -m sb3_trpo_replay ARGS`` as a new user would.

    :param args: the command line after the module name
    :param cwd: working directory
    :return: the finished process (checked for success)
    """
    result = subprocess.run(
        [sys.executable, "-m", "sb3_trpo_replay", *args],
        capture_output=True,
        text=True,
        timeout=300,
        cwd=cwd,
        env=subprocess_env(),
    )
    assert result.returncode == 0, f"{args}\nstdout:\n{result.stdout[-4000:]}\nstderr:\n{result.stderr[-4000:]}"
    return result


def _load_zoo_yaml(path: Path) -> Any:
    """
    :param path: a ``config.yml`` / ``args.yml`` written by the zoo (``yaml.dump`` of an ``OrderedDict``)
    :return: its content, as the zoo's ``enjoy`` reads it
    """
    with path.open() as file:
        return dict(yaml.load(file, Loader=yaml.UnsafeLoader))


# ------------------------------------------------------------------------------------------------
# Registration
# ------------------------------------------------------------------------------------------------


def test_register_adds_trpo_replay_and_keeps_the_zoo_algorithms() -> None:
    from sb3_contrib import TRPO
    from stable_baselines3 import PPO, SAC

    register()
    register()  # idempotent
    assert is_registered()
    assert utils.ALGOS[ALGO_NAME] is ZooTRPOReplay
    assert issubclass(ZooTRPOReplay, TRPOReplay)
    assert hyperparams_opt.HYPERPARAMS_SAMPLER[ALGO_NAME] is sample_trpo_replay_params
    assert hyperparams_opt.HYPERPARAMS_CONVERTER[ALGO_NAME] is convert_trpo_replay_params
    # The zoo's own algorithms are untouched, and the modules that imported the registries see the same dicts
    assert set(ZOO_ALGOS) <= set(utils.ALGOS)
    assert utils.ALGOS["ppo"] is PPO and utils.ALGOS["sac"] is SAC and utils.ALGOS["trpo"] is TRPO
    assert hyperparams_opt.HYPERPARAMS_SAMPLER["ppo"] is hyperparams_opt.sample_ppo_params
    assert hyperparams_opt.HYPERPARAMS_CONVERTER["trpo"] is hyperparams_opt.convert_onpolicy_params
    import rl_zoo3
    from rl_zoo3 import exp_manager

    assert rl_zoo3.ALGOS is utils.ALGOS
    assert exp_manager.ALGOS is utils.ALGOS
    assert exp_manager.HYPERPARAMS_SAMPLER is hyperparams_opt.HYPERPARAMS_SAMPLER


def test_zoo_still_trains_its_own_algorithms(tmp_path: Path) -> None:
    # Through this package's `zoo` command, PPO uses the zoo's own hyperparams/ppo.yml (no trpo_replay default)
    log_folder = tmp_path / "logs"
    argv = ["zoo", "train", "--algo", "ppo", "--env", "CartPole-v1", "-n", "256", "--eval-freq", "-1", "--seed", "0"]
    argv += ["-params", "n_steps:128", "n_epochs:1", "-f", str(log_folder), "--num-threads", "1"]
    status = main(argv)
    assert status == 0
    run_dir = log_folder / "ppo" / "CartPole-v1_1"
    assert (run_dir / "CartPole-v1.zip").is_file()
    saved_args = _load_zoo_yaml(run_dir / "CartPole-v1" / "args.yml")
    assert saved_args["algo"] == "ppo"
    assert saved_args["conf_file"] is None
    assert not (log_folder / ALGO_NAME).exists()


# ------------------------------------------------------------------------------------------------
# The hyperparameter file, read by the zoo
# ------------------------------------------------------------------------------------------------


def test_hyperparams_file_covers_the_tasks() -> None:
    with HYPERPARAMS_FILE.open() as file:
        entries = yaml.safe_load(file)
    assert set(entries) == {*MUJOCO_ENVS, "Pendulum-v1", "CartPole-v1", *BOX2D_ENVS, *MINATAR_ENVS}
    defaults = inspect.signature(TRPOReplay.__init__).parameters
    for env_id in MUJOCO_ENVS:
        entry = entries[env_id]
        assert entry["n_timesteps"] == 1_000_000, env_id
        assert entry["policy"] == "MlpPolicy", env_id
        # One set of hyper-parameters for every task: the constructor's defaults
        assert entry == entries["Ant-v5"], env_id
        for key in NUMERIC_KWARGS:
            assert entry[key] == defaults[key].default, (env_id, key)
    assert entries["Pendulum-v1"]["n_timesteps"] == 100_000
    assert entries["CartPole-v1"]["n_timesteps"] == 100_000
    assert entries["CartPole-v1"]["n_steps"] == 500


@pytest.mark.parametrize("env_id", sorted(yaml.safe_load(HYPERPARAMS_FILE.read_text())))
def test_hyperparams_entry_loads_with_the_zoo(env_id: str, tmp_path: Path) -> None:
    if env_id in MINATAR_ENVS:
        pytest.importorskip("minatar")
    # The zoo's own reader and preprocessing, as `rl_zoo3 train --conf-file hyperparams/trpo_replay.yml` runs them
    register()  # (registers the MinAtar tasks too)
    # The task exists in Gymnasium's registry
    assert env_id in gym.envs.registry, env_id
    gym.spec(env_id)
    manager = ExperimentManager(
        argparse.Namespace(), ALGO_NAME, env_id, str(tmp_path / "logs"), config=str(HYPERPARAMS_FILE), verbose=0
    )
    hyperparams, saved = manager.read_hyperparameters()
    assert "normalize" not in saved  # observations are normalised inside the policy
    kwargs, env_wrapper, callbacks, vec_env_wrapper = manager._preprocess_hyperparams(hyperparams)
    assert manager.normalize is False
    assert vec_env_wrapper is None and callbacks == []
    assert manager.n_timesteps > 0
    policy_kwargs = kwargs["policy_kwargs"]
    if env_id in MINATAR_ENVS:
        from sb3_trpo_replay.minatar import MinAtarCNN, MinAtarImage

        assert isinstance(env_wrapper(gym.make(env_id)), MinAtarImage)  # the zoo's function applying the list
        assert policy_kwargs == {"features_extractor_class": MinAtarCNN}
        assert kwargs["n_steps"] * manager.n_envs == 1000  # the paper's segment
    else:
        assert env_wrapper is None
        assert policy_kwargs["net_arch"] == {"pi": [64, 64], "vf": [64, 64]}
        assert policy_kwargs["activation_fn"] is nn.Tanh
        assert policy_kwargs["normalize_observations"] is True
    parameters = set(inspect.signature(TRPOReplay.__init__).parameters)
    assert set(kwargs) <= parameters, sorted(set(kwargs) - parameters)

    if env_id in BOX2D_ENVS:
        pytest.importorskip("Box2D")
    # The model builds on the task, as the zoo builds it
    env = gym.make(env_id) if env_wrapper is None else env_wrapper(gym.make(env_id))
    try:
        model = ZooTRPOReplay(env=env, device="cpu", seed=0, **kwargs)
        assert model.n_steps == kwargs["n_steps"]
        assert model.lr_schedule(1.0) == pytest.approx(1e-2)
    finally:
        env.close()


# ------------------------------------------------------------------------------------------------
# Options handed to the zoo
# ------------------------------------------------------------------------------------------------


def test_zoo_argv_defaults(tmp_path: Path) -> None:
    conf = str(REPO_ROOT / "hyperparams" / "trpo_replay.yml")
    assert zoo_argv("train", ["--env", "Hopper-v5"]) == ["--conf-file", conf, "--algo", ALGO_NAME, "--env", "Hopper-v5"]
    # Options given win: --algo and --conf-file are not overridden, other algorithms get no trpo_replay default
    assert zoo_argv("train", ["--algo", "ppo"]) == ["--algo", ALGO_NAME, "--algo", "ppo"]
    assert zoo_argv("train", ["-conf", "my.yml"]) == ["--algo", ALGO_NAME, "-conf", "my.yml"]
    assert zoo_argv("train", ["--conf-file=my.yml"]) == ["--algo", ALGO_NAME, "--conf-file=my.yml"]
    # -optimize: SQLite storage under the log folder and a study per task, unless given
    argv = zoo_argv("train", ["--env", "Hopper-v5", "-optimize", "-f", str(tmp_path)])
    storage = default_storage(tmp_path)
    assert storage == f"sqlite:///{tmp_path.resolve()}/trpo_replay/optuna.db"
    assert argv[:6] == ["--conf-file", conf, "--storage", storage, "--study-name", "trpo_replay-Hopper-v5"]
    argv = zoo_argv("train", ["-optimize", "--storage", "postgresql://db/x", "--study-name", "s"])
    assert "sqlite" not in " ".join(argv) and argv.count("--study-name") == 1
    assert "--storage" in zoo_argv("train", ["--trial-id", "3"])
    assert default_study_name("ALE/Pong-v5") == "trpo_replay-ALE-Pong-v5"
    # Help goes to the zoo unchanged (but for the algorithm)
    assert zoo_argv("train", ["--help"]) == ["--algo", ALGO_NAME, "--help"]
    # Other scripts: the algorithm only
    assert zoo_argv("enjoy", ["--env", "Hopper-v5"]) == ["--algo", ALGO_NAME, "--env", "Hopper-v5"]
    assert zoo_argv("all_plots", ["-e", "Hopper-v5"]) == ["--algos", ALGO_NAME, "-e", "Hopper-v5"]
    assert zoo_argv("plot_from_file", ["-i", "x.pkl"]) == ["-i", "x.pkl"]


def test_train_argv_is_zoo_train_with_the_project_defaults() -> None:
    assert train_argv(["--env", "Hopper-v5"]) == [*TRAIN_DEFAULTS, "-P", "--env", "Hopper-v5"]
    assert train_argv(["--no-progress-bar", "--seed", "3"]) == [*TRAIN_DEFAULTS, "--seed", "3"]
    assert TRAIN_DEFAULTS == ("--algo", ALGO_NAME, "--seed", "0", "--device", "cpu")


def test_zoo_usage(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["zoo", "--help"]) == 0
    out = capsys.readouterr().out
    for script in ("train", "enjoy", "record_video", "plot_train", "all_plots"):
        assert script in out
    assert main(["zoo"]) == 2
    assert main(["zoo", "no_such_script"]) == 2
    assert "unknown zoo script" in capsys.readouterr().err
    # The zoo's own help, with trpo_replay among its algorithms
    assert main(["zoo", "train", "--help"]) == 0
    out = capsys.readouterr().out
    assert "--eval-freq" in out and "trpo_replay" in out


def test_zoo_train_reports_a_missing_entry(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    status = main(["zoo", "train", "--env", "MountainCar-v0", "-f", str(tmp_path / "logs")])
    assert status == 2
    err = capsys.readouterr().err
    assert "no hyperparameters for environment 'MountainCar-v0'" in err and "Known environment ids" in err
    assert not (tmp_path / "logs").exists()


# ------------------------------------------------------------------------------------------------
# The registered class
# ------------------------------------------------------------------------------------------------


def test_load_with_the_zoo_custom_objects(tmp_path: Path) -> None:
    model = TRPOReplay("MlpPolicy", "CartPole-v1", n_steps=32, learning_rate=3e-3, n_vf_updates=1, seed=0)
    path = tmp_path / "model.zip"
    model.save(path)
    # What rl_zoo3's enjoy and record_video pass to every load (a zero K-FAC step, which K-FAC refuses)
    # (SB3's docs give the same for loading with another Python version: TRPOReplay.load takes it too)
    custom_objects = {"learning_rate": 0.0, "lr_schedule": lambda _: 0.0, "clip_range": lambda _: 0.0}
    obs = np.zeros((1, 4), dtype=np.float32)
    for cls in (ZooTRPOReplay, TRPOReplay):
        loaded = cls.load(path, custom_objects=custom_objects, device="cpu", seed=0)
        assert loaded.learning_rate == pytest.approx(3e-3) and loaded.clip_range_schedule(0.5) == pytest.approx(0.2)
        expected = model.predict(obs, deterministic=True)[0]
        np.testing.assert_array_equal(loaded.predict(obs, deterministic=True)[0], expected)
        # Other custom objects still apply, and a rate that is not a placeholder is checked
        assert cls.load(path, custom_objects={"learning_rate": 5e-3}).learning_rate == pytest.approx(5e-3)
        with pytest.raises(ValueError, match="learning_rate must be > 0"):
            cls.load(path, custom_objects={"learning_rate": -1.0})


def test_vf_learning_rate_and_kl_radius_take_the_zoo_schedule_strings() -> None:
    model = ZooTRPOReplay("MlpPolicy", "CartPole-v1", n_steps=32, vf_learning_rate="lin_2e-3", n_vf_updates=1)
    assert model.vf_lr_schedule(1.0) == pytest.approx(2e-3) and model.vf_lr_schedule(0.25) == pytest.approx(5e-4)
    radius = ZooTRPOReplay("MlpPolicy", "CartPole-v1", kl_radius="lin_0.2").kl_radius_schedule
    assert radius(1.0) == pytest.approx(0.2) and radius(0.5) == pytest.approx(0.1)
    # YAML reads 1e-3 (no dot) as a string
    assert ZooTRPOReplay("MlpPolicy", "CartPole-v1", vf_learning_rate="1e-3").vf_lr_schedule(0.5) == pytest.approx(1e-3)
    for bad in ("exp_1e-3", "lin_fast", "fast"):
        with pytest.raises(ValueError, match=r"vf_learning_rate: .* 'lin_<initial value>'"):
            ZooTRPOReplay("MlpPolicy", "CartPole-v1", vf_learning_rate=bad)


def test_replay_buffer_loads_with_the_zoo_arguments(tmp_path: Path) -> None:
    # `zoo train -i AGENT.zip` calls load_replay_buffer(path, truncate_last_traj=...) when replay_buffer.pkl exists
    model = ZooTRPOReplay("MlpPolicy", "CartPole-v1", n_steps=16, n_vf_updates=1, seed=0).learn(32)
    model.save_replay_buffer(tmp_path / "replay_buffer.pkl")
    other = ZooTRPOReplay("MlpPolicy", "CartPole-v1", n_steps=16, n_vf_updates=1, seed=1)
    other.load_replay_buffer(tmp_path / "replay_buffer.pkl", truncate_last_traj=True)
    np.testing.assert_array_equal(other.rollout_buffer.rewards, model.rollout_buffer.rewards)


def test_non_finite_loss_is_pruned_by_the_zoo(monkeypatch: pytest.MonkeyPatch) -> None:
    def train(self: TRPOReplay) -> None:
        raise RuntimeError("Non-finite critic loss (nan): ...")

    model = ZooTRPOReplay("MlpPolicy", "CartPole-v1", n_steps=16, n_vf_updates=1, seed=0)
    monkeypatch.setattr(TRPOReplay, "train", train)
    with pytest.raises(TrainingDivergedError) as excinfo:
        model.learn(16)
    # The zoo's objective prunes ValueError; callers catching TRPOReplay's RuntimeError still do
    assert isinstance(excinfo.value, ValueError) and isinstance(excinfo.value, RuntimeError)


# ------------------------------------------------------------------------------------------------
# Search space
# ------------------------------------------------------------------------------------------------


def test_search_space_contains_the_paper_values() -> None:
    paper = {
        "n_steps": 1000,
        "replay_segments": 3,
        "learning_rate": 1e-2,
        "kl_radius": 0.1,
        "barrier_coef": 100.0,
        "one_minus_gamma": 0.01,
        "one_minus_gae_lambda": 0.03,
        "n_vf_updates": 100,
        "vf_learning_rate": 1e-3,
        "n_policy_updates": 10,
        "net_arch": "small",
        "activation_fn": "tanh",
    }
    hyperparams = sample_trpo_replay_params(optuna.trial.FixedTrial(paper), 1, 1, {})
    defaults = inspect.signature(TRPOReplay.__init__).parameters
    sampled = set(hyperparams) - {"policy_kwargs"}
    assert sampled <= set(PAPER) and sampled <= set(defaults)
    for key in sampled:
        assert hyperparams[key] == pytest.approx(PAPER[key]), key
    assert hyperparams["policy_kwargs"] == {"net_arch": {"pi": [64, 64], "vf": [64, 64]}, "activation_fn": nn.Tanh}
    # The converter turns stored parameters back into the same hyperparameters (`--trial-id`)
    assert convert_trpo_replay_params(paper) == hyperparams
    assert convert_trpo_replay_params({"kl_radius": 0.2}) == {"kl_radius": 0.2}


def test_sampled_hyperparameters_build_a_model() -> None:
    study = optuna.create_study(sampler=optuna.samplers.RandomSampler(seed=0))
    required = {"n_steps", "replay_segments", "learning_rate", "kl_radius", "barrier_coef", "gamma", "gae_lambda"}
    required |= {"n_vf_updates", "vf_learning_rate", "policy_kwargs"}
    for _ in range(3):
        trial = study.ask()
        hyperparams = sample_trpo_replay_params(trial, 1, 1, {})
        assert required <= set(hyperparams)
        assert 0.95 <= hyperparams["gamma"] < 1 and 0.8 <= hyperparams["gae_lambda"] < 1
        assert trial.user_attrs["gamma"] == hyperparams["gamma"]
        model = ZooTRPOReplay("MlpPolicy", "Pendulum-v1", device="cpu", **hyperparams)
        assert model.replay_segments == hyperparams["replay_segments"]
        study.tell(trial, 0.0)


# ------------------------------------------------------------------------------------------------
# End to end
# ------------------------------------------------------------------------------------------------


def test_zoo_train_enjoy_and_plot(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    logs = tmp_path / "logs"
    # As a new user would (the Done-when commands, on a small budget)
    train = ["zoo", "train", "--algo", "trpo_replay", "--env", "Hopper-v5", "-n", "2000", "--eval-freq", "1000"]
    train += ["--eval-episodes", "2", "--save-freq", "1000", "--seed", "0", "-f", str(logs), "--num-threads", "1"]
    train += ["-params", "n_steps:500", "n_vf_updates:5"]
    _run_cli(train, cwd=tmp_path)

    run_dir = logs / ALGO_NAME / "Hopper-v5_1"
    for name in ("Hopper-v5.zip", "best_model.zip", "evaluations.npz", "rl_model_1000_steps.zip", "0.monitor.csv"):
        assert (run_dir / name).is_file(), name
    for name in ("config.yml", "args.yml", "command.txt"):
        assert (run_dir / "Hopper-v5" / name).is_file(), name
    assert not (run_dir / "Hopper-v5" / "vecnormalize.pkl").exists()  # normalisation lives in the policy
    evaluations = np.load(run_dir / "evaluations.npz")
    assert list(evaluations["timesteps"]) == [1000, 2000]
    config = _load_zoo_yaml(run_dir / "Hopper-v5" / "config.yml")
    assert config["n_steps"] == 500 and config["n_vf_updates"] == 5 and config["kl_radius"] == 0.1
    saved_args = _load_zoo_yaml(run_dir / "Hopper-v5" / "args.yml")
    assert saved_args["algo"] == ALGO_NAME
    assert Path(saved_args["conf_file"]) == HYPERPARAMS_FILE

    # The zoo's enjoy loads the agent (final, then best)
    enjoy = ["zoo", "enjoy", "--algo", "trpo_replay", "--env", "Hopper-v5", "-f", str(logs), "--no-render", "-n", "300"]
    assert main(enjoy) == 0
    out = capsys.readouterr().out
    assert f"Loading {run_dir / 'Hopper-v5.zip'}" in out
    assert "Mean reward" in out
    assert main(["zoo", "enjoy", "--env", "Hopper-v5", "-f", str(logs), "--no-render", "-n", "50", "--load-best"]) == 0
    assert f"Loading {run_dir / 'best_model.zip'}" in capsys.readouterr().out
    # The zoo's assertion on its options, as a one-line error: a folder without runs of the algorithm
    assert main(["zoo", "enjoy", "--env", "Hopper-v5", "-f", str(tmp_path / "none"), "--no-render", "-n", "50"]) == 2
    assert "folder was not found (rl_zoo3 enjoy)" in capsys.readouterr().err
    # ... and the ValueError its script raises for a missing checkpoint (a traceback before)
    assert main(["zoo", "enjoy", "--env", "Hopper-v5", "-f", str(logs), "--no-render", "--load-checkpoint", "7"]) == 2
    assert "No model found for trpo_replay on Hopper-v5" in capsys.readouterr().err

    # The zoo's plots read the run
    figures = tmp_path / "figures"
    assert main(["zoo", "plot_train", "-e", "Hopper-v5", "-f", str(logs), "-w", "1", "--save-figures", str(figures)]) == 0
    assert (figures / "Training_Episodic_Reward.png").read_bytes().startswith(b"\x89PNG")
    status = main(["zoo", "all_plots", "-e", "Hopper-v5", "-f", str(logs), "--no-display", "--save-figures", str(figures)])
    assert status == 0
    assert (figures / "Results_Hopper-v5.png").is_file()


def test_optimize_two_trials_in_sqlite(tmp_path: Path) -> None:
    storage = f"sqlite:///{tmp_path / 'study.db'}"
    argv = ["zoo", "train", "--algo", "trpo_replay", "--env", "CartPole-v1", "-n", "500", "-optimize"]
    argv += ["--n-trials", "2", "--n-jobs", "1", "--sampler", "random", "--pruner", "none", "--n-evaluations", "1"]
    argv += ["--eval-episodes", "1", "--storage", storage, "--study-name", "test-study", "--no-optim-plots"]
    argv += ["--seed", "0", "-f", str(tmp_path / "logs"), "--num-threads", "1"]
    assert main(argv) == 0

    study = optuna.load_study(study_name="test-study", storage=storage)
    trials = study.get_trials(deepcopy=False)
    assert len(trials) == 2
    assert all(trial.state == optuna.trial.TrialState.COMPLETE for trial in trials)
    assert {"n_steps", "replay_segments", "learning_rate", "kl_radius", "barrier_coef", "net_arch"} <= set(trials[0].params)
    assert study.user_attrs["policy"] == "MlpPolicy"  # the zoo keeps the file's hyperparameters in the study
    assert list((tmp_path / "logs" / ALGO_NAME).glob("report_CartPole-v1_2-trials-500-random-none_*.csv"))

    # A trial's hyperparameters train an agent (`--trial-id`, the zoo's converter)
    argv = ["zoo", "train", "--env", "CartPole-v1", "-n", "64", "--eval-freq", "-1", "--storage", storage]
    argv += ["--study-name", "test-study", "--trial-id", "1", "-f", str(tmp_path / "logs"), "-params", "n_steps:64"]
    status = main(argv)
    assert status == 0
    config = _load_zoo_yaml(tmp_path / "logs" / ALGO_NAME / "CartPole-v1_2" / "CartPole-v1" / "config.yml")
    assert config["kl_radius"] == pytest.approx(trials[1].params["kl_radius"])
