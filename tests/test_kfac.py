"""K-FAC against dense references."""

import copy

import numpy as np
import pytest
import torch as th
from torch import nn

from sb3_trpo_replay.kfac import KFACOptimizer, kfac_direction


def random_spd(n: int, generator: th.Generator) -> th.Tensor:
    x = th.randn(n, n, generator=generator, dtype=th.float64)
    return x @ x.T / n + 0.1 * th.eye(n, dtype=th.float64)


def dense_natural_gradient(a: th.Tensor, g: th.Tensor, grad: th.Tensor, damping: float) -> th.Tensor:
    """(A kron G + damping I)^-1 vec(grad), with vec() stacking columns (so (A kron G) vec(X) = vec(G X A))."""
    fisher = th.kron(a, g) + damping * th.eye(a.shape[0] * g.shape[0], dtype=a.dtype)
    vec = grad.T.reshape(-1)
    return th.linalg.solve(fisher, vec).reshape(grad.shape[1], grad.shape[0]).T


def eigen(a: th.Tensor, g: th.Tensor) -> tuple[th.Tensor, th.Tensor, th.Tensor, th.Tensor]:
    d_a, q_a = th.linalg.eigh(a)
    d_g, q_g = th.linalg.eigh(g)
    return q_a, d_a, q_g, d_g


@pytest.mark.parametrize("n_in,n_out,damping", [(3, 2, 1e-2), (5, 4, 1.0), (1, 3, 1e-3)])
def test_direction_equals_dense_inverse(n_in, n_out, damping):
    gen = th.Generator().manual_seed(n_in * 10 + n_out)
    a, g = random_spd(n_in + 1, gen), random_spd(n_out, gen)  # +1: the bias as a homogeneous coordinate
    weight_grad = th.randn(n_out, n_in, generator=gen, dtype=th.float64)
    bias_grad = th.randn(n_out, generator=gen, dtype=th.float64)
    weight_dir, bias_dir = kfac_direction(weight_grad, bias_grad, eigen(a, g), damping)
    expected = dense_natural_gradient(a, g, th.cat([weight_grad, bias_grad[:, None]], dim=1), damping)
    assert bias_dir is not None
    th.testing.assert_close(th.cat([weight_dir, bias_dir[:, None]], dim=1), expected)


def test_factors_are_the_fisher_kronecker_factors():
    """A = E[a a^T] with the homogeneous 1; G = E[g g^T] with per-sample gradients (not the mean's)."""
    th.manual_seed(0)
    layer = nn.Linear(3, 2)
    opt = KFACOptimizer([layer], stat_decay=0.5)
    x = th.randn(16, 3)
    with opt.record_statistics():
        out = layer(x)
        loss = (out**2).sum(dim=1).mean()
        loss.backward()
    a_hom = th.cat([x, th.ones(16, 1)], dim=1)
    per_sample_g = 2 * out.detach()  # d (out_i^2).sum() / d out_i
    state = opt.state[layer.weight]
    th.testing.assert_close(state["A"], a_hom.T @ a_hom / 16)
    th.testing.assert_close(state["G"], per_sample_g.T @ per_sample_g / 16)
    # Running average on the next batch
    old_a = state["A"].clone()
    x2 = th.randn(8, 3)
    with opt.record_statistics():
        (layer(x2) ** 2).sum(dim=1).mean().backward()
    a2 = th.cat([x2, th.ones(8, 1)], dim=1)
    th.testing.assert_close(state["A"], 0.5 * old_a + 0.5 * a2.T @ a2 / 8)


def setup_layer(kl_clip: float = 1e6, momentum: float = 0.0, lr: float = 0.1) -> tuple[nn.Linear, KFACOptimizer, th.Tensor]:
    th.manual_seed(1)
    layer = nn.Linear(4, 3)
    opt = KFACOptimizer([layer], lr=lr, damping=1e-2, kl_clip=kl_clip, momentum=momentum, stat_decay=0.0)
    x = th.randn(32, 4)
    with opt.record_statistics():
        out = layer(x)
        (-th.distributions.Normal(out, 1.0).log_prob(th.randn_like(out))).sum(dim=1).mean().backward()
    opt.zero_grad()
    (layer(x).sum(dim=1) ** 2).mean().backward()
    return layer, opt, x


