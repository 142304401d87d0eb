"""TRPOReplay as an SB3 algorithm: spaces, save/load, seeding, logging, the barrier, bad input."""

import shutil
import warnings
from typing import Any

import gymnasium as gym
import numpy as np
import pytest
import torch as th
from conftest import edit_model_data
from gymnasium import spaces
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.env_util import make_vec_env
from stable_baselines3.common.envs import (
    IdentityEnv,
    IdentityEnvBox,
    IdentityEnvMultiBinary,
    IdentityEnvMultiDiscrete,
    SimpleMultiObsEnv,
)
from stable_baselines3.common.evaluation import evaluate_policy
from stable_baselines3.common.logger import configure
from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

from sb3_trpo_replay import MultiPolicyRolloutBuffer, TRPOReplay
from sb3_trpo_replay.kfac import KFACOptimizer
from sb3_trpo_replay.policies import TRPOReplayPolicy

SMALL = dict(n_steps=64, n_vf_updates=5, vf_batch_size=32, n_policy_updates=3)


@pytest.mark.parametrize(
    "env_fn",
    [
        lambda: IdentityEnvBox(ep_length=50),
        lambda: IdentityEnv(4, ep_length=50),
        lambda: IdentityEnvMultiDiscrete(3, ep_length=50),
        lambda: IdentityEnvMultiBinary(3, ep_length=50),
    ],
    ids=["box", "discrete", "multidiscrete", "multibinary"],
)
@pytest.mark.parametrize("preconditioner", ["kfac", "adam"])
def test_action_spaces_run(env_fn, preconditioner):
    model = TRPOReplay("MlpPolicy", DummyVecEnv([env_fn]), preconditioner=preconditioner, seed=0, **SMALL)
    model.learn(64 * 4)
    assert model.rollout_buffer.n_segments == 3
    for param in model.policy.parameters():
        assert th.isfinite(param).all()


def test_dict_observations_multi_input_policy():
    model = TRPOReplay("MultiInputPolicy", SimpleMultiObsEnv(random_start=True), seed=0, **SMALL)
    model.learn(128)
    assert type(model.rollout_buffer).__name__ == "DictMultiPolicyRolloutBuffer"
    obs = model.env.reset()
    action, _ = model.predict(obs, deterministic=True)
    assert action.shape == (1,)


def test_n_envs_and_state_independent_std():
    env = make_vec_env("Pendulum-v1", n_envs=4, seed=0)
    model = TRPOReplay("MlpPolicy", env, seed=0, policy_kwargs=dict(state_dependent_std=False), **SMALL)
    model.learn(64 * 4 * 2)
    assert model.rollout_buffer.n_envs == 4
    assert model.rollout_buffer.n_samples == 2 * 64 * 4
    # one std for every state, one parameter per action dimension; the paper's std is the actor's output
    observations = th.as_tensor(model.rollout_buffer.all_samples().observations[:50])
    std = model.policy.get_distribution(observations).distribution.stddev
    assert th.equal(std, std[:1].expand_as(std))
    assert [name for name, _ in model.policy.std_net.named_parameters()] == ["raw_std"]
    paper = TRPOReplay("MlpPolicy", env, seed=0, policy_kwargs=dict(state_dependent_std=True), **SMALL).learn(64 * 4)
    std = paper.policy.get_distribution(observations).distribution.stddev
    assert not th.equal(std, std[:1].expand_as(std))


def test_time_outs_keep_their_terminal_observation():
    env = DummyVecEnv([lambda: gym.make("Pendulum-v1", max_episode_steps=50)])
    model = TRPOReplay("MlpPolicy", env, seed=0, **SMALL)
    model.learn(64)
    buffer = model.rollout_buffer
    slot = buffer.segment_slots[-1]
    truncated = buffer.truncated[slot][:, 0]
    assert truncated.sum() == 1 and truncated[49]
    # The terminal observation is the last observation of the episode, not the reset observation after it
    assert not np.allclose(buffer.terminal_observations[slot][49, 0], buffer.observations[slot][50, 0])
    assert buffer.dones[slot][49, 0] == 1 and buffer.episode_starts[slot][50, 0] == 1
    # Rewards are stored raw: Pendulum's rewards are all <= 0, and no bootstrap was added to them
    assert np.all(buffer.rewards[slot] <= 0)


