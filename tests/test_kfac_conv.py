"""K-FAC for convolution layers (Kronecker factors for convolutions, Grosse & Martens 2016) against slow
references: the factors from an explicit loop over input patches and per-sample gradients, the exact dense
Fisher where the approximation is exact (one sample, one output position; and many positions whose gradients
are independent, up to sampling noise), and the step against a dense solve."""

import pytest
import torch as th
from test_kfac import dense_natural_gradient
from torch import nn

from sb3_trpo_replay.kfac import KFACOptimizer


def gaussian_nll(out: th.Tensor, target: th.Tensor) -> th.Tensor:
    """A per-sample loss: -log N(target | out, 1) summed over everything but the batch."""
    return 0.5 * (out - target).square().flatten(start_dim=1).sum(dim=1)


def record(conv: nn.Conv2d, x: th.Tensor, target: th.Tensor) -> KFACOptimizer:
    opt = KFACOptimizer([conv], lr=0.1, damping=1e-2, kl_clip=1e6, momentum=0.0, stat_decay=0.0, precondition_conv=True)
    with opt.record_statistics():
        gaussian_nll(conv(x), target).mean().backward()  # a mean over the batch, as TRPOReplay's Fisher loss
    return opt


def reference_factors(conv: nn.Conv2d, x: th.Tensor, target: th.Tensor) -> tuple[th.Tensor, th.Tensor]:
    """A = mean over samples and positions of [patch, 1][patch, 1]^T; G = mean over samples of the sum over
    positions of g g^T, g the per-sample gradient of the loss w.r.t. the output at that position."""
    n, c_in, _, _ = x.shape
    (kh, kw), (sh, sw), (ph, pw) = conv.kernel_size, conv.stride, conv.padding
    padded = th.nn.functional.pad(x, (pw, pw, ph, ph))
    a_sum, g_sum, rows = 0.0, 0.0, 0
    for sample in range(n):
        out = conv(x[sample : sample + 1])
        out.retain_grad()
        gaussian_nll(out, target[sample : sample + 1]).sum().backward()
        grad = out.grad[0]  # (out_channels, H, W): the per-sample gradient
        for i in range(out.shape[2]):
            for j in range(out.shape[3]):
                patch = [
                    padded[sample, c, i * sh + di, j * sw + dj] for c in range(c_in) for di in range(kh) for dj in range(kw)
                ]
                a = th.stack([*patch, th.tensor(1.0)]).double()
                g = grad[:, i, j].double()
                a_sum = a_sum + th.outer(a, a)
                g_sum = g_sum + th.outer(g, g)
                rows += 1
    conv.zero_grad()
    return a_sum / rows, g_sum / n


@pytest.mark.parametrize("stride, padding", [(1, 0), (2, 1)])
def test_conv_factors_equal_the_loop_over_patches(stride, padding):
    th.manual_seed(0)
    conv = nn.Conv2d(2, 3, kernel_size=(2, 3), stride=stride, padding=padding).double()
    x = th.randn(4, 2, 5, 6, dtype=th.float64)
    target = th.randn_like(conv(x))
    opt = record(conv, x, target)
    a, g = reference_factors(conv, x, target)
    state = opt.state[conv.weight]
    th.testing.assert_close(state["A"], a)
    th.testing.assert_close(state["G"], g)


def test_conv_kfac_is_the_exact_fisher_for_one_sample_at_one_position():
    """A kernel as large as the input has one output position; with one sample, A kron G is the dense Fisher."""
    th.manual_seed(1)
    conv = nn.Conv2d(2, 3, kernel_size=3).double()
    x = th.randn(1, 2, 3, 3, dtype=th.float64)
    target = th.randn(1, 3, 1, 1, dtype=th.float64)
    opt = record(conv, x, target)
    conv.zero_grad()
    gaussian_nll(conv(x), target).sum().backward()
    grad = th.cat([conv.weight.grad.reshape(3, -1), conv.bias.grad[:, None]], dim=1)  # (out, in * kh * kw + 1)
    vec = grad.T.reshape(-1)  # columns stacked, the ordering of kron(A, G)
    dense_fisher = th.outer(vec, vec)
    state = opt.state[conv.weight]
    th.testing.assert_close(th.kron(state["A"], state["G"]), dense_fisher)


