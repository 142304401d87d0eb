"""The off-policy corrections of the replayed segments against slow, obvious references: the policy term of each
importance weighting, the per-age diagnostics, the barrier's radius, the std parametrisations, the advantage
normalisation and the reward scaling."""

import json
import math
from pathlib import Path

import numpy as np
import pytest
import torch as th
from conftest import edit_model_data
from stable_baselines3.common.env_util import make_vec_env
from stable_baselines3.common.envs import IdentityEnv
from stable_baselines3.common.running_mean_std import RunningMeanStd
from stable_baselines3.common.vec_env import DummyVecEnv

from sb3_trpo_replay import CORRECTIONS, PAPER_KWARGS, TRPOReplay, objectives
from sb3_trpo_replay.collection import MAX_FOLD_BATCH, fold_batch
from sb3_trpo_replay.distributions import BoundedStdGaussianDistribution
from sb3_trpo_replay.saved_models import read_model_data

SMALL = dict(n_steps=64, n_vf_updates=5, vf_batch_size=32, n_policy_updates=3)


def trained(**kwargs) -> tuple[TRPOReplay, object]:
    """A model that has trained on 3 segments, with its buffer's targets recomputed."""
    model = TRPOReplay("MlpPolicy", "Pendulum-v1", seed=0, **{**SMALL, **kwargs})
    model.learn(64 * 4)
    model._compute_targets()
    return model, model.rollout_buffer.all_samples()


def gaussian_kl(mean_p, std_p, mean_q, std_q) -> float:
    """KL(p || q) of two diagonal Gaussians, summed over the dimensions (closed form, one state)."""
    return float(
        sum(
            math.log(sq / sp) + (sp**2 + (mp - mq) ** 2) / (2 * sq**2) - 0.5
            for mp, sp, mq, sq in zip(mean_p, std_p, mean_q, std_q, strict=True)
        )
    )


@pytest.mark.parametrize("n_envs", range(1, MAX_FOLD_BATCH + 1))
def test_reward_scaling_folds_returns_as_running_mean_std_does(n_envs):
    # the fast path of up to 7 envs: the same statistics as SB3's RunningMeanStd.update, bit for bit, on returns of
    # very different sizes (where the order of the additions shows in the last bits)
    rng = np.random.default_rng(n_envs)
    reference, fast = RunningMeanStd(shape=()), RunningMeanStd(shape=())
    for _ in range(3000):
        values = rng.normal(3.0, 50.0, n_envs) * 10.0 ** rng.integers(-6, 12, n_envs)
        reference.update(values)
        fold_batch(fast, values.tolist())
        assert (fast.mean, fast.var, fast.count) == (reference.mean, reference.var, reference.count)
    assert type(fast.mean) is type(reference.mean) and type(fast.var) is type(reference.var)


@pytest.mark.parametrize("weighting", ["none", "clip"])
def test_policy_objective_gradient_equals_reference(weighting):
    gen = th.Generator().manual_seed(0)
    n = 200
    log_prob = th.randn(n, generator=gen, dtype=th.float64).requires_grad_(True)
    behaviour = log_prob.detach() + 0.7 * th.randn(n, generator=gen, dtype=th.float64)
    advantages = th.randn(n, generator=gen, dtype=th.float64)
    centre = th.exp(0.3 * th.randn(n, generator=gen, dtype=th.float64))
    eps = 0.15
    objective = objectives.policy_objective(weighting, log_prob, behaviour, advantages, centre, eps)
    objective.sum().backward()

    expected = np.zeros(n)
    for i in range(n):
        a, ratio = float(advantages[i]), math.exp(float(log_prob[i].detach() - behaviour[i]))
        if weighting == "none":
            expected[i] = a  # d(A log pi) / d log pi
        else:  # the unclipped term is the minimum, unless the ratio left [c - eps, c + eps] on the improving side
            c = float(centre[i])
            improving_side_out = (a > 0 and ratio > c + eps) or (a < 0 and ratio < c - eps)
            expected[i] = 0.0 if improving_side_out else a * ratio
    np.testing.assert_allclose(log_prob.grad.numpy(), expected, rtol=1e-10, atol=1e-12)
    if weighting == "clip":
        assert (expected == 0).any() and (expected != 0).any()