def test_ring_buffer_and_observation_statistics():
    model = TRPOReplay("MlpPolicy", "Pendulum-v1", seed=0, replay_segments=2, **SMALL)
    model.learn(64 * 5)
    buffer = model.rollout_buffer
    assert isinstance(buffer, MultiPolicyRolloutBuffer)
    assert buffer.capacity == 2 and buffer.n_segments == 2
    # Statistics were updated once per finished segment, with every observation of it
    assert model.policy.obs_normalizer.count.item() == 64 * 5


def _logged_values(model: TRPOReplay, steps: int) -> dict:
    class Record(BaseCallback):
        def __init__(self):
            super().__init__()
            self.values: dict = {}

        def _on_rollout_start(self) -> None:
            self.values.update(self.logger.name_to_value)

        def _on_step(self) -> bool:
            return True

    callback = Record()
    model.learn(steps, callback=callback)
    return callback.values


def test_logger_keys():
    model = TRPOReplay("MlpPolicy", "Pendulum-v1", seed=0, **SMALL)
    model.set_logger(configure(None, []))
    values = _logged_values(model, 64 * 4)  # values are read at the start of each rollout: 3 full-buffer updates
    expected = {
        "train/value_loss",
        "train/explained_variance",
        "train/explained_variance_fitted",
        "train/policy_loss",
        "train/kl",
        "train/barrier_active",
        "train/std_mean",
        "train/std_min",
        "train/std_max",
        "train/kfac_step_scale",
        "train/n_segments",
        "train/learning_rate",
        "train/vf_learning_rate",
        "train/kl_radius",
        "train/n_updates",
        "replay/clip_fraction",
        "train/clip_range",  # the default importance_weighting="clip"
        *(f"replay/{name}_age{age}" for name in ("kl", "ess", "ratio_mean", "advantage_mean") for age in (0, 1, 2)),
    }
    assert expected <= set(values)
    # (equal for the default state-independent std, up to the float rounding of the mean)
    std_min, std_mean, std_max = (values[f"train/std_{name}"] for name in ("min", "mean", "max"))
    assert 0.2 <= std_min <= std_mean * (1 + 1e-6) and std_mean <= std_max * (1 + 1e-6) and std_max <= 5.0
    assert not any(key.startswith("train/logit_gap") for key in values)  # (discrete actions only)


def test_logit_gaps_are_logged_for_discrete_actions():
    model = TRPOReplay("MlpPolicy", "CartPole-v1", seed=0, **SMALL)
    model.set_logger(configure(None, []))
    values = _logged_values(model, 64 * 2)
    assert 0 <= values["train/logit_gap_median"] <= values["train/logit_gap_max"] < 50


@pytest.mark.parametrize("kl_radius,acts", [(100.0, False), (1e-9, True)])  # (K-FAC's clip keeps a step's KL ~1e-6)
def test_the_update_s_gradient_has_the_barrier_only_outside_the_trust_region(kl_radius, acts):
    # The gradients _update_policy gives the optimiser, with barrier_coef 100 and 0 (the same run otherwise): the
    # same inside the trust region, different once a step's KL exceeds kl_radius (the second step's, at least)
    def gradients(barrier_coef: float) -> list[list[th.Tensor]]:
        kwargs = dict(SMALL, n_policy_updates=3)
        model = TRPOReplay("MlpPolicy", "Pendulum-v1", seed=0, kl_radius=kl_radius, barrier_coef=barrier_coef, **kwargs)
        recorded, step = [], model.actor_optimizer.step

        def recording_step(*args: Any, **kwargs: Any) -> Any:  # (on this model's optimiser only: nothing to undo)
            recorded.append([p.grad.clone() for p in model.policy.actor_parameters()])
            return step(*args, **kwargs)

        model.actor_optimizer.step = recording_step  # type: ignore[method-assign]
        model.learn(64)
        return recorded

    with_barrier, without = gradients(100.0), gradients(0.0)
    assert len(with_barrier) == len(without) == 3
    same = [all(th.equal(a, b) for a, b in zip(x, y, strict=True)) for x, y in zip(with_barrier, without, strict=True)]
    assert (not all(same)) == acts