def test_conv_step_equals_the_dense_solve():
    th.manual_seed(2)
    conv = nn.Conv2d(2, 2, kernel_size=2, stride=1, padding=1)
    x = th.randn(6, 2, 4, 4)
    target = th.randn_like(conv(x))
    opt = record(conv, x, target)
    opt.zero_grad()
    (conv(x).square().mean()).backward()
    state = opt.state[conv.weight]
    grad = th.cat([conv.weight.grad.reshape(2, -1), conv.bias.grad[:, None]], dim=1).double()
    expected = dense_natural_gradient(state["A"].double(), state["G"].double(), grad, 1e-2)
    before = th.cat([conv.weight.reshape(2, -1), conv.bias[:, None]], dim=1).detach().clone()
    opt.step()
    after = th.cat([conv.weight.reshape(2, -1), conv.bias[:, None]], dim=1).detach()
    assert opt.last_step_scale == 1.0 and not opt.last_fallback
    th.testing.assert_close((before - after).double() / 0.1, expected, rtol=1e-4, atol=1e-5)


def test_unsupported_layers_get_the_plain_gradient():
    grouped = nn.Conv2d(2, 2, kernel_size=2, groups=2)
    circular = nn.Conv2d(2, 2, kernel_size=2, padding=1, padding_mode="circular")
    norm = nn.LayerNorm(2)
    opt = KFACOptimizer([grouped, circular, norm], lr=0.1, kl_clip=1e6, momentum=0.0, precondition_conv=True)
    assert opt.layers == []
    model = nn.Sequential(nn.Conv2d(1, 2, kernel_size=2), grouped)
    assert KFACOptimizer([model], lr=0.1, precondition_conv=False).layers == []  # (then no convolution at all)
    opt = KFACOptimizer([model], lr=0.1, kl_clip=1e6, momentum=0.0, stat_decay=0.0)  # (by default: supported ones)
    assert opt.layers == [model[0]]
    x = th.randn(3, 1, 4, 4)
    with opt.record_statistics():
        model(x).square().mean().backward()
    opt.zero_grad()
    model(x).square().mean().backward()
    plain = grouped.weight.grad.clone()
    before = grouped.weight.detach().clone()
    opt.step()
    th.testing.assert_close(before - grouped.weight.detach(), 0.1 * plain)


def test_conv_kfac_is_the_exact_fisher_with_many_positions_when_their_gradients_are_independent():
    """
    Several output positions per image, the model's own Fisher (targets sampled from the Gaussian output): the
    gradients at different positions are independent, so the dense Fisher E[vec(dW) vec(dW)^T] is A kron G (Grosse &
    Martens' KFC assumption holds) up to sampling noise. A G averaged over positions instead of summed would be
    off by the number of positions (12 here).
    """
    th.manual_seed(3)
    conv = nn.Conv2d(2, 2, kernel_size=2, stride=1).double()
    n = 4000
    x = th.randn(n, 2, 4, 5, dtype=th.float64)
    with th.no_grad():
        target = conv(x) + th.randn(n, 2, 3, 4, dtype=th.float64)  # 12 output positions
    opt = record(conv, x, target)
    state = opt.state[conv.weight]
    kfc = th.kron(state["A"], state["G"])
    # per-sample gradients of the per-sample loss: dW_n = sum_t g_t [a_t, 1]^T, g_t = out_t - target_t
    with th.no_grad():
        g = (conv(x) - target).flatten(start_dim=2)  # (n, out, positions)
        patches = th.nn.functional.unfold(x, kernel_size=2)  # (n, in * kh * kw, positions)
        patches = th.cat([patches, th.ones(n, 1, patches.shape[2], dtype=th.float64)], dim=1)
        per_sample = g @ patches.transpose(1, 2)  # (n, out, in * kh * kw + 1)
        vec = per_sample.transpose(1, 2).reshape(n, -1)  # columns stacked, the ordering of kron(A, G)
        dense = vec.T @ vec / n
    error = float(th.linalg.norm(kfc - dense) / th.linalg.norm(dense))
    assert error < 0.1, error