def test_step_applies_the_natural_gradient():
    layer, opt, _ = setup_layer()
    state = opt.state[layer.weight]
    expected = dense_natural_gradient(
        state["A"].double(), state["G"].double(), th.cat([layer.weight.grad, layer.bias.grad[:, None]], 1).double(), 1e-2
    )
    before = th.cat([layer.weight, layer.bias[:, None]], dim=1).detach().clone()
    opt.step()
    after = th.cat([layer.weight, layer.bias[:, None]], dim=1).detach()
    assert opt.last_step_scale == 1.0 and not opt.last_fallback
    th.testing.assert_close((before - after).double() / 0.1, expected, rtol=1e-4, atol=1e-5)


def test_kl_clip_rescales_the_step():
    layer, opt, _ = setup_layer(kl_clip=1e-6)
    grads = [layer.weight.grad.clone(), layer.bias.grad.clone()]
    directions, _ = opt.preconditioned_gradients()
    vg = 0.1**2 * sum(float((directions[p] * g).sum()) for p, g in zip([layer.weight, layer.bias], grads, strict=True))
    before = [p.detach().clone() for p in (layer.weight, layer.bias)]
    opt.step()
    scale = opt.last_step_scale
    assert scale == pytest.approx(np.sqrt(1e-6 / vg), rel=1e-4) and scale < 1
    # The rescaled step satisfies lr^2 * g^T F^-1 g * scale^2 = kl_clip
    assert vg * scale**2 == pytest.approx(1e-6, rel=1e-3)
    for p, b in zip((layer.weight, layer.bias), before, strict=True):
        th.testing.assert_close(b - p.detach(), 0.1 * scale * directions[p])


def test_momentum_in_baselines_convention():
    """buf = m * buf + d; the parameters move by lr * (1 - m) * buf (tf MomentumOptimizer(lr * (1 - m), m))."""
    layer, opt, x = setup_layer(momentum=0.9)
    opt.step()
    d1 = opt.state[layer.weight]["momentum_buffer"].clone()
    opt.zero_grad()
    (layer(x).sum(dim=1) ** 2).mean().backward()
    directions, _ = opt.preconditioned_gradients()
    before = layer.weight.detach().clone()
    opt.step()
    buf = opt.state[layer.weight]["momentum_buffer"]
    th.testing.assert_close(buf, 0.9 * d1 + directions[layer.weight] * opt.last_step_scale)
    th.testing.assert_close(before - layer.weight.detach(), 0.1 * (1 - 0.9) * buf)


def test_steady_direction_moves_parameters_by_lr_per_step():
    """With a constant direction the step tends to lr * direction: the KL clip bounds the steady-state step."""
    param = nn.Parameter(th.zeros(3))
    holder = nn.Module()
    holder.p = param
    opt = KFACOptimizer([holder], lr=0.1, momentum=0.9, kl_clip=1e6)  # no nn.Linear: plain gradient
    moves = []
    for _ in range(200):
        before = param.detach().clone()
        param.grad = th.ones(3)
        opt.step()
        moves.append(float((before - param.detach())[0]))
    assert moves[0] == pytest.approx(0.1 * 0.1)
    assert moves[-1] == pytest.approx(0.1, rel=1e-4)  # float32 parameters


def test_non_finite_factor_falls_back_to_plain_gradient():
    layer, opt, _ = setup_layer()
    opt.state[layer.weight]["A"][0, 0] = float("nan")
    opt.param_groups[0]["kfac_steps"] = 0  # an eigen update is due
    grad = layer.weight.grad.clone()
    before = layer.weight.detach().clone()
    with pytest.warns(UserWarning, match="not finite"):
        opt.step()
    assert opt.last_fallback
    th.testing.assert_close(before - layer.weight.detach(), 0.1 * grad)
    assert all(th.isfinite(p).all() for p in layer.parameters())
    # The next statistics replace the broken factor instead of averaging into it
    with opt.record_statistics():
        layer(th.randn(8, 4)).sum().backward()
    assert th.isfinite(opt.state[layer.weight]["A"]).all()


def test_failed_decomposition_falls_back(monkeypatch):
    _, opt, _ = setup_layer()

    def broken_eigh(*args, **kwargs):
        raise th.linalg.LinAlgError("did not converge")

    monkeypatch.setattr(th.linalg, "eigh", broken_eigh)
    with pytest.warns(UserWarning, match="eigen-decomposition"):
        opt.step()
    assert opt.last_fallback