def test_save_load_round_trip(tmp_path):
    model = TRPOReplay("MlpPolicy", "Pendulum-v1", seed=0, kl_radius=0.05, replay_segments=2, **SMALL)
    model.learn(64 * 3)
    obs = model.env.reset()
    action, _ = model.predict(obs, deterministic=True)
    model.save(tmp_path / "model.zip")

    loaded = TRPOReplay.load(tmp_path / "model.zip", env=make_vec_env("Pendulum-v1", n_envs=1))
    for name in (
        "kl_radius",
        "replay_segments",
        "n_steps",
        "n_vf_updates",
        "vf_batch_size",
        "n_policy_updates",
        "barrier_coef",
    ):
        assert getattr(loaded, name) == getattr(model, name), name
    loaded_action, _ = loaded.predict(obs, deterministic=True)
    np.testing.assert_allclose(loaded_action, action, rtol=1e-6)
    th.testing.assert_close(loaded.policy.obs_normalizer.obs_mean, model.policy.obs_normalizer.obs_mean)
    assert loaded.policy.obs_normalizer.count.item() == 64 * 3
    assert isinstance(loaded.actor_optimizer, KFACOptimizer)
    old_state, new_state = model.actor_optimizer.state_dict(), loaded.actor_optimizer.state_dict()
    assert new_state["param_groups"][0]["kfac_steps"] == old_state["param_groups"][0]["kfac_steps"] > 0
    for index, state in old_state["state"].items():
        for key, value in state.items():
            th.testing.assert_close(new_state["state"][index][key], value)
    critic_old, critic_new = model.policy.optimizer.state_dict(), loaded.policy.optimizer.state_dict()
    th.testing.assert_close(critic_new["state"][0]["exp_avg"], critic_old["state"][0]["exp_avg"])
    # and it trains on
    loaded.learn(64 * 2, reset_num_timesteps=False)
    assert loaded.num_timesteps == 64 * 5
    # K-FAC settings given to load() are the step's (SB3 restores the saved optimiser's settings with its state)
    group = TRPOReplay.load(tmp_path / "model.zip").actor_optimizer.param_groups[0]
    assert (group["kl_clip"], group["damping"]) == (0.03, 1e-2)
    changed = TRPOReplay.load(tmp_path / "model.zip", kfac_kwargs=dict(kl_clip=0.05, damping=0.02))
    group = changed.actor_optimizer.param_groups[0]
    assert (group["kl_clip"], group["damping"]) == (0.05, 0.02)
    assert group["kfac_steps"] == old_state["param_groups"][0]["kfac_steps"]  # (the rest of the state as saved)
    assert changed.kfac_kwargs == dict(kl_clip=0.05, damping=0.02)
    assert TRPOReplay.load(tmp_path / "model.zip", kfac_kwargs=None).kfac_kwargs == {}  # (None: as the constructor)


def test_a_model_loaded_with_another_learning_rate_clips_its_steps_as_a_new_model_with_it(tmp_path):
    TRPOReplay("MlpPolicy", "Pendulum-v1", seed=0, learning_rate=1e-2, **SMALL).learn(64).save(tmp_path / "m.zip")
    fresh = TRPOReplay("MlpPolicy", "Pendulum-v1", seed=0, learning_rate=1e-3, **SMALL)
    # K-FAC's clip uses initial_lr, which SB3 restores with the saved optimiser state; the model's rate wins
    loaded = TRPOReplay.load(tmp_path / "m.zip", custom_objects={"learning_rate": 1e-3})
    assert loaded.actor_optimizer.param_groups[0]["initial_lr"] == fresh.actor_optimizer.param_groups[0]["initial_lr"]
    fresh.set_parameters(str(tmp_path / "m.zip"))
    assert fresh.actor_optimizer.param_groups[0]["initial_lr"] == 1e-3
    assert TRPOReplay.load(tmp_path / "m.zip").actor_optimizer.param_groups[0]["initial_lr"] == 1e-2  # (unchanged)


