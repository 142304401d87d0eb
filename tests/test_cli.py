"""Tests of the command line (``train``, subcommand parsing), the hyperparameter file helpers and the learning-curve plot.

The ``zoo`` subcommand and the RL-Zoo's reading of the hyperparameter file are tested in ``test_zoo.py``.
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import pytest
import yaml
from conftest import (
    DOCUMENTED_KWARGS,
    HYPERPARAMS_FILE,
    MINATAR_ENVS,
    MUJOCO_ENVS,
    PNG_SIGNATURE,
    subprocess_env,
    trpo_replay_kwargs,
    write_monitor_csv,
)

import sb3_trpo_replay.cli.main as cli_main
from sb3_trpo_replay import TRPOReplay
from sb3_trpo_replay.cli.base import Subcommand
from sb3_trpo_replay.cli.main import build_parser, main
from sb3_trpo_replay.hyperparams import (
    ConfigError,
    as_int,
    default_hyperparams_file,
    eval_expression,
    load_hyperparams_file,
)
from sb3_trpo_replay.plotting import monitor_episodes, plot_learning_curve, rolling_mean

# ------------------------------------------------------------------------------------------------
# (a) The hyperparameter file
# ------------------------------------------------------------------------------------------------


def test_default_hyperparams_file_is_the_repository_one() -> None:
    assert default_hyperparams_file() == HYPERPARAMS_FILE
    assert HYPERPARAMS_FILE.is_file()


def test_hyperparams_file_entries() -> None:
    with HYPERPARAMS_FILE.open() as file:
        raw = yaml.safe_load(file)
    assert isinstance(raw, dict)
    entries = load_hyperparams_file(HYPERPARAMS_FILE)
    assert set(entries) == {
        *MUJOCO_ENVS,
        "Pendulum-v1",
        "CartPole-v1",
        "LunarLander-v3",
        "LunarLanderContinuous-v3",
        *MINATAR_ENVS,
    }

    for env_id in MUJOCO_ENVS:
        # One set of hyper-parameters for every task (the paper's), 1M steps
        assert entries[env_id] == entries["Ant-v5"], env_id
        assert entries[env_id]["n_timesteps"] == 1_000_000, env_id
        assert entries[env_id]["policy"] == "MlpPolicy", env_id
    assert entries["Pendulum-v1"]["n_timesteps"] == 100_000
    assert entries["CartPole-v1"]["n_timesteps"] == 100_000
    assert entries["CartPole-v1"]["n_steps"] == 500


@pytest.mark.parametrize("env_id", sorted(load_hyperparams_file(HYPERPARAMS_FILE)))
def test_hyperparams_entry_is_valid(env_id: str) -> None:
    entry = load_hyperparams_file(HYPERPARAMS_FILE)[env_id]
    if env_id in MINATAR_ENVS:
        pytest.importorskip("minatar")
        import sb3_trpo_replay.minatar  # noqa: F401  (registers the MinAtar tasks)
    # The env id exists in Gymnasium's registry (MuJoCo v5 tasks are registered even without mujoco)
    assert env_id in gym.envs.registry, env_id
    gym.spec(env_id)
    # Only the zoo's keys of an algorithm's entry, and constructor arguments of TRPOReplay (`test_zoo.py` reads
    # every entry with the zoo's ExperimentManager)
    unknown = set(entry) - {"n_timesteps", "policy", "n_envs", "env_wrapper"} - trpo_replay_kwargs()
    assert not unknown, f"{env_id}: unknown keys {sorted(unknown)}"
    # The zoo's VecNormalize must not be used: observations are normalised inside the policy
    assert "normalize" not in entry
    assert entry["policy"] == ("CnnPolicy" if env_id in MINATAR_ENVS else "MlpPolicy")
    assert as_int("n_timesteps", entry["n_timesteps"]) > 0 and as_int("n_envs", entry.get("n_envs", 1)) >= 1


def test_documented_kwargs_exist_in_trpo_replay() -> None:
    # The names this CLI and the hyperparameter file document must be real constructor arguments
    missing = DOCUMENTED_KWARGS - trpo_replay_kwargs()
    assert not missing, f"TRPOReplay.__init__ lacks {sorted(missing)}"


def test_load_hyperparams_file_errors(tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match="not found"):
        load_hyperparams_file(tmp_path / "missing.yml")
    bad = tmp_path / "bad.yml"
    bad.write_text("- a\n- b\n")
    with pytest.raises(ConfigError, match="must map environment ids"):
        load_hyperparams_file(bad)
    broken = tmp_path / "broken.yml"
    broken.write_text("CartPole-v1: {n_steps: [1, 2\n")
    with pytest.raises(ConfigError, match="could not parse"):
        load_hyperparams_file(broken)


# ------------------------------------------------------------------------------------------------
# (b) Parsing the command line, Python expressions
# ------------------------------------------------------------------------------------------------


def test_parser_passes_unknown_options_to_passthrough_subcommands(
    monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    # `train` hands its options to rl_zoo3's own parser, unparsed and in order
    args, extra_args = build_parser().parse_known_args(
        ["train", "--env", "CartPole-v1", "-n", "1000", "-params", "n_steps:250"]
    )
    assert args.command == "train"
    assert extra_args == ["--env", "CartPole-v1", "-n", "1000", "-params", "n_steps:250"]

    seen: dict[str, list[str]] = {}

    def run(args: Any) -> int:
        seen[args.command] = args.extra_args
        return 0

    strict = Subcommand(name="strict", help="h", add_arguments=lambda parser: parser.add_argument("--a"), run=run)
    loose = Subcommand(name="loose", help="h", add_arguments=lambda parser: None, run=run, pass_unknown_args=True)
    monkeypatch.setattr(cli_main, "get_subcommands", lambda: [strict, loose])
    assert main(["loose", "--anything", "1", "-h"]) == 0
    assert seen["loose"] == ["--anything", "1", "-h"]
    assert main(["strict", "--a", "1"]) == 0
    assert seen["strict"] == []
    # A subcommand that declares its options still refuses others
    with pytest.raises(SystemExit) as excinfo:
        main(["strict", "--b", "2"])
    assert excinfo.value.code == 2
    assert "unrecognized arguments: --b 2" in capsys.readouterr().err


def test_eval_expression() -> None:
    import torch as th
    from torch import nn

    value = eval_expression("policy_kwargs", "dict(net_arch=dict(pi=[64, 64], vf=[64, 64]), activation_fn=nn.Tanh)")
    assert value == {"net_arch": {"pi": [64, 64], "vf": [64, 64]}, "activation_fn": nn.Tanh}
    assert eval_expression("kfac_kwargs", "dict(dtype=th.float64)") == {"dtype": th.float64}
    # No builtin in scope but __import__, which names a class of another module (the MinAtar entries)
    expression = "dict(features_extractor_class=__import__('sb3_trpo_replay.minatar', fromlist=['MinAtarCNN']).MinAtarCNN)"
    from sb3_trpo_replay.minatar import MinAtarCNN

    assert eval_expression("policy_kwargs", expression) == {"features_extractor_class": MinAtarCNN}
    with pytest.raises(ConfigError, match="could not evaluate"):
        eval_expression("policy_kwargs", "open('/etc/passwd')")


# ------------------------------------------------------------------------------------------------
# (c) Errors reported clearly, integers
# ------------------------------------------------------------------------------------------------


def test_missing_env_entry(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    status = main(["train", "--env", "NoSuchEnv-v0", "--log-folder", str(tmp_path / "logs"), "--no-progress-bar"])
    assert status != 0
    err = capsys.readouterr().err
    assert "NoSuchEnv-v0" in err
    assert "Known environment ids" in err
    assert "CartPole-v1" in err and "Walker2d-v5" in err
    assert "Traceback" not in err
    assert not (tmp_path / "logs").exists()


def test_unknown_gymnasium_env(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    # An entry in the file, but no such environment in Gymnasium
    hyperparams_file = tmp_path / "hp.yml"
    hyperparams_file.write_text("NotRegistered-v3:\n  n_timesteps: 1000\n  policy: 'MlpPolicy'\n")
    status = main(["train", "--env", "NotRegistered-v3", "--conf-file", str(hyperparams_file), "-f", str(tmp_path)])
    assert status != 0
    err = capsys.readouterr().err
    assert "unknown Gymnasium environment 'NotRegistered-v3'" in err


@pytest.mark.parametrize(
    ("options", "message"),
    [
        (["-n", "0"], "-n/--n-timesteps must be at least 1, got 0"),
        (["--n-timesteps", "-5"], "-n/--n-timesteps must be at least 1, got -5"),
        (["-params", "n_stepz:100"], "-params n_stepz: unknown hyper-parameter"),
        (["-params", "n_steps:64", "gamma:abc"], "-params gamma:abc: not a Python value (NameError"),
        (["--hyperparams", "reset_momentum:True"], "-params reset_momentum was retired in 0.2.0"),
    ],
)
def test_train_refuses_a_bad_budget_or_hyper_parameter_before_the_zoo_starts(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], options: list[str], message: str
) -> None:
    assert main(["train", "--env", "CartPole-v1", "-f", str(tmp_path / "logs"), *options]) == 2
    err = capsys.readouterr().err
    assert message in err and "Traceback" not in err
    assert not (tmp_path / "logs").exists()  # (the zoo makes the run folder before it builds the model)


def test_train_reports_a_bad_hyper_parameter_value_in_one_line(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["train", "--env", "CartPole-v1", "-f", str(tmp_path / "logs"), "-params", "n_steps:-5"]) == 2
    err = capsys.readouterr().err
    assert "train: error: n_steps must be an integer >= 1, got -5" in err and "Traceback" not in err


def test_benchmark_refuses_bad_options_and_paths_in_one_line(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    a_file = tmp_path / "a_file"
    a_file.write_text("kept\n")
    cases = (
        (["report", "--results", str(tmp_path), "--bootstrap-reps", "0"], "--bootstrap-reps must be at least 1"),
        (["report", "--results", str(tmp_path), "--out", str(a_file)], f"--out {a_file}: cannot be a folder"),
        (["run", "--suite", "smoke", "--results", str(a_file)], f"--results {a_file}: not a folder"),
        (["run", "--suite", "smoke", "--results", str(a_file), "--dry-run"], f"--results {a_file}: not a folder"),
        (["speed", "--env", "Nope-v0", "--cases", "env-random-actions", "--out", str(tmp_path)], "unknown Gymnasium"),
        (["speed", "--cases", "env-random-actions", "--out", str(a_file)], f"--out {a_file}: cannot be a folder"),
        (["compress", "--results", str(a_file)], "results folder not found: " + f"{a_file} (a file)"),
        (["run", "--suite", "smoke", "--algo", "nosuch"], "(algorithms: trpo_replay, ppo, trpo; tasks: Pendulum-v1"),
    )
    for argv, message in cases:
        assert main(["benchmark", *argv]) == 2, argv
        err = capsys.readouterr().err
        assert message in err and "Traceback" not in err, (argv, err)
    assert a_file.read_text() == "kept\n" and sorted(p.name for p in tmp_path.iterdir()) == ["a_file"]


def test_an_interrupted_command_says_so_without_a_traceback(
    monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    def interrupted(args: Any) -> int:
        raise KeyboardInterrupt

    monkeypatch.setattr(cli_main, "get_subcommands", lambda: [Subcommand("x", "x", lambda parser: None, interrupted)])
    assert main(["x"]) == 130
    assert capsys.readouterr().err.strip().endswith("x: interrupted")


@pytest.mark.parametrize("option", [["--vec-env", "shm"], ["--vec-env=shm"]])
def test_retired_shared_memory_vec_env(tmp_path: Path, capsys: pytest.CaptureFixture[str], option: list[str]) -> None:
    status = main(["train", "--env", "CartPole-v1", "-f", str(tmp_path / "logs"), *option])
    assert status != 0
    err = capsys.readouterr().err
    assert "SharedMemoryVecEnv was retired" in err and "`git checkout levers-1` has it" in err
    assert "Traceback" not in err and not (tmp_path / "logs").exists()


def test_packaged_data_files_are_found_without_the_clone(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    # An installed wheel has no hyperparams/ beside the package: its copy in sb3_trpo_replay/data is used
    from sb3_trpo_replay import hyperparams as module

    package = tmp_path / "site-packages" / "sb3_trpo_replay"
    (package / "data").mkdir(parents=True)
    (package / "data" / "trpo_replay.yml").write_text("CartPole-v1:\n  n_timesteps: 10\n")
    monkeypatch.setattr(module, "__file__", str(package / "hyperparams.py"))
    monkeypatch.setattr(module.importlib.resources, "files", lambda name: package)
    assert module.default_hyperparams_file() == package / "data" / "trpo_replay.yml"
    # a clone's own file wins
    (tmp_path / "site-packages" / "hyperparams").mkdir()
    (tmp_path / "site-packages" / "hyperparams" / "trpo_replay.yml").write_text("{}\n")
    assert module.default_hyperparams_file() == tmp_path / "site-packages" / "hyperparams" / "trpo_replay.yml"


def test_missing_hyperparams_file(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    status = main(["train", "--env", "CartPole-v1", "--conf-file", str(tmp_path / "nope.yml")])
    assert status != 0
    assert "hyperparameter file not found" in capsys.readouterr().err


def test_missing_env_subprocess(tmp_path: Path) -> None:
    result = subprocess.run(
        [sys.executable, "-m", "sb3_trpo_replay", "train", "--env", "NoSuchEnv-v0", "--log-folder", str(tmp_path)],
        capture_output=True,
        text=True,
        timeout=120,
        env=subprocess_env(),
    )
    assert result.returncode != 0
    assert "Known environment ids" in result.stderr


def test_no_subcommand(capsys: pytest.CaptureFixture[str]) -> None:
    assert main([]) != 0
    assert "train" in capsys.readouterr().err


@pytest.mark.parametrize(
    ("value", "minimum", "expected"),
    [(1e6, 1, 1_000_000), ("1e6", 1, 1_000_000), (250, 1, 250), ("0", 0, 0), (3.0, 1, 3)],
)
def test_as_int(value: Any, minimum: int, expected: int) -> None:
    assert as_int("n", value, minimum) == expected
    assert isinstance(as_int("n", value, minimum), int)


@pytest.mark.parametrize("value", [1.5, "1.5", 0, True, None, "x", float("inf"), float("nan"), [1]])
def test_as_int_refuses(value: Any) -> None:
    with pytest.raises(ConfigError, match="n must be an integer >= 1"):
        as_int("n", value)


# ------------------------------------------------------------------------------------------------
# (d) Learning curve
# ------------------------------------------------------------------------------------------------


def test_rolling_mean() -> None:
    np.testing.assert_allclose(rolling_mean(np.array([1.0, 2.0, 3.0, 4.0]), 2), [1.0, 1.5, 2.5, 3.5])
    np.testing.assert_allclose(rolling_mean(np.array([1.0, 3.0]), 10), [1.0, 2.0])
    assert rolling_mean(np.array([]), 5).size == 0


def test_plot_learning_curve(tmp_path: Path) -> None:
    rng = np.random.default_rng(0)
    rows = [(float(20 + i + rng.normal()), 20 + i, 0.1 * i) for i in range(50)]
    write_monitor_csv(tmp_path / "0.monitor.csv", rows)
    write_monitor_csv(tmp_path / "1.monitor.csv", rows[:10], t_start=1_700_000_000.05)
    out_png = tmp_path / "plots" / "learning_curve.png"

    written = plot_learning_curve(tmp_path, out_png, title="TRPOReplay on CartPole-v1")

    assert Path(written) == out_png
    data = out_png.read_bytes()
    assert data.startswith(PNG_SIGNATURE)
    assert len(data) > 5_000


def test_monitor_episodes_count_the_steps_of_all_envs(tmp_path: Path) -> None:
    # Two envs of one VecEnv: an episode of env 1 ending after 30 of its own steps ends at step 60 of the run
    write_monitor_csv(tmp_path / "0.monitor.csv", [(1.0, 10, 0.5), (2.0, 40, 2.0)])
    write_monitor_csv(tmp_path / "1.monitor.csv", [(3.0, 30, 1.0)], t_start=1_700_000_000.5)
    episodes = monitor_episodes(tmp_path)
    assert list(episodes["env"]) == [0, 1, 0]  # in the order they ended
    assert list(episodes["steps"]) == [20, 60, 100]
    assert list(episodes["r"]) == [1.0, 3.0, 2.0]
    assert list(episodes["t"]) == pytest.approx([0.5, 1.5, 2.0])
    assert list(monitor_episodes(tmp_path, n_envs=4)["steps"]) == [40, 120, 200]


def test_monitor_episodes_read_compressed_files(tmp_path: Path) -> None:
    # `benchmark compress` stores a run's Monitor files as .gz: the curves read them as the plain ones
    import gzip

    (tmp_path / "plain").mkdir()
    (tmp_path / "gz").mkdir()
    write_monitor_csv(tmp_path / "plain" / "0.monitor.csv", [(1.0, 10, 0.5), (2.0, 40, 2.0)])
    (tmp_path / "gz" / "0.monitor.csv.gz").write_bytes(gzip.compress((tmp_path / "plain" / "0.monitor.csv").read_bytes()))
    plain, compressed = monitor_episodes(tmp_path / "plain"), monitor_episodes(tmp_path / "gz")
    assert list(compressed["r"]) == list(plain["r"]) == [1.0, 2.0] and list(compressed["steps"]) == [10, 50]


def test_rl_zoo_names_in_expressions() -> None:
    # (RL-Zoo's a2c.yml Atari entry: before, NameError)
    from stable_baselines3.common.sb2_compat.rmsprop_tf_like import RMSpropTFLike

    value = eval_expression("policy_kwargs", "dict(optimizer_class=RMSpropTFLike, optimizer_kwargs=dict(eps=1e-5))")
    assert value["optimizer_class"] is RMSpropTFLike
    assert eval_expression("x", "np.float32(2.0)") == 2.0


def test_plot_learning_curve_without_episodes(tmp_path: Path) -> None:
    write_monitor_csv(tmp_path / "0.monitor.csv", [])
    out_png = tmp_path / "curve.png"
    plot_learning_curve(tmp_path, out_png, title="no episode yet")
    assert out_png.read_bytes().startswith(PNG_SIGNATURE)


# ------------------------------------------------------------------------------------------------
# (e) End to end
# ------------------------------------------------------------------------------------------------


def test_train_draws_the_curve_of_its_own_run_folder(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    # A concurrent `train` in the same log folder made CartPole-v1_2 while this one trained: the learning curve is
    # this run's, in CartPole-v1_1 (before: the newest folder's, CartPole-v1_2)
    from rl_zoo3.exp_manager import ExperimentManager

    from sb3_trpo_replay.cli.main import main

    learn = ExperimentManager.learn

    def learn_beside_another_run(self: ExperimentManager, model: Any) -> None:
        learn(self, model)
        other = Path(self.log_path) / "CartPole-v1_2"
        other.mkdir()
        (other / "0.monitor.csv").write_text('#{"t_start": 0}\nr,l,t\n1.0,1,0.1\n')

    monkeypatch.setattr(ExperimentManager, "learn", learn_beside_another_run)
    log_folder = tmp_path / "logs"
    argv = ["train", "--env", "CartPole-v1", "-n", "500", "-f", str(log_folder), "--eval-freq", "-1", "--no-progress-bar"]
    assert main([*argv, "-params", "n_steps:250", "n_vf_updates:2"]) == 0
    runs = log_folder / "trpo_replay"
    assert (runs / "CartPole-v1_1" / "learning_curve.png").is_file()
    assert not (runs / "CartPole-v1_2" / "learning_curve.png").exists()


def test_train_end_to_end(tmp_path: Path) -> None:
    # `train` is `zoo train --algo trpo_replay --seed 0 --device cpu -P`, plus the learning curve
    log_folder = tmp_path / "logs"
    command = [sys.executable, "-m", "sb3_trpo_replay", "train", "--env", "CartPole-v1", "--n-timesteps", "1000"]
    command += ["--log-folder", str(log_folder), "--eval-freq", "500", "--eval-episodes", "1", "--num-threads", "1"]
    command += ["-params", "n_steps:250", "n_vf_updates:5"]
    # Run from another directory: the hyperparameter file is found relative to the package
    result = subprocess.run(command, capture_output=True, text=True, timeout=300, cwd=tmp_path, env=subprocess_env())
    assert result.returncode == 0, f"stdout:\n{result.stdout}\nstderr:\n{result.stderr}"

    run_dir = log_folder / "trpo_replay" / "CartPole-v1_1"
    model_path = run_dir / "CartPole-v1.zip"
    assert model_path.is_file()
    assert (run_dir / "evaluations.npz").is_file() and (run_dir / "best_model.zip").is_file()
    monitor_files = sorted(run_dir.glob("*.monitor.csv"))
    assert monitor_files, f"no monitor file in {run_dir}"
    assert len(monitor_files[0].read_text().splitlines()) > 2  # header lines + at least one episode
    png = run_dir / "learning_curve.png"
    assert png.read_bytes().startswith(PNG_SIGNATURE)
    assert f"Saving to {run_dir}" in result.stdout
    assert str(png) in result.stdout

    # The zoo's files, as `zoo train` writes them
    with (run_dir / "CartPole-v1" / "config.yml").open() as file:
        config = dict(yaml.load(file, Loader=yaml.UnsafeLoader))
    assert config["n_timesteps"] == 100_000  # the file's; -n overrides it without being saved here
    assert config["n_steps"] == 250
    assert config["n_vf_updates"] == 5
    assert config["policy"] == "MlpPolicy"
    with (run_dir / "CartPole-v1" / "args.yml").open() as file:
        saved_args = dict(yaml.load(file, Loader=yaml.UnsafeLoader))
    assert saved_args["env"] == "CartPole-v1"
    assert saved_args["n_timesteps"] == 1000
    assert saved_args["algo"] == "trpo_replay"
    # This project's defaults
    assert saved_args["seed"] == 0
    assert saved_args["device"] == "cpu"
    assert saved_args["progress"] is True
    assert saved_args["hyperparams"] == {"n_steps": 250, "n_vf_updates": 5}
    assert Path(saved_args["conf_file"]) == HYPERPARAMS_FILE

    # The saved agent loads and acts
    model = TRPOReplay.load(model_path, device="cpu")
    action, _ = model.predict(np.zeros(4, dtype=np.float32), deterministic=True)
    assert gym.spaces.Discrete(2).contains(int(action))


@pytest.mark.parametrize(
    "command",
    [
        ["--help"],
        ["benchmark", "--help"],
        ["benchmark", "run", "--help"],
        ["benchmark", "speed", "--help"],
        ["zoo", "--help"],
        ["train", "--help"],
        ["resume", "--help"],
    ],
)
def test_help_imports_no_torch(command: list[str]) -> None:
    """The package's names load on first use (PEP 562): asking for help loads no ML library."""
    probe = (
        "import sys, runpy\n"
        f"sys.argv = ['sb3_trpo_replay', *{command!r}]\n"
        "try:\n"
        "    runpy.run_module('sb3_trpo_replay', run_name='__main__')\n"
        "except SystemExit:\n"
        "    pass\n"
        "heavy = [name for name in ('torch', 'stable_baselines3', 'gymnasium', 'matplotlib') if name in sys.modules]\n"
        "print('HEAVY', heavy, file=sys.stderr)\n"
    )
    result = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, timeout=120, env=subprocess_env())
    assert "usage:" in result.stdout
    assert "HEAVY []" in result.stderr


def test_public_names_load_on_first_use() -> None:
    import sb3_trpo_replay
    from sb3_trpo_replay.trpo_replay import TRPOReplay

    assert sb3_trpo_replay.TRPOReplay is TRPOReplay
    assert set(sb3_trpo_replay.__all__) <= set(dir(sb3_trpo_replay))
    with pytest.raises(AttributeError, match="no attribute 'NoSuchName'"):
        _ = sb3_trpo_replay.NoSuchName  # type: ignore[attr-defined]