def test_a_decomposition_that_failed_on_a_later_layer_is_retried_at_the_next_step(monkeypatch):
    """The first layer decomposed, the second failed: the next step decomposes again (before, it checked the first
    layer only and took the plain gradient, without a warning, until the next scheduled update)."""
    th.manual_seed(2)
    net = nn.Sequential(nn.Linear(4, 3), nn.Tanh(), nn.Linear(3, 2))
    opt = KFACOptimizer([net], lr=0.1, kl_clip=1e6, momentum=0.0, update_freq=10)
    x = th.randn(32, 4)

    def gradients() -> None:
        opt.zero_grad()
        with opt.record_statistics():
            out = net(x)
            (-th.distributions.Normal(out, 1.0).log_prob(th.randn_like(out))).sum(dim=1).mean().backward()

    eigh, calls = th.linalg.eigh, []

    def failing_on_the_second_layer(matrix, *args, **kwargs):
        calls.append(matrix.shape)
        if len(calls) == 3:  # (A and G of the first layer, then A of the second)
            raise th.linalg.LinAlgError("did not converge")
        return eigh(matrix, *args, **kwargs)

    gradients()
    monkeypatch.setattr(th.linalg, "eigh", failing_on_the_second_layer)
    with pytest.warns(UserWarning, match="eigen-decomposition"):
        opt.step()
    assert opt.last_fallback and opt.param_groups[0]["kfac_steps"] % 10 != 0  # (no update due by the schedule)
    gradients()
    opt.step()
    assert not opt.last_fallback and len(calls) == 3 + 4


def test_non_finite_gradient_never_reaches_the_parameters():
    layer, opt, _ = setup_layer()
    layer.weight.grad[0, 0] = float("inf")
    before = [p.detach().clone() for p in layer.parameters()]
    with pytest.warns(UserWarning, match="skipped"):
        opt.step()
    assert opt.last_skipped
    for p, b in zip(layer.parameters(), before, strict=True):
        th.testing.assert_close(p.detach(), b)


def test_state_dict_round_trip():
    layer, opt, x = setup_layer(momentum=0.9)
    opt.step()
    other_layer = nn.Linear(4, 3)
    other_layer.load_state_dict(layer.state_dict())
    other = KFACOptimizer([other_layer], lr=0.1, damping=1e-2, kl_clip=1e6, momentum=0.9, stat_decay=0.0)
    other.load_state_dict(copy.deepcopy(opt.state_dict()))  # as after a save: no shared tensors
    for name in ("A", "G", "QA", "dA", "QG", "dG", "momentum_buffer"):
        th.testing.assert_close(other.state[other_layer.weight][name], opt.state[layer.weight][name])
    assert other.param_groups[0]["kfac_steps"] == 1
    for model, optimizer in ((layer, opt), (other_layer, other)):
        optimizer.zero_grad()
        (model(x).sum(dim=1) ** 2).mean().backward()
        optimizer.step()
    th.testing.assert_close(other_layer.weight, layer.weight)


def test_bad_settings():
    layer = nn.Linear(2, 2)
    for kwargs, message in (
        (dict(lr=0.0), "K-FAC lr must be > 0"),
        (dict(damping=-1.0), "K-FAC damping must be > 0"),
        (dict(kl_clip=0.0), "K-FAC kl_clip must be > 0"),
        (dict(stat_decay=1.0), r"K-FAC stat_decay must be in \[0, 1\)"),
        (dict(momentum=1.5), r"K-FAC momentum must be in \[0, 1\)"),
        (dict(update_freq=0), "K-FAC update_freq must be an integer >= 1"),
    ):
        with pytest.raises(ValueError, match=message):
            KFACOptimizer([layer], **kwargs)
    with pytest.raises(ValueError, match="closure"):
        KFACOptimizer([layer]).step(lambda: 0.0)


def test_a_lower_learning_rate_shrinks_a_clipped_step_in_proportion():
    """The KL clip is set at the initial step size: halving lr (an SB3 schedule) halves a clipped step."""
    moves = []
    for factor in (1.0, 0.5):
        th.manual_seed(0)
        layer, opt, x = setup_layer(kl_clip=1e-6, momentum=0.0, lr=0.1)
        opt.param_groups[0]["lr"] = 0.1 * factor  # what update_learning_rate does
        before = layer.weight.detach().clone()
        opt.zero_grad()
        with opt.record_statistics():
            layer(x).sum().backward()
        opt.zero_grad()
        layer(x).square().sum().backward()
        opt.step()
        assert opt.last_step_scale < 1  # the clip is active
        moves.append(layer.weight.detach() - before)
    th.testing.assert_close(moves[1], 0.5 * moves[0])