def test_sb3_checkpoint_callback_saves_the_replay_buffer(tmp_path):
    from stable_baselines3.common.callbacks import CheckpointCallback

    model = TRPOReplay("MlpPolicy", "Pendulum-v1", seed=0, **SMALL)
    model.learn(64 * 3, callback=CheckpointCallback(160, str(tmp_path), save_replay_buffer=True))
    # SB3 saves model.replay_buffer where a model has one: here the multi-policy buffer (its finished segments)
    saved = tmp_path / "rl_model_replay_buffer_160_steps.pkl"
    assert saved.is_file() and model.replay_buffer is model.rollout_buffer
    loaded = TRPOReplay.load(tmp_path / "rl_model_160_steps.zip", env=make_vec_env("Pendulum-v1", n_envs=1))
    loaded.load_replay_buffer(saved)
    assert len(loaded.rollout_buffer.segment_slots) == 2  # (the third segment was being collected)
    loaded.learn(64, reset_num_timesteps=False)


def test_the_reward_scale_running_return_restarts_with_the_episodes():
    model = TRPOReplay("MlpPolicy", "Pendulum-v1", seed=0, **SMALL)
    model.learn(64)
    assert model.scale_rewards and np.all(model._discounted_returns != 0)
    model._discounted_returns[:] = 1e6
    model.learn(64, reset_num_timesteps=False)  # the same episodes go on
    assert np.all(np.abs(model._discounted_returns) > 1e5)
    model._discounted_returns[:] = 1e6
    model.learn(64)  # SB3 resets the env: new episodes, as VecNormalize's reset() zeroes its returns
    assert np.all(np.abs(model._discounted_returns) < 1e5)


def test_load_checks_its_keyword_arguments_as_the_constructor_does(tmp_path):
    TRPOReplay("MlpPolicy", "Pendulum-v1", seed=0, **SMALL).save(tmp_path / "kfac.zip")
    # (discrete actions: a Gaussian policy's file without a defaults version would also get the paper's std settings)
    TRPOReplay("MlpPolicy", "CartPole-v1", seed=0, preconditioner="adam", **SMALL).save(tmp_path / "adam.zip")
    with pytest.raises(TypeError, match=r"Unknown kfac_kwargs \['bogus'\]"):
        TRPOReplay.load(tmp_path / "kfac.zip", kfac_kwargs={"bogus": 1})
    with pytest.raises(ValueError, match="n_vf_updates must be an integer >= 0"):
        TRPOReplay.load(tmp_path / "kfac.zip", n_vf_updates=-1)
    with pytest.raises(ValueError, match="kfac_kwargs were given but preconditioner='adam'"):
        TRPOReplay.load(tmp_path / "adam.zip", kfac_kwargs={"kl_clip": 0.05})
    assert TRPOReplay.load(tmp_path / "adam.zip", kfac_kwargs=None).kfac_kwargs == {}
    # An Adam file of 0.2.0 saved the kl_clip it injected, and an older one no kfac_kwargs (then the paper's were
    # filled in): K-FAC's settings never acted on it, and it loads without them
    for edit in ({"kfac_kwargs": {"kl_clip": 0.03}}, {}):
        path = tmp_path / "adam_old.zip"
        shutil.copy(tmp_path / "adam.zip", path)

        def older(data: dict, edit: dict = edit) -> None:
            del data["_defaults_version"], data["kfac_kwargs"]
            data.update(edit)

        edit_model_data(path, older)
        loaded = TRPOReplay.load(path, env=make_vec_env("CartPole-v1", n_envs=1, seed=0))
        assert loaded.kfac_kwargs == {} and isinstance(loaded.actor_optimizer, th.optim.Adam)
        loaded.learn(SMALL["n_steps"], reset_num_timesteps=False)  # and it trains on