def test_replay_diagnostics_equal_reference():
    # the paper's initial std (1.0): the policy moves by more per update than from the defaults' 0.5, so that the
    # ages' KLs are ordered (the last check), not level within float noise after 4 short iterations
    model, data = trained(policy_kwargs=dict(std_init=1.0))
    with th.no_grad():
        current = model.policy.get_distribution(data.observations)
        log_prob = current.log_prob(data.actions)
        behaviour = model.policy.distribution_from_params(data.behaviour_params)
        stats = objectives.replay_diagnostics(behaviour, current, log_prob, data.old_log_prob, data.segment_ages)
    params = model.policy.distribution_params(current).numpy()
    behaviour = data.behaviour_params.numpy()
    ages = data.segment_ages.numpy()
    ratios = np.exp(log_prob.numpy().astype(np.float64) - data.old_log_prob.numpy())
    dim = params.shape[1] // 2
    assert sorted(set(ages)) == [0, 1, 2]
    for age in (0, 1, 2):
        rows = np.flatnonzero(ages == age)
        kls = [gaussian_kl(behaviour[i, :dim], behaviour[i, dim:], params[i, :dim], params[i, dim:]) for i in rows]
        r = ratios[rows]
        assert stats[f"replay/kl_age{age}"] == pytest.approx(np.mean(kls), rel=1e-4, abs=1e-7)
        assert stats[f"replay/ess_age{age}"] == pytest.approx(r.sum() ** 2 / (len(r) * (r**2).sum()), rel=1e-5)
        assert stats[f"replay/ratio_mean_age{age}"] == pytest.approx(r.mean(), rel=1e-5)
    # the newest segment's behaviour policy is one update from the current one, the oldest's three
    assert stats["replay/kl_age0"] < stats["replay/kl_age2"]
    assert set(stats) == {f"replay/{name}_age{age}" for name in ("kl", "ess", "ratio_mean") for age in (0, 1, 2)}


def test_kl_radius_schedule_sets_the_radius_of_each_iteration():
    # the barrier measures KL(pi_old || pi) over every stored state against the radius at the current progress:
    # a radius of 0 is exceeded by every step but the first of an iteration (where pi is still pi_old), and a
    # huge one by none
    for radius, active in ((lambda progress: 0.0 * progress, 2 / 3), (lambda progress: 1e9 * progress, 0.0)):
        model, _ = trained(kl_radius=radius)
        model._current_progress_remaining = 1.0
        model.train()
        assert model.logger.name_to_value["train/barrier_active"] == pytest.approx(active)
    model, _ = trained(kl_radius=lambda progress: 0.004 * progress)
    model._current_progress_remaining = 1.0
    model.train()
    assert model.logger.name_to_value["train/kl_radius"] == pytest.approx(0.004)


@pytest.mark.parametrize("parametrization", ["sigmoid", "log_clamp"])
def test_std_parametrizations(parametrization):
    dist = BoundedStdGaussianDistribution(2, min_std=0.2, max_std=5.0, std_parametrization=parametrization)
    assert dist.std_from_raw(th.tensor([dist.raw_std_init(0.7)])).item() == pytest.approx(0.7)
    raw = th.tensor([-30.0, -3.0, 0.0, 1.0, 30.0], requires_grad=True)
    std = dist.std_from_raw(raw)
    assert ((std >= 0.2 - 1e-6) & (std <= 5.0 + 1e-6)).all()
    th.log(std).sum().backward()
    if parametrization == "log_clamp":
        # the value is clamped, but d log(std) / d raw = 1 everywhere (straight-through): never absorbing
        np.testing.assert_allclose(std.detach().numpy(), np.exp(np.clip(raw.detach().numpy(), math.log(0.2), math.log(5))))
        np.testing.assert_allclose(raw.grad.numpy(), np.ones(5))
    else:
        assert raw.grad[0].item() < 1e-10  # at the floor the sigmoid passes (almost) no gradient
    with pytest.raises(ValueError, match="std_parametrization"):
        BoundedStdGaussianDistribution(2, std_parametrization="softplus")


