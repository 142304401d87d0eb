"""
Options retired in 0.2.0 (sb3_trpo_replay.retired): files saved at the tag levers-1 with them at their neutral
values load and act as they did; other values, and benchmark variants that use them, fail with the tag's name.
The model files of tests/fixtures/levers1 were saved at levers-1 by its make_fixtures.py.
"""

from __future__ import annotations

import dataclasses
import io
import json
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
import yaml
from conftest import REPO_ROOT, edit_model_data

from sb3_trpo_replay import TRPOReplay
from sb3_trpo_replay.benchmark.suites import check_retired, load_suite
from sb3_trpo_replay.cli.main import main
from sb3_trpo_replay.hyperparams import ConfigError
from sb3_trpo_replay.retired import RETIRED_OPTIONS, drop_retired

FIXTURES = REPO_ROOT / "tests" / "fixtures" / "levers1"
EXPECTED = json.loads((FIXTURES / "expected_actions.json").read_text())


@pytest.mark.parametrize("name", ["neutral", "neutral_policy_kwargs"])
def test_a_model_saved_with_retired_options_at_their_neutral_values_loads_and_acts_as_saved(name: str) -> None:
    model = TRPOReplay.load(FIXTURES / f"{name}.zip")
    action, _ = model.predict(np.array(EXPECTED["obs"], dtype=np.float32), deterministic=True)
    # (to float32 rounding: another CPU's kernels round the network's last bits differently from the saving machine's)
    np.testing.assert_allclose(action, EXPECTED["actions"][name], rtol=1e-5, atol=1e-7)
    assert not set(RETIRED_OPTIONS) & set(vars(model))  # the retired attributes are dropped
    assert "critic_sees_behaviour" not in model.policy_kwargs
    # ... from a file object too, and it trains on (with its saved replay buffer)
    with open(FIXTURES / f"{name}.zip", "rb") as file:
        model = TRPOReplay.load(io.BufferedReader(file), env=gym.make("Pendulum-v1"))  # type: ignore[arg-type]
    model.load_replay_buffer(FIXTURES / "neutral_buffer.pkl")
    assert not hasattr(model.rollout_buffer, "terminal_behaviour_params")
    model.learn(64, reset_num_timesteps=False)


@pytest.mark.parametrize(
    "name, what",
    [
        ("reset_momentum", "reset_momentum=True"),
        ("critic_sees_behaviour", "policy_kwargs critic_sees_behaviour=True"),
        ("normalize_advantage_segment", "normalize_advantage='segment'"),
        ("truncated", "importance_weighting='truncated'"),
    ],
)
def test_a_model_saved_with_a_retired_option_in_use_fails_clearly(name: str, what: str) -> None:
    with pytest.raises(ValueError, match=rf"{name}\.zip: {what} was retired in 0\.2\.0 .* `git checkout levers-1` has it"):
        TRPOReplay.load(FIXTURES / f"{name}.zip")


def test_drop_retired() -> None:
    neutral = {"lr_target_kl": None, "rho_max": 2.0, "min_segment_ess": 0, "reset_momentum": False, "n_steps": 8}
    assert drop_retired(neutral, "here") == {"n_steps": 8}
    assert drop_retired({"policy_kwargs": {"critic_sees_behaviour": False, "std_init": 1.0}}, "here") == {
        "policy_kwargs": {"std_init": 1.0}
    }
    assert drop_retired({"policy_kwargs": "dict(net_arch=[8])"}, "here") == {"policy_kwargs": "dict(net_arch=[8])"}
    for bad in ({"lr_target_kl": 0.01}, {"barrier_kl_states": "behaviour"}, {"importance_weighting": "ratio"}):
        with pytest.raises(ValueError, match=r"here: .* `git checkout levers-1` has it"):
            drop_retired(bad, "here")