def test_same_seed_same_parameters():
    def run() -> list[th.Tensor]:
        model = TRPOReplay("MlpPolicy", "Pendulum-v1", seed=3, **SMALL)
        model.learn(64 * 3)
        return [p.detach().clone() for p in model.policy.parameters()]

    for a, b in zip(run(), run(), strict=True):
        th.testing.assert_close(a, b, rtol=0, atol=0)


def test_learn_continues_and_progress_bar(monkeypatch):
    from stable_baselines3.common import callbacks

    steps = []
    on_step = callbacks.ProgressBarCallback._on_step
    monkeypatch.setattr(callbacks.ProgressBarCallback, "_on_step", lambda self: steps.append(1) or on_step(self))
    model = TRPOReplay("MlpPolicy", "CartPole-v1", seed=0, **SMALL)
    model.learn(64 * 2, progress_bar=True)
    model.learn(64 * 2, reset_num_timesteps=False, progress_bar=True)
    assert model.num_timesteps == 64 * 4
    assert model._n_updates == 4
    assert len(steps) == 64 * 4  # SB3's bar, advanced at every env step of both calls


@pytest.mark.parametrize("full_segments", [1, 3])
def test_callback_can_stop_collection_without_corrupting_the_buffer(full_segments):
    class StopAfter(BaseCallback):
        def _on_step(self) -> bool:
            return self.n_calls < 64 * full_segments + 10

        def _on_rollout_end(self) -> None:  # each finished segment as the buffer holds it
            buffer = self.model.rollout_buffer
            self.stored = [(buffer.observations[slot].copy(), buffer.actions[slot].copy()) for slot in buffer.segment_slots]

    model = TRPOReplay("MlpPolicy", "CartPole-v1", seed=0, replay_segments=3, **SMALL)
    callback = StopAfter()
    model.learn(64 * 5, callback=callback)
    buffer = model.rollout_buffer
    assert buffer.n_segments == full_segments == len(callback.stored)
    # the stored segments are untouched by the 10 steps of the partial one (with 3 stored, the ring is full)
    for slot, (observations, actions) in zip(buffer.segment_slots, callback.stored, strict=True):
        np.testing.assert_array_equal(buffer.observations[slot], observations)
        np.testing.assert_array_equal(buffer.actions[slot], actions)
    buffer.compute_returns_and_advantage(model.policy.predict_values)
    assert buffer.n_samples == 64 * full_segments


def test_learn_after_a_stopped_collection_goes_on_from_the_env_s_current_observation():
    # A callback stops the collection after the env stepped: a later learn() continues from the observation that
    # step returned (before: from the one before it, so the first stored transition mixed two steps).
    class StopAt(BaseCallback):
        def _on_step(self) -> bool:
            self.new_obs = self.locals["new_obs"].copy()
            return self.n_calls < 5

    model = TRPOReplay("MlpPolicy", "CartPole-v1", seed=0, **SMALL)
    stop = StopAt()
    model.learn(64, callback=stop)
    np.testing.assert_array_equal(model._last_obs, stop.new_obs)
    model.learn(64, reset_num_timesteps=False)
    np.testing.assert_array_equal(model.rollout_buffer.observations[model.rollout_buffer.segment_slots[-1]][0], stop.new_obs)


def test_a_loaded_replay_buffer_is_replayed_by_the_next_learn(tmp_path):
    # `zoo train -i` loads the buffer, then calls learn() with SB3's reset_num_timesteps=True: the loaded segments
    # are replayed (before: emptied), as SB3's off-policy algorithms keep a loaded replay buffer
    model = TRPOReplay("MlpPolicy", "Pendulum-v1", seed=0, **SMALL)
    model.learn(64 * 3)
    model.save_replay_buffer(tmp_path / "buffer.pkl")
    model.save(tmp_path / "model.zip")
    loaded = TRPOReplay.load(tmp_path / "model.zip", env=make_vec_env("Pendulum-v1", n_envs=1))
    loaded.load_replay_buffer(tmp_path / "buffer.pkl")
    loaded.learn(64)
    assert loaded.rollout_buffer.n_segments == 3
    loaded.learn(64)  # (only once: a later fresh learn() starts a fresh buffer, as before)
    assert loaded.rollout_buffer.n_segments == 1
    loaded.save(tmp_path / "again.zip")
    assert "_buffer_loaded" not in TRPOReplay.load(tmp_path / "again.zip").__dict__