# ---------------------------------------------------------------------------------------------
# kl_clip_estimate="exact": the clip's quadratic form d^T F d from a Fisher-vector product
# ---------------------------------------------------------------------------------------------


def _categorical_policy(seed: int) -> tuple[nn.Sequential, th.Tensor]:
    th.manual_seed(seed)
    policy = nn.Sequential(nn.Linear(4, 8), nn.Tanh(), nn.Linear(8, 3)).double()
    return policy, th.randn(64, 4, dtype=th.float64)


def _mean_kl(policy: nn.Module, states: th.Tensor, reference: th.Tensor) -> th.Tensor:
    """mean KL(softmax(reference) || softmax(policy(states)))."""
    log_p, log_q = th.log_softmax(reference, dim=1), th.log_softmax(policy(states), dim=1)
    return (log_p.exp() * (log_p - log_q)).sum(dim=1).mean()


def test_fisher_quadratic_form_is_the_second_order_kl_of_the_direction():
    policy, states = _categorical_policy(0)
    opt = KFACOptimizer([policy], lr=0.1, kl_clip_estimate="exact")
    opt.kl_closure = lambda: _mean_kl(policy, states, policy(states).detach())
    generator = th.Generator().manual_seed(1)
    directions = {p: th.randn(p.shape, generator=generator, dtype=th.float64) for p in policy.parameters()}
    quadratic = opt.fisher_quadratic_form(directions)
    # reference: KL(pi_theta || pi_{theta + eps d}) = eps^2 / 2 * d^T F d + O(eps^3), by finite differences
    reference_logits = policy(states).detach()
    eps = 1e-4
    moved, _ = _categorical_policy(0)  # (a copy without the optimiser's hooks)
    moved.load_state_dict(policy.state_dict())
    with th.no_grad():
        for (_, p), d in zip(moved.named_parameters(), directions.values(), strict=True):
            p.add_(eps * d)
    finite_difference = 2 * float(_mean_kl(moved, states, reference_logits)) / eps**2
    assert quadratic > 0 and quadratic == pytest.approx(finite_difference, rel=1e-3)


def test_the_exact_clip_holds_the_steps_kl_at_the_target():
    # With momentum 0 a clipped step moves by lr * scale * d with lr^2 scale^2 d^T F d = kl_clip: its true KL is
    # about kl_clip / 2 (the second-order term), whatever the Kronecker-factored estimate would have said
    policy, states = _categorical_policy(2)
    actions = th.randint(0, 3, (64,), generator=th.Generator().manual_seed(3))
    opt = KFACOptimizer([policy], lr=0.5, kl_clip=1e-4, momentum=0.0, kl_clip_estimate="exact")
    opt.kl_closure = lambda: _mean_kl(policy, states, policy(states).detach())
    for _ in range(3):
        before = policy(states).detach()
        opt.zero_grad()
        with opt.record_statistics():
            logits = policy(states)
            sampled = th.distributions.Categorical(logits=logits).sample()
            (-th.distributions.Categorical(logits=logits).log_prob(sampled).mean()).backward()
        opt.zero_grad()
        advantages = th.linspace(-1.0, 1.0, 64, dtype=th.float64)
        (-(advantages * th.distributions.Categorical(logits=policy(states)).log_prob(actions)).mean()).backward()
        opt.step()
        assert opt.last_step_scale < 1.0  # the clip binds
        with th.no_grad():
            realised = float(_mean_kl(policy, states, before))
        assert realised == pytest.approx(1e-4 / 2, rel=0.2)


def test_the_exact_clip_needs_its_closure_and_a_known_estimate():
    policy, _ = _categorical_policy(0)
    with pytest.raises(ValueError, match="kl_clip_estimate"):
        KFACOptimizer([policy], kl_clip_estimate="trpo")
    opt = KFACOptimizer([policy], kl_clip_estimate="exact")
    with pytest.raises(RuntimeError, match="kl_closure"):
        opt.fisher_quadratic_form({p: th.zeros_like(p) for p in policy.parameters()})
