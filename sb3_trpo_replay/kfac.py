"""
Kronecker-factored approximate curvature (K-FAC, Martens & Grosse 2015) as used by ACKTR (Wu et al. 2017).

For a linear layer ``s = W a + b`` the Fisher block of ``[W, b]`` is approximated by ``A kron G`` with
``A = E[a a^T]`` (inputs with a homogeneous 1 for the bias) and ``G = E[g g^T]`` (gradients of the
log-likelihood w.r.t. the pre-activations ``s``). With the eigen-decompositions ``A = Q_A diag(d_A) Q_A^T``
and ``G = Q_G diag(d_G) Q_G^T``,

    (A kron G + damping I)^-1 vec(X) = vec(Q_G [(Q_G^T X Q_A) / (d_G d_A^T + damping)] Q_A^T).

For a convolution ``nn.Conv2d`` (Grosse & Martens 2016, "A Kronecker-factored approximate Fisher matrix for
convolution layers", as ACKTR uses it), ``a`` is an input patch (``F.unfold``, with the homogeneous 1 for the
bias) and ``g`` the gradient at one output position: ``A`` is averaged over samples and positions, ``G`` summed
over positions and averaged over samples (spatial homogeneity and uncorrelated positions make the Fisher
``A kron G`` again), and the weight is handled as the matrix ``(out, in * kh * kw)``.

Parameters outside these layers (a state-independent std, a LayerNorm, a grouped convolution) use the plain
gradient.
The direction is rescaled so that ``lr0^2 * g^T F^-1 g <= kl_clip``, ``lr0`` the step size the optimiser was
built with (so a schedule that lowers ``lr`` shrinks clipped steps too, in proportion), and applied with momentum in OpenAI
Baselines' convention (``tf.train.MomentumOptimizer(lr * (1 - momentum), momentum)``): the parameters move by
``lr * (1 - momentum) * buf`` with ``buf = momentum * buf + direction``, so a steady direction moves them by
``lr * direction`` per step and the KL clip bounds the steady-state step, as in ACKTR, whose settings the
paper took.
"""

import warnings
from collections.abc import Callable, Iterable, Iterator
from contextlib import contextmanager
from typing import Any, TypeGuard

import torch as th
from torch import nn
from torch.nn import functional as F

KFAC_DEFAULTS: dict[str, float] = dict(damping=1e-2, stat_decay=0.99, kl_clip=0.03, momentum=0.9, update_freq=2)
#: How the KL clip estimates a direction ``d``'s KL: ACKTR's ``g^T d`` (``F^-1`` the Kronecker-factored Fisher),
#: or the exact quadratic form ``d^T F d`` of the mean KL's Fisher (a Fisher-vector product, as TRPO computes it)
KL_CLIP_ESTIMATES = ("kfac", "exact")


def kfac_direction(
    weight_grad: th.Tensor,
    bias_grad: th.Tensor | None,
    eigen: tuple[th.Tensor, th.Tensor, th.Tensor, th.Tensor],
    damping: float,
) -> tuple[th.Tensor, th.Tensor | None]:
    """
    ``(A kron G + damping I)^-1 g`` for one linear layer, from the eigen-decompositions of its factors.

    :param weight_grad: Gradient of the weight, shape ``(out, in)``
    :param bias_grad: Gradient of the bias, shape ``(out,)``, or ``None`` for a layer without bias
    :param eigen: ``(Q_A, d_A, Q_G, d_G)``
    :param damping: Tikhonov damping added to every eigenvalue of ``A kron G``
    :return: The preconditioned weight and bias gradients
    """
    q_a, d_a, q_g, d_g = eigen
    grad = weight_grad if bias_grad is None else th.cat([weight_grad, bias_grad[:, None]], dim=1)
    inner = q_g.T @ grad @ q_a
    inner = inner / (d_g[:, None] * d_a[None, :] + damping)
    direction = q_g @ inner @ q_a.T
    if bias_grad is None:
        return direction, None
    return direction[:, :-1], direction[:, -1]


def _is_kfac_layer(module: nn.Module) -> TypeGuard[nn.Linear | nn.Conv2d]:
    """``nn.Linear``, or an ``nn.Conv2d`` whose patches ``F.unfold`` reproduces (zero padding, one group)."""
    if isinstance(module, nn.Linear):
        return True
    return (
        isinstance(module, nn.Conv2d)
        and module.groups == 1
        and module.padding_mode == "zeros"
        and not isinstance(module.padding, str)
    )