def test_integer_hyper_parameters_given_as_floats_are_integers():
    # (YAML's `!!float 64` reads 64.0; before, 64.0 passed the check and failed later with numpy's TypeError)
    model = TRPOReplay("MlpPolicy", "Pendulum-v1", n_steps=64.0, n_vf_updates=5.0, vf_batch_size=32.0, n_policy_updates=3.0)
    values = (model.n_steps, model.n_vf_updates, model.vf_batch_size, model.n_policy_updates)
    assert all(type(value) is int for value in values)
    model.learn(64)
    with pytest.raises(ValueError, match=r"n_steps must be an integer >= 1, got 64\.5"):
        TRPOReplay("MlpPolicy", "Pendulum-v1", n_steps=64.5)


def test_fresh_learn_or_new_env_starts_a_fresh_buffer():
    model = TRPOReplay("MlpPolicy", "Pendulum-v1", seed=0, **SMALL)
    model.learn(64 * 3)
    model.learn(64 * 2, reset_num_timesteps=False)
    assert model.rollout_buffer.n_segments == 3
    model.learn(64)
    assert model.rollout_buffer.n_segments == 1
    model.set_env(make_vec_env("Pendulum-v1", n_envs=1, env_kwargs=dict(g=2.0)))
    assert model.rollout_buffer.n_segments == 0


def test_vecnormalize_works_and_warns_about_double_normalisation():
    env = VecNormalize(make_vec_env("Pendulum-v1", n_envs=2, seed=0))
    model = TRPOReplay("MlpPolicy", env, seed=0, **SMALL)
    with pytest.warns(UserWarning) as record:
        model.learn(128)
    messages = " ".join(str(warning.message) for warning in record)
    assert "Observations are normalised twice" in messages and "Rewards are scaled twice" in messages
    env = VecNormalize(make_vec_env("Pendulum-v1", n_envs=2, seed=0), norm_obs=False)
    with pytest.warns(UserWarning, match="Rewards are scaled twice"):  # (and scale_rewards=True, the default)
        TRPOReplay("MlpPolicy", env, seed=0, **SMALL).learn(128)
    env = VecNormalize(make_vec_env("Pendulum-v1", n_envs=2, seed=0), norm_obs=False, norm_reward=False)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        TRPOReplay("MlpPolicy", env, seed=0, **SMALL).learn(128)


class BadEnv(gym.Env):
    """Returns a NaN observation or reward at a chosen step."""

    observation_space = spaces.Box(-1, 1, (2,), np.float32)
    action_space = spaces.Box(-1, 1, (1,), np.float32)

    def __init__(self, bad_step: int, what: str):
        self.bad_step, self.what, self.t = bad_step, what, 0

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        return np.zeros(2, np.float32), {}

    def step(self, action):
        self.t += 1
        obs, reward, truncated = np.zeros(2, np.float32), 0.0, False
        if self.t == self.bad_step:
            if self.what == "reward":
                reward = np.inf
            else:
                obs[1] = np.nan
                truncated = self.what == "terminal observation"  # (then the env returns the reset observation)
        return obs, reward, False, truncated, {}


@pytest.mark.parametrize("what", ["observation", "reward", "terminal observation"])
def test_non_finite_env_output_stops_training_with_step_and_env_index(what):
    env = DummyVecEnv([lambda: BadEnv(10**9, what), lambda: BadEnv(20, what)])
    model = TRPOReplay("MlpPolicy", env, seed=0, **SMALL)
    with pytest.raises(ValueError, match=rf"Non-finite {what} from env index 1 at rollout step 19"):
        model.learn(64 * 2)
    assert model.rollout_buffer.n_segments == 0
    for param in model.policy.parameters():
        assert th.isfinite(param).all()