def test_log_clamp_policy_starts_at_std_init_and_saves(tmp_path):
    model = TRPOReplay("MlpPolicy", "Pendulum-v1", seed=0, policy_kwargs=dict(std_parametrization="log_clamp", std_init=0.5))
    obs = th.as_tensor(model.env.reset(), dtype=th.float32)
    std = model.policy.get_distribution(obs).distribution.stddev
    assert std.detach().numpy() == pytest.approx(0.5, rel=0.05)
    model.save(tmp_path / "model")
    loaded = TRPOReplay.load(tmp_path / "model")
    assert loaded.policy.action_dist.std_parametrization == "log_clamp"


def test_scale_rewards_uses_the_running_std_of_the_discounted_return(tmp_path):
    model = TRPOReplay("MlpPolicy", "Pendulum-v1", seed=0, scale_rewards=True, gamma=0.9, **SMALL)
    model.learn(64 * 3)
    buffer = model.rollout_buffer
    # reference: discounted returns of the stored reward stream (one env), VecNormalize's rule
    rewards = np.concatenate([buffer.rewards[slot, :, 0] for slot in buffer.segment_slots])
    dones = np.concatenate([buffer.dones[slot, :, 0] for slot in buffer.segment_slots])
    running, seen = 0.0, []
    for reward, done in zip(rewards, dones, strict=True):
        running = running * 0.9 + reward
        seen.append(running)
        if done:
            running = 0.0
    assert model.return_rms.count == pytest.approx(len(seen), abs=1e-3)
    assert model.return_rms.var == pytest.approx(np.var(seen), rel=1e-3)
    assert model.reward_scale == pytest.approx(1 / math.sqrt(np.var(seen)), rel=1e-3)
    # the raw rewards stay in the buffer; the targets use the scaled ones
    model._compute_targets()
    assert np.abs(buffer.returns[buffer.segment_slots]).max() < 0.2 * np.abs(rewards).max() / (1 - 0.9)
    model.save(tmp_path / "model")
    loaded = TRPOReplay.load(tmp_path / "model")
    assert loaded.return_rms.var == pytest.approx(model.return_rms.var)
    assert TRPOReplay("MlpPolicy", "Pendulum-v1", scale_rewards=False).reward_scale == 1.0


@pytest.mark.parametrize("weighting", ["none", "clip"])
@pytest.mark.parametrize("estimator", ["gae", "vtrace"])
@pytest.mark.parametrize("env", ["Pendulum-v1", "identity"])
def test_every_correction_trains(weighting, estimator, env):
    env = DummyVecEnv([lambda: IdentityEnv(4, ep_length=50)]) if env == "identity" else env
    model = TRPOReplay(
        "MlpPolicy",
        env,
        seed=0,
        importance_weighting=weighting,
        advantage_estimator=estimator,
        scale_rewards=True,
        **SMALL,
    )
    model.learn(64 * 4)
    assert all(th.isfinite(p).all() for p in model.policy.parameters())


def test_clip_range_schedule_sets_the_clipping_interval_of_each_iteration(monkeypatch):
    # a float or an SB3 schedule of the remaining progress, as PPO's clip_range; eps = clip_range * 2 / (K + 1)
    model = TRPOReplay("MlpPolicy", "Pendulum-v1", seed=0, clip_range=lambda progress: 0.4 * progress, **SMALL)
    seen = []
    objective = objectives.policy_objective

    def recording(weighting, log_prob, behaviour_log_prob, advantages, clip_centre, clip_eps):
        seen.append((model._current_progress_remaining, model.rollout_buffer.n_segments, clip_eps))
        return objective(weighting, log_prob, behaviour_log_prob, advantages, clip_centre, clip_eps)

    monkeypatch.setattr(objectives, "policy_objective", recording)
    model.learn(64 * 4)
    assert len(seen) == 4 * SMALL["n_policy_updates"]
    for progress, n_segments, eps in seen:
        assert eps == pytest.approx(0.4 * progress * 2 / (n_segments + 1))
    assert model.logger.name_to_value["train/clip_range"] == pytest.approx(0.4 * seen[-1][0])