class KFACOptimizer(th.optim.Optimizer):
    """
    K-FAC natural-gradient optimiser with ACKTR's KL clipping and momentum.

    Statistics are recorded only inside :meth:`record_statistics`: run there a forward pass and the backward
    pass of a loss whose gradient samples the model's own Fisher (``-log pi(a ~ pi | s)``); then compute the
    real loss's gradient outside it and call :meth:`step`.

    If a Kronecker factor is not finite or an eigen-decomposition fails, that step uses the plain gradient and
    a warning is issued; a step whose direction is not finite is skipped, so parameters never become NaN.

    :param modules: The modules to optimise; their ``nn.Linear`` and ``nn.Conv2d`` layers are preconditioned
    :param lr: Step size (paper: PL_STEP_SIZE)
    :param damping: Tikhonov damping (epsilon)
    :param stat_decay: Decay of the running Kronecker factors
    :param kl_clip: Bound on ``lr0^2 * g^T F^-1 g``, ``lr0`` = ``lr`` at construction (0.03, the value the
        tuning chose for TRPOReplay; the paper's and ACKTR's 0.01)
    :param momentum: Momentum of the (clipped) natural-gradient step (Baselines' convention, see the module)
    :param update_freq: Recompute the eigen-decompositions every ``update_freq`` steps
    :param eigen_eps: Eigenvalues below it are set to zero (then only the damping remains)
    :param precondition_conv: Precondition ``nn.Conv2d`` layers too (the default after 0.2.0, chosen by the
        MinAtar screen of docs/benchmarks/pixels_screen.md; ``False``: the convolutions get the plain gradient, as
        until 0.2.0)
    :param kl_clip_estimate: ``"kfac"`` (ACKTR's: the clip bounds ``lr0^2 g^T d``, which trusts the
        Kronecker-factored Fisher) or ``"exact"``: it bounds ``lr0^2 d^T F d``, ``F`` the Fisher of the mean KL over
        the states that :attr:`kl_closure` evaluates (one forward and two backward passes per step; the caller
        sets :attr:`kl_closure` to a function returning ``mean KL(pi_theta_detached || pi_theta)``)
    """

    def __init__(
        self,
        modules: Iterable[nn.Module],
        lr: float = 1e-2,
        damping: float = KFAC_DEFAULTS["damping"],
        stat_decay: float = KFAC_DEFAULTS["stat_decay"],
        kl_clip: float = KFAC_DEFAULTS["kl_clip"],
        momentum: float = KFAC_DEFAULTS["momentum"],
        update_freq: int = int(KFAC_DEFAULTS["update_freq"]),
        eigen_eps: float = 1e-6,
        precondition_conv: bool = True,
        kl_clip_estimate: str = "kfac",
    ):
        modules = list(modules)
        if kl_clip_estimate not in KL_CLIP_ESTIMATES:
            raise ValueError(f"K-FAC kl_clip_estimate must be one of {KL_CLIP_ESTIMATES}, got {kl_clip_estimate!r}")
        for name, value in dict(lr=lr, damping=damping, kl_clip=kl_clip).items():
            if not value > 0:
                raise ValueError(f"K-FAC {name} must be > 0, got {value}")
        if not 0 <= stat_decay < 1:
            raise ValueError(f"K-FAC stat_decay must be in [0, 1), got {stat_decay}")
        if not 0 <= momentum < 1:
            raise ValueError(f"K-FAC momentum must be in [0, 1), got {momentum}")
        if int(update_freq) != update_freq or update_freq < 1:
            raise ValueError(f"K-FAC update_freq must be an integer >= 1, got {update_freq}")
        params: list[nn.Parameter] = []
        for module in modules:
            params.extend(param for param in module.parameters() if all(param is not p for p in params))
        defaults = dict(
            lr=lr,
            damping=damping,
            stat_decay=stat_decay,
            kl_clip=kl_clip,
            momentum=momentum,
            update_freq=int(update_freq),
            eigen_eps=eigen_eps,
            kfac_steps=0,
            initial_lr=lr,
        )
        super().__init__(params, defaults)
        self.layers: list[nn.Linear | nn.Conv2d] = []
        for module in modules:
            self.layers.extend(
                m
                for m in module.modules()
                if _is_kfac_layer(m) and (precondition_conv or not isinstance(m, nn.Conv2d)) and m not in self.layers
            )
        self._recording = False
        self._inputs: dict[nn.Module, list[th.Tensor]] = {}
        self._grads: dict[nn.Module, list[th.Tensor]] = {}
        self._n_samples: dict[nn.Module, int] = {}
        for layer in self.layers:
            layer.register_forward_hook(self._forward_hook)
        #: Rescaling factor of the last step (1 when the KL clip was not active), for logging
        self.last_step_scale = 1.0
        #: Whether the last step fell back to the plain gradient
        self.last_fallback = False
        #: Whether the last step was skipped because its direction was not finite
        self.last_skipped = False
        self.kl_clip_estimate = kl_clip_estimate
        #: With ``kl_clip_estimate="exact"``: a function returning the mean KL of the policy (at the current
        #: parameters) from a detached copy of itself, over the states of the update (its Hessian is the Fisher)
        self.kl_closure: Callable[[], th.Tensor] | None = None

    # --- statistics ---

    def _forward_hook(self, module: nn.Module, inputs: tuple[th.Tensor, ...], output: th.Tensor) -> None:
        if not self._recording or not output.requires_grad:
            return
        if isinstance(module, nn.Conv2d):
            # input patches, one row per (sample, output position)
            patches = F.unfold(
                inputs[0].detach(),
                module.kernel_size,
                dilation=module.dilation,
                padding=module.padding,  # type: ignore[arg-type]
                stride=module.stride,
            )
            self._inputs.setdefault(module, []).append(patches.transpose(1, 2).reshape(-1, patches.shape[1]))
            self._n_samples[module] = self._n_samples.get(module, 0) + inputs[0].shape[0]
        else:
            assert isinstance(module, nn.Linear)
            self._inputs.setdefault(module, []).append(inputs[0].detach().reshape(-1, module.in_features))

        def save_grad(grad: th.Tensor) -> None:
            if self._recording:
                if isinstance(module, nn.Conv2d):  # (N, out, H, W) -> one row per (sample, position)
                    grad = grad.permute(0, 2, 3, 1)
                self._grads.setdefault(module, []).append(grad.detach().reshape(-1, grad.shape[-1]))

        output.register_hook(save_grad)

    @contextmanager
    def record_statistics(self) -> Iterator[None]:
        """Record layer inputs (forward) and pre-activation gradients (backward), then update the factors."""
        self._inputs, self._grads, self._n_samples = {}, {}, {}
        self._recording = True
        try:
            yield
        finally:
            self._recording = False
        self._update_factors()
        self._inputs, self._grads, self._n_samples = {}, {}, {}

    def sample_fisher(self, distribution_fn: Callable[[], Any]) -> Any:
        """
        Update the Kronecker factors with the model's own Fisher, ``-log pi(a'|s)`` for actions ``a'`` sampled from
        the current policy (never the stored ones: replayed actions come from older policies), and return the
        distribution of ``distribution_fn()``, its graph kept for the loss (the gradients are zeroed).
        """
        with self.record_statistics():
            distribution = distribution_fn()
            sampled_actions = distribution.sample().detach()
            fisher_loss = -distribution.log_prob(sampled_actions).mean()
            fisher_loss.backward(retain_graph=True)
        self.zero_grad()
        return distribution

    def _update_factors(self) -> None:
        group = self.param_groups[0]
        for layer in self.layers:
            if layer not in self._inputs or layer not in self._grads:
                continue
            a = th.cat(self._inputs[layer])
            g = th.cat(self._grads[layer])
            n_rows = a.shape[0]
            if layer.bias is not None:
                a = th.cat([a, a.new_ones(n_rows, 1)], dim=1)
            if isinstance(layer, nn.Conv2d):
                # A: mean over samples and positions; G: sum over positions, mean over samples, of the per-sample
                # gradients (the loss is a mean over the batch: they are n_samples times the recorded ones)
                n_samples = self._n_samples[layer]
                g = g * n_samples
                a_batch = a.T @ a / n_rows
                g_batch = g.T @ g / n_samples
            else:
                # The loss is a mean over the batch: per-sample gradients are n_samples times the recorded ones.
                g = g * g.shape[0]
                a_batch = a.T @ a / n_rows
                g_batch = g.T @ g / g.shape[0]
            state = self.state[layer.weight]
            for name, batch in (("A", a_batch), ("G", g_batch)):
                if not th.isfinite(batch).all():
                    warnings.warn(f"K-FAC: non-finite {name} statistics in {layer}; this update of them is skipped")
                    continue
                old = state.get(name)
                if old is None or not th.isfinite(old).all():
                    state[name] = batch.clone()
                else:
                    old.mul_(group["stat_decay"]).add_(batch, alpha=1.0 - group["stat_decay"])

    def _update_eigen(self) -> bool:
        """Eigen-decompose every layer's factors; ``False`` (and warn) if any factor or decomposition fails."""
        eps = self.param_groups[0]["eigen_eps"]
        for layer in self.layers:
            state = self.state[layer.weight]
            decompositions = {}
            for name in ("A", "G"):
                factor = state.get(name)
                if factor is None:
                    warnings.warn(
                        f"K-FAC: no statistics recorded yet for {layer}; plain gradient this step "
                        "(run a forward and backward pass inside record_statistics() before step())"
                    )
                    return False
                if not th.isfinite(factor).all():
                    warnings.warn(f"K-FAC: Kronecker factor {name} of {layer} is not finite; plain gradient this step")
                    return False
                try:
                    eigvals, eigvecs = th.linalg.eigh(factor.double())
                except (th.linalg.LinAlgError, RuntimeError) as error:
                    warnings.warn(
                        f"K-FAC: eigen-decomposition of {name} of {layer} failed ({error}); plain gradient this step"
                    )
                    return False
                eigvals = eigvals * (eigvals > eps)
                decompositions[name] = (eigvecs.to(factor.dtype), eigvals.to(factor.dtype))
            state["QA"], state["dA"] = decompositions["A"]
            state["QG"], state["dG"] = decompositions["G"]
        return True

    def _factors_finite(self) -> bool:
        for layer in self.layers:
            state = self.state[layer.weight]
            for name in ("A", "G", "QA", "dA", "QG", "dG"):
                if name not in state:
                    return False
                if not th.isfinite(state[name]).all():
                    warnings.warn(f"K-FAC: factor {name} of {layer} is not finite; plain gradient this step")
                    return False
        return True

    # --- step ---

    def preconditioned_gradients(self) -> tuple[dict[nn.Parameter, th.Tensor], bool]:
        """The natural-gradient direction of every parameter with a gradient, and whether it fell back."""
        group = self.param_groups[0]
        directions = {param: param.grad.detach().clone() for param in group["params"] if param.grad is not None}
        ok = True
        undecomposed = any("QA" not in self.state[layer.weight] for layer in self.layers)  # (none yet, or one failed)
        if group["kfac_steps"] % group["update_freq"] == 0 or undecomposed:
            ok = self._update_eigen()
        ok = ok and self._factors_finite()
        if not ok:
            return directions, True
        for layer in self.layers:
            if layer.weight.grad is None:
                continue
            state = self.state[layer.weight]
            bias_grad = None if layer.bias is None or layer.bias.grad is None else layer.bias.grad
            weight_dir, bias_dir = kfac_direction(
                layer.weight.grad.reshape(layer.weight.shape[0], -1),
                bias_grad,
                (state["QA"], state["dA"], state["QG"], state["dG"]),
                group["damping"],
            )
            directions[layer.weight] = weight_dir.reshape(layer.weight.shape)
            if bias_dir is not None and layer.bias is not None:
                directions[layer.bias] = bias_dir
        return directions, False

    def fisher_quadratic_form(self, directions: dict[nn.Parameter, th.Tensor]) -> float:
        """``d^T F d`` of the mean KL that :attr:`kl_closure` returns, by a Fisher-vector product (double backward)."""
        if self.kl_closure is None:
            raise RuntimeError('kl_clip_estimate="exact" needs kl_closure, a function returning the mean KL')
        params = list(directions)
        with th.enable_grad():
            kl = self.kl_closure()
            grads = th.autograd.grad(kl, params, create_graph=True, allow_unused=True)
            pairs = [(g, directions[p]) for g, p in zip(grads, params, strict=True) if g is not None]
            if not pairs:
                return 0.0
            grad_dot = sum((g * d).sum() for g, d in pairs)
            used = [p for g, p in zip(grads, params, strict=True) if g is not None]
            fvp = th.autograd.grad(grad_dot, used, allow_unused=True)  # type: ignore[arg-type]
        return float(sum(float((f * directions[p]).sum()) for f, p in zip(fvp, used, strict=True) if f is not None))

    @th.no_grad()
    def step(self, closure: Any = None) -> None:  # type: ignore[override]
        """One clipped natural-gradient step with momentum on the gradients in ``.grad``."""
        if closure is not None:
            raise ValueError("KFACOptimizer.step() takes no closure")
        group = self.param_groups[0]
        if not self.layers:
            directions = {param: param.grad.clone() for param in group["params"] if param.grad is not None}
            fallback = False
        else:
            directions, fallback = self.preconditioned_gradients()
        group["kfac_steps"] += 1
        lr = group["lr"]
        if self.kl_clip_estimate == "exact":
            vg = self.fisher_quadratic_form(directions)
        else:
            vg = sum(float((direction * param.grad).sum()) for param, direction in directions.items())  # type: ignore[operator]
        # The clip is set at the initial step size: a schedule of lr then scales every step, clipped or not
        # (state saved before this key existed: the current lr, as then).
        vg *= group.get("initial_lr", lr) ** 2
        scale = min(1.0, (group["kl_clip"] / vg) ** 0.5) if vg > 0 else 1.0
        finite = vg == vg and all(bool(th.isfinite(d).all()) for d in directions.values())
        self.last_fallback, self.last_skipped, self.last_step_scale = fallback, not finite, scale
        if not finite:
            warnings.warn("K-FAC: non-finite step direction; the step is skipped and the parameters are unchanged")
            return
        for param, direction in directions.items():
            state = self.state[param]
            buf = state.get("momentum_buffer")
            if buf is None:
                buf = state["momentum_buffer"] = direction.mul(scale)
            else:
                buf.mul_(group["momentum"]).add_(direction, alpha=scale)
            param.add_(buf, alpha=-lr * (1.0 - group["momentum"]))