def test_bad_hyperparameters_close_the_env_made_from_its_id_only(monkeypatch):
    closed = []
    monkeypatch.setattr(DummyVecEnv, "close", lambda self: closed.append(self))
    with pytest.raises(ValueError, match="n_steps"):
        TRPOReplay("MlpPolicy", "Pendulum-v1", n_steps=0)
    assert len(closed) == 1
    env = DummyVecEnv([lambda: gym.make("Pendulum-v1")])
    with pytest.raises(ValueError, match="n_steps"):
        TRPOReplay("MlpPolicy", env, n_steps=0)
    assert len(closed) == 1  # the user's env is theirs


@pytest.mark.parametrize(
    "kwargs,error,match",
    [
        (dict(replay_segments=0), ValueError, "replay_segments"),
        (dict(n_steps=0), ValueError, "n_steps"),
        (dict(vf_batch_size=0), ValueError, "vf_batch_size"),
        (dict(n_policy_updates=0), ValueError, "n_policy_updates"),
        (dict(kl_radius=-0.1), ValueError, "kl_radius"),
        (dict(barrier_coef=-1.0), ValueError, "barrier_coef"),
        (dict(learning_rate=0.0), ValueError, "learning_rate"),
        (dict(learning_rate=lambda _: -1.0), ValueError, "learning_rate"),
        (dict(vf_learning_rate=-1e-3), ValueError, "vf_learning_rate"),
        (dict(gamma=1.5), ValueError, "gamma"),
        (dict(preconditioner="sgd"), ValueError, "preconditioner"),
        (dict(kfac_kwargs=dict(dampening=0.1)), TypeError, "kfac_kwargs"),
        (dict(kfac_kwargs="dict(damping=0.1)"), TypeError, "kfac_kwargs must be a dict"),
        (dict(kfac_kwargs=[("damping", 0.1)]), TypeError, "kfac_kwargs must be a dict"),
        (dict(kfac_kwargs=dict(damping=-1.0)), ValueError, "damping"),
        (dict(policy_kwargs=dict(min_std=0.0)), ValueError, "min_std must be > 0"),
        (dict(policy_kwargs=dict(min_std=2.0, max_std=1.0)), ValueError, "min_std must be < max_std"),
        (dict(rollout_buffer_class=object), TypeError, "MultiPolicyRolloutBuffer"),
        (dict(importance_weighting="vtrace"), ValueError, "importance_weighting"),
        (dict(advantage_estimator="retrace"), ValueError, "advantage_estimator"),
        (dict(clip_range=-0.2), ValueError, "clip_range"),
        (dict(clip_range="lin_0.2"), TypeError, "clip_range must be a number or a schedule"),
        (dict(vf_learning_rate="1e-3"), TypeError, "vf_learning_rate must be a number or a schedule"),
        (dict(kl_radius="lin_0.1"), TypeError, "kl_radius must be a number or a schedule"),
        (dict(ent_coef=float("nan")), ValueError, "ent_coef must be a finite number"),
        (dict(ent_coef="0.01"), ValueError, "ent_coef must be a finite number"),
        (dict(kl_radius=lambda _: -0.1), ValueError, "kl_radius must be >= 0"),
        (dict(rollout_buffer_kwargs=dict(vtrace_c_bar=0.0)), ValueError, "vtrace_c_bar must be > 0"),
        # retired in 0.2.0 (levers-1 has them)
        (dict(reset_momentum=True), TypeError, "reset_momentum"),
        (dict(importance_weighting="truncated"), ValueError, "importance_weighting"),
        (dict(policy_kwargs=dict(std_parametrization="exp")), ValueError, "std_parametrization"),
    ],
)
def test_bad_hyperparameters(kwargs, error, match):
    with pytest.raises(error, match=match):
        TRPOReplay("MlpPolicy", "Pendulum-v1", **kwargs)


class TupleEnv(gym.Env):
    observation_space = spaces.Tuple([spaces.Discrete(2), spaces.Discrete(3)])
    action_space = spaces.Discrete(2)