def test_vtrace_log_probs_are_computed_once_per_iteration_unless_the_critic_fit_moves_the_actor(monkeypatch):
    model, _ = trained(advantage_estimator="vtrace")
    calls = []
    log_prob = model._log_prob
    monkeypatch.setattr(model, "_log_prob", lambda obs, actions: calls.append(1) or log_prob(obs, actions))
    model.train()
    assert len(calls) == 1  # stage 4 reuses stage 3's: the critic's optimiser holds no actor parameter
    # a critic optimiser that also moves an actor parameter: stage 4 computes them again
    model.policy.optimizer.add_param_group({"params": [model.policy.action_net.bias]})
    calls.clear()
    model.train()
    assert len(calls) == 2


def test_ent_coef_adds_minus_ent_coef_times_the_entropy_to_the_policy_loss(monkeypatch, tmp_path):
    # Reference: with a state-independent log-std the entropy is sum_i log std_i + const in every state, so the
    # term -ent_coef * H moves the gradient of the log-std by -ent_coef in each dimension and nothing else.
    grads, stats = {}, {}
    for coef in (0.0, 0.5):
        model, data = trained(n_policy_updates=1)  # the same model and buffer twice
        model.ent_coef = coef
        log_std = model.policy.std_net.raw_std.detach().clone()
        recorded = []
        step = model.actor_optimizer.step

        def recording_step(step=step, recorded=recorded, model=model):
            recorded.append({name: p.grad.clone() for name, p in model.policy.named_parameters() if p.grad is not None})
            step()

        monkeypatch.setattr(model.actor_optimizer, "step", recording_step)
        th.manual_seed(1)  # the same sampled actions of the Fisher pass
        stats[coef] = model._update_policy(data)
        (grads[coef],) = recorded
    assert grads[0.0].keys() == grads[0.5].keys() and "std_net.raw_std" in grads[0.0]
    for name, grad in grads[0.5].items():
        expected = th.full_like(grad, -0.5) if name == "std_net.raw_std" else th.zeros_like(grad)
        np.testing.assert_allclose((grad - grads[0.0][name]).numpy(), expected.numpy(), atol=1e-5, err_msg=name)
    # train/entropy_loss is minus the mean entropy (logged with ent_coef 0 too, as PPO's)
    entropy = float((log_std + 0.5 * math.log(2 * math.pi * math.e)).sum())
    assert stats[0.0]["entropy_loss"] == stats[0.5]["entropy_loss"] == pytest.approx(-entropy, rel=1e-5)
    model.save(tmp_path / "model")
    assert TRPOReplay.load(tmp_path / "model").ent_coef == 0.5