def test_published_suites_keep_their_retired_variants_but_cannot_run_them(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    tuning = load_suite("tuning")  # the published suites still load (their reports keep the rows)
    labels = {run.label: run for run in tuning.runs}
    with pytest.raises(ConfigError, match=r"reset_momentum=True was retired .* `git checkout levers-1` has it"):
        check_retired(labels["trpo_replay-geppo_logstd_rs_vt_kl3_sistd_mr"])
    # the paper variant spells retired options at their neutral values: it still runs, without them
    paper = next(run for run in load_suite("core").runs if run.label == "trpo_replay-paper")
    assert {"reset_momentum", "min_segment_ess"} <= set(paper.overrides)
    assert not {"reset_momentum", "min_segment_ess"} & set(check_retired(paper))

    suites = {
        "s": {"n_timesteps": 64, "seeds": [0], "envs": ["Pendulum-v1"], "algos": ["ppo", "trpo_replay-mr"]},
    }
    path = tmp_path / "suites.yml"
    path.write_text(yaml.safe_dump({"variants": {"trpo_replay": {"mr": {"reset_momentum": True}}}, "suites": suites}))
    argv = ["benchmark", "run", "--suite", "s", "--suites-file", str(path), "--results", str(tmp_path / "results")]
    assert main(argv) == 2  # at once: nothing was run, not even the baseline
    error = capsys.readouterr().err
    assert "reset_momentum=True was retired in 0.2.0" in error and "`git checkout levers-1` has it" in error
    assert not (tmp_path / "results").exists()


def test_load_from_a_stream_at_any_position_and_with_custom_objects(tmp_path: Path) -> None:
    import base64
    import sys
    import types

    import cloudpickle

    model = TRPOReplay("MlpPolicy", "Pendulum-v1", n_steps=32, vf_batch_size=32, policy_kwargs={"net_arch": [8]})
    stream = io.BytesIO()
    model.save(stream)  # left at its end, as SB3's own load accepts it
    assert TRPOReplay.load(stream).n_steps == 32
    # a file whose policy_kwargs refer to a module that is gone: custom_objects replaces the entry, as in SB3
    ghost = types.ModuleType("ghost_module_of_the_test")
    exec("class Extractor: pass", ghost.__dict__)
    ghost.Extractor.__module__ = ghost.__name__
    sys.modules[ghost.__name__] = ghost
    pickled = cloudpickle.dumps({**model.policy_kwargs, "ghost": ghost.Extractor})
    del sys.modules[ghost.__name__]
    path = tmp_path / "model.zip"
    model.save(path)
    serialized = {":type:": "<class 'dict'>", ":serialized:": base64.b64encode(pickled).decode()}
    edit_model_data(path, lambda data: data.update(policy_kwargs=serialized))
    with pytest.raises(ModuleNotFoundError):
        TRPOReplay.load(path)
    loaded = TRPOReplay.load(path, custom_objects={"policy_kwargs": model.policy_kwargs})
    assert loaded.policy_kwargs == model.policy_kwargs


def test_retired_options_in_a_zoo_string_or_in_the_task_entry_are_refused(tmp_path: Path) -> None:
    common = {"n_timesteps": 64, "seeds": [0], "envs": ["Pendulum-v1"]}
    variants = {
        "cb_string": {"policy_kwargs": "dict(critic_sees_behaviour=True)"},
        "cb_string_off": {"policy_kwargs": "dict(critic_sees_behaviour=False, net_arch=[8])"},
    }
    suites = {name: {**common, "algos": [f"trpo_replay-{name}"]} for name in variants}
    path = tmp_path / "suites.yml"
    path.write_text(yaml.safe_dump({"variants": {"trpo_replay": variants}, "suites": suites}))
    (run,) = load_suite("cb_string", path).runs
    with pytest.raises(ConfigError, match="critic_sees_behaviour=True was retired"):
        check_retired(run)
    (run,) = load_suite("cb_string_off", path).runs
    assert check_retired(run) == {"policy_kwargs": {"net_arch": [8]}}
    # a retired option in the task's entry (a hyper-parameter file of the user's) counts too
    entry = dataclasses.replace(run, overrides={}, hyperparams={**(run.hyperparams or {}), "reset_momentum": True})
    with pytest.raises(ConfigError, match="reset_momentum=True was retired"):
        check_retired(entry)


def test_a_retired_option_given_to_load_fails_as_in_the_constructor(tmp_path: Path) -> None:
    # (before: load() took it, SB3 set it on the model and the loader dropped it again: silently ignored)
    with pytest.raises(ValueError, match=r"reset_momentum=True was retired in 0\.2\.0"):
        TRPOReplay.load(FIXTURES / "neutral.zip", reset_momentum=True)
    with pytest.raises(ValueError, match="policy_kwargs critic_sees_behaviour=True was retired"):
        TRPOReplay.load(FIXTURES / "neutral.zip", policy_kwargs={"critic_sees_behaviour": True})
    TRPOReplay.load(FIXTURES / "neutral.zip", reset_momentum=False)  # (at its neutral value: what it computed)


def test_a_policy_saved_alone_with_a_retired_option_loads(tmp_path: Path) -> None:
    # levers-1's policy.save() wrote critic_sees_behaviour=False among the constructor's arguments
    import torch as th

    from sb3_trpo_replay.policies import TRPOReplayPolicy

    policy = TRPOReplay.load(FIXTURES / "neutral.zip").policy
    policy.save(tmp_path / "policy.pt")
    saved = th.load(tmp_path / "policy.pt", weights_only=False)
    for value, name in ((False, "neutral.pt"), (True, "active.pt")):
        th.save({**saved, "data": {**saved["data"], "critic_sees_behaviour": value}}, tmp_path / name)
    loaded = TRPOReplayPolicy.load(str(tmp_path / "neutral.pt"))
    obs = np.array(EXPECTED["obs"], dtype=np.float32)
    np.testing.assert_array_equal(loaded.predict(obs, deterministic=True)[0], policy.predict(obs, deterministic=True)[0])
    with pytest.raises(ValueError, match="critic_sees_behaviour=True was retired"):
        TRPOReplayPolicy.load(str(tmp_path / "active.pt"))