class TupleActionEnv(gym.Env):
    observation_space = spaces.Box(-1, 1, (2,), np.float32)
    action_space = spaces.Tuple([spaces.Discrete(2), spaces.Discrete(3)])


@pytest.mark.parametrize("env_cls", [TupleEnv, TupleActionEnv])
def test_unsupported_spaces(env_cls):
    with pytest.raises(TypeError, match="supports"):
        TRPOReplay("MlpPolicy", DummyVecEnv([env_cls]))


def test_learns_cartpole():
    """Seeded learning check: the paper's defaults (but n_steps=500) solve CartPole-v1 within 20k steps."""
    th.set_num_threads(1)
    model = TRPOReplay("MlpPolicy", "CartPole-v1", n_steps=500, seed=0)
    model.learn(20_000)
    mean_return, _ = evaluate_policy(model, make_vec_env("CartPole-v1", n_envs=1, seed=123), n_eval_episodes=10)
    assert mean_return >= 400


def test_tensorboard_log(tmp_path):
    model = TRPOReplay("MlpPolicy", "Pendulum-v1", seed=0, tensorboard_log=str(tmp_path), **SMALL)
    model.learn(64 * 2, tb_log_name="run")
    assert list(tmp_path.glob("run_1/events.out.tfevents.*"))


def test_gpu_device_warns_like_sb3_for_mlp_policies(monkeypatch):
    assert TRPOReplay("MlpPolicy", "Pendulum-v1", **SMALL).device == th.device("cpu")  # CPU by default
    # No GPU here: pretend, to check that building the model on one gives SB3's warning for MLPs
    model = TRPOReplay("MlpPolicy", "Pendulum-v1", _init_setup_model=False, **SMALL)
    model.device = th.device("cuda")
    monkeypatch.setattr(TRPOReplayPolicy, "to", lambda self, device: self)
    with pytest.warns(UserWarning, match="primarily intended to run on the CPU"):
        model._setup_model()


def test_two_envs_in_subprocesses_make_segments_of_n_steps_per_env():
    """``n_envs=2, n_steps=50`` with ``SubprocVecEnv``: segments of 100 transitions, the same training as in one
    process (the envs and the agent draw the same random numbers wherever the envs step)."""

    def train(vec_env_cls):
        env = make_vec_env("Pendulum-v1", n_envs=2, seed=4, vec_env_cls=vec_env_cls)
        model = TRPOReplay("MlpPolicy", env, n_steps=50, n_vf_updates=2, vf_batch_size=64, n_policy_updates=2, seed=4)
        model.learn(400)
        env.close()
        return model

    from stable_baselines3.common.vec_env import SubprocVecEnv

    subproc, dummy = train(SubprocVecEnv), train(DummyVecEnv)
    assert subproc.num_timesteps == 400 and subproc.rollout_buffer.n_segments == 3
    assert subproc.rollout_buffer.n_samples == 300 and subproc.rollout_buffer.n_envs == 2
    subproc_state, dummy_state = subproc.policy.state_dict(), dummy.policy.state_dict()
    assert all(th.equal(subproc_state[key], dummy_state[key]) for key in dummy_state)


@pytest.mark.parametrize("env_id", ["Pendulum-v1", "CartPole-v1"])
def test_the_exact_kl_clip_trains_and_holds_the_steps(env_id):
    # kfac_kwargs kl_clip_estimate="exact": the clip bounds lr0^2 d^T F d with the Fisher of the mean KL over the
    # buffer's states; a tiny kl_clip makes it bind at every step, and the KL after the update stays small
    kfac_kwargs = dict(kl_clip_estimate="exact", kl_clip=1e-7)  # (unclipped, lr0^2 d^T F d is about 5e-6 here)
    model = TRPOReplay("MlpPolicy", env_id, seed=0, kfac_kwargs=kfac_kwargs, **SMALL)
    model.learn(SMALL["n_steps"] * 3)
    assert all(th.isfinite(p).all() for p in model.policy.parameters())
    values = model.logger.name_to_value
    assert values["train/kfac_step_scale"] < 1.0
    assert values["train/kl"] < 1e-6