def test_the_defaults_are_the_paper_with_the_corrections(tmp_path):
    # the defaults live in the signatures; CORRECTIONS is read from them, PAPER_KWARGS is the one delta
    assert CORRECTIONS == dict(
        n_vf_updates=30,
        importance_weighting="clip",
        advantage_estimator="vtrace",
        scale_rewards=True,
        kfac_kwargs=dict(kl_clip=0.03),
        policy_kwargs=dict(std_init=0.5, std_parametrization="log_clamp", state_dependent_std=False),
    )
    paper = TRPOReplay("MlpPolicy", "Pendulum-v1", **PAPER_KWARGS)
    default = TRPOReplay("MlpPolicy", "Pendulum-v1")
    for key, value in PAPER_KWARGS.items():
        if key == "kfac_kwargs":
            assert paper.kfac_kwargs == value and default.kfac_kwargs == {}
            assert default.actor_optimizer.defaults["kl_clip"] == 0.03 and paper.actor_optimizer.defaults["kl_clip"] == 0.01
            assert paper.actor_optimizer.defaults["momentum"] == default.actor_optimizer.defaults["momentum"] == 0.9
        elif key == "policy_kwargs":
            for name, paper_value in value.items():
                assert getattr(paper.policy, name) == paper_value
                assert getattr(default.policy, name) == CORRECTIONS["policy_kwargs"].get(name, paper_value)
        else:
            assert getattr(paper, key) == value
            assert getattr(default, key) == CORRECTIONS.get(key, value), key
    # nothing is injected: the user's policy_kwargs are the model's
    mixed = TRPOReplay("MlpPolicy", "Pendulum-v1", policy_kwargs=dict(state_dependent_std=True), _init_setup_model=False)
    assert mixed.policy_kwargs == {"state_dependent_std": True}
    assert TRPOReplay("MlpPolicy", "CartPole-v1", _init_setup_model=False).policy_kwargs == {}

    # A model saved before the options existed (no such attribute in its file) loads with the paper's values
    path = tmp_path / "old.zip"
    paper.save(path)

    def before_the_options(data: dict) -> None:
        for key in ("importance_weighting", "advantage_estimator", "scale_rewards", "kfac_kwargs", "_defaults_version"):
            del data[key]
        data["policy_kwargs"] = {}  # (the policy's std settings omitted: a file of 0.2.0 or earlier had the paper's)

    edit_model_data(path, before_the_options)
    loaded = TRPOReplay.load(path)
    assert (loaded.importance_weighting, loaded.advantage_estimator, loaded.scale_rewards) == ("none", "gae", False)
    assert loaded.policy.std_parametrization == "sigmoid" and loaded.actor_optimizer.defaults["kl_clip"] == 0.01
    assert loaded.policy.state_dependent_std and loaded.policy.std_init == 1.0
    # ... and one whose kfac_kwargs omit kl_clip (then K-FAC's default: the paper's 0.01)
    edit_model_data(path, lambda data: data.update(kfac_kwargs={"damping": 0.02}, importance_weighting="clip"))
    loaded = TRPOReplay.load(path)
    assert loaded.actor_optimizer.defaults["kl_clip"] == 0.01 and loaded.actor_optimizer.defaults["damping"] == 0.02
    assert loaded.importance_weighting == "clip" and loaded.policy.std_parametrization == "sigmoid"
    # ... and a current file with what it saved
    default.save(tmp_path / "new.zip")
    loaded = TRPOReplay.load(tmp_path / "new.zip")
    assert (loaded.importance_weighting, loaded.advantage_estimator, loaded.scale_rewards) == ("clip", "vtrace", True)
    assert loaded.policy.std_parametrization == "log_clamp" and loaded.actor_optimizer.defaults["kl_clip"] == 0.03


@pytest.mark.parametrize("name", ["defaults", "defaults_damping", "paper", "defaults_discrete"])
def test_models_saved_by_020_load_as_trained(name):
    """Files saved by 0.2.0, whose defaults were injected into kfac_kwargs and policy_kwargs (tests/fixtures/main020)."""
    fixtures = Path(__file__).parent / "fixtures" / "main020"
    expected = json.loads((fixtures / "expected.json").read_text())[name]
    model = TRPOReplay.load(fixtures / f"{name}.zip")
    action = model.predict(np.array(expected["obs"], dtype=np.float32), deterministic=True)[0]
    np.testing.assert_allclose(action, expected["action"], rtol=1e-5, atol=1e-7)  # (to another CPU's float rounding)
    # (the settings a K-FAC step reads are its parameter group's, restored from the file's optimiser state)
    for settings in (model.actor_optimizer.defaults, model.actor_optimizer.param_groups[0]):
        assert settings["kl_clip"] == expected["kl_clip"] and settings["damping"] == expected["damping"]
    if not name.endswith("discrete"):  # (the std settings act on Gaussian policies only)
        for key in ("std_parametrization", "state_dependent_std", "std_init"):
            assert getattr(model.policy, key) == expected[key], key
    # SB3 accepts the file's own policy_kwargs given again, and the user's custom_objects win
    saved_policy_kwargs = read_model_data(fixtures / f"{name}.zip")["policy_kwargs"]
    TRPOReplay.load(fixtures / f"{name}.zip", policy_kwargs=saved_policy_kwargs)
    custom = TRPOReplay.load(fixtures / f"{name}.zip", custom_objects={"kfac_kwargs": {"damping": 0.05}})
    assert custom.kfac_kwargs == {"damping": 0.05}
    model.set_env(make_vec_env("CartPole-v1" if name.endswith("discrete") else "Pendulum-v1", n_envs=1, seed=0))
    model.learn(32, reset_num_timesteps=False)  # and it trains on


def test_advantage_normalisation_over_the_whole_buffer(monkeypatch):
    model, data = trained()
    advantages, ages = data.advantages.numpy().astype(np.float64), data.segment_ages.numpy()
    assert set(ages) == {0, 1, 2}
    # Reference: PPO's normalisation over every stored sample (unbiased std)
    whole = (advantages - advantages.mean()) / (advantages.std(ddof=1) + 1e-8)
    normalised = objectives.normalized_advantages(data.advantages)
    np.testing.assert_allclose(normalised.numpy(), whole, atol=1e-5)
    # the policy term gets them
    seen = []
    objective = objectives.policy_objective

    def recording(weighting, log_prob, behaviour_log_prob, advantages, *args):
        seen.append(advantages.clone())
        return objective(weighting, log_prob, behaviour_log_prob, advantages, *args)

    monkeypatch.setattr(objectives, "policy_objective", recording)
    stats = model._update_policy(data)
    np.testing.assert_allclose(seen[0].numpy(), normalised.numpy())
    # the diagnostic: each segment's mean of the normalised advantages (a segment's offset is the critic's error)
    for age in (0, 1, 2):
        assert stats[f"replay/advantage_mean_age{age}"] == pytest.approx(whole[ages == age].mean(), abs=1e-5)
    # normalize_advantage=False: the policy term gets the advantages as they are (the offsets are still logged)
    model.normalize_advantage = False
    seen.clear()
    stats = model._update_policy(data)
    assert th.equal(seen[0], data.advantages) and "replay/advantage_mean_age2" in stats
    # the per-segment normalisation was retired (levers-1 has it)
    with pytest.raises(ValueError, match="normalize_advantage must be True or False"):
        TRPOReplay("MlpPolicy", "Pendulum-v1", normalize_advantage="segment")


def test_the_small_objective_functions_against_references():
    gen = th.Generator().manual_seed(3)
    n = 300
    log_prob, behaviour = th.randn(n, generator=gen), th.randn(n, generator=gen)
    centre = th.exp(0.2 * th.randn(n, generator=gen))
    eps = objectives.geppo_clip_eps(0.2, 3)
    assert eps == pytest.approx(0.1)  # PPO's 0.2, scaled by 2 / (K + 1) for K = 3 segments
    ratios = np.exp((log_prob - behaviour).numpy().astype(np.float64))
    outside = [abs(r - c) > eps for r, c in zip(ratios, centre.numpy(), strict=True)]
    assert objectives.clip_fraction(log_prob, behaviour, centre, eps) == pytest.approx(np.mean(outside), abs=1e-6)
    kl = th.tensor([0.05, 0.2])
    assert objectives.barrier_excess(kl, 0.1).tolist() == pytest.approx([0.0, 0.1])
    ages = th.tensor([2, 2, 1, 1, 0, 0, 0])
    values = th.tensor([1.0, 3.0, -1.0, -2.0, 0.5, 0.5, 2.0])
    assert objectives.advantage_offsets(values, ages) == pytest.approx(
        {"replay/advantage_mean_age0": 1.0, "replay/advantage_mean_age1": -1.5, "replay/advantage_mean_age2": 2.0}
    )
    assert th.equal(objectives.normalized_advantages(values[:1]), values[:1])  # one sample: as it is
