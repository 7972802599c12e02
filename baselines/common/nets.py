"""Batched per-agent networks and the small tensor helpers the off-policy learners share.

:class:`BatchedMLP` holds one MLP per agent (or per critic) as stacked weight tensors and
evaluates all of them with one ``torch.baddbmm`` per layer: input ``(n_members, batch, in)``,
output ``(n_members, batch, out)``. Each member is initialised like ``torch.nn.Linear`` and is
exactly the MLP it would be on its own, but ``n`` agents cost one kernel launch per layer instead
of ``n``. Heterogeneous agents are zero-padded to a common input size by the caller.
"""

from __future__ import annotations

import math

import torch
from torch import nn
from torch.nn import functional as F

ACTIVATIONS = {"relu": torch.relu, "tanh": torch.tanh, "leaky_relu": torch.nn.functional.leaky_relu,
               "identity": lambda x: x}


class BatchedLinear(nn.Module):
    """``n_members`` independent linear layers, applied to ``(n_members, batch, in_features)``."""

    def __init__(self, n_members: int, in_features: int, out_features: int):
        super().__init__()
        self.weight = nn.Parameter(torch.empty(n_members, in_features, out_features))
        self.bias = nn.Parameter(torch.empty(n_members, 1, out_features))
        # torch.nn.Linear's initialisation, per member: U(-1/sqrt(in), 1/sqrt(in)) for both.
        bound = 1.0 / math.sqrt(in_features)
        nn.init.uniform_(self.weight, -bound, bound)
        nn.init.uniform_(self.bias, -bound, bound)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return torch.baddbmm(self.bias, x, self.weight)


class BatchedMLP(nn.Module):
    """One MLP per member, all evaluated together; ``hidden`` sizes shared by the members."""

    def __init__(self, n_members: int, in_features: int, out_features: int, hidden=(64, 64),
                 activation: str = "relu", output_activation: str = "identity"):
        super().__init__()
        for name in (activation, output_activation):
            if name not in ACTIVATIONS:
                raise ValueError(f"Unknown activation {name!r}; valid: {', '.join(ACTIVATIONS)}")
        sizes = [in_features, *hidden, out_features]
        self.layers = nn.ModuleList(BatchedLinear(n_members, a, b) for a, b in zip(sizes[:-1], sizes[1:]))
        self.activation = ACTIVATIONS[activation]
        self.output_activation = ACTIVATIONS[output_activation]
        self.n_members = n_members

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        if x.dim() != 3 or x.shape[0] != self.n_members:
            raise ValueError(f"input must be (n_members={self.n_members}, batch, features), got {tuple(x.shape)}")
        for layer in self.layers[:-1]:
            x = self.activation(layer(x))
        return self.output_activation(self.layers[-1](x))


def _slope(activation: str, before: torch.Tensor, after: torch.Tensor) -> torch.Tensor:
    """The derivative of ``activation`` at ``before`` (``after`` its value there)."""
    if activation == "relu":
        return (before > 0).to(before.dtype)
    if activation == "tanh":
        return 1.0 - after * after
    if activation == "leaky_relu":
        return torch.ones_like(before).masked_fill_(before <= 0, 0.01)  # torch's default negative slope
    raise ValueError(f"no derivative for activation {activation!r}")


class AgentMLP(nn.Module):
    """One MLP per member with **its own parameters** (so that one agent can be stepped alone, as
    HAPPO's and HATRPO's sequential updates need), evaluated for all members at once by stacking
    their weights into one ``torch.baddbmm`` per layer.

    HARL's MLP (``harl/models/base/mlp.py``): an optional ``LayerNorm`` of the input
    (``use_feature_normalization``), then ``Linear -> activation -> LayerNorm`` per hidden layer,
    weights orthogonal with the activation's gain, biases zero; the output layer orthogonal with
    ``out_gain`` (0.01 for HARL's action means).

    ``forward(x)``: ``(n_members, batch, in) -> (n_members, batch, out)``;
    ``forward_member(i, x)``: member ``i`` alone, ``(batch, in) -> (batch, out)``.
    """

    def __init__(self, n_members: int, in_features: int, out_features: int, hidden=(128, 128),
                 activation: str = "relu", layer_norm: bool = True, input_norm: bool = True, out_gain: float = 1.0):
        super().__init__()
        if activation not in ACTIVATIONS or activation == "identity":
            raise ValueError(f"Unknown activation {activation!r}; valid: relu, tanh, leaky_relu")
        self.n_members, self.activation = n_members, ACTIVATIONS[activation]
        self.activation_name = activation
        self.layer_norm, self.input_norm = layer_norm, input_norm
        sizes = [in_features, *hidden, out_features]
        gain = nn.init.calculate_gain(activation)
        self.members = nn.ModuleList()
        for _ in range(n_members):
            member = nn.Module()
            member.linears = nn.ModuleList(nn.Linear(a, b) for a, b in zip(sizes[:-1], sizes[1:]))
            for k, linear in enumerate(member.linears):
                nn.init.orthogonal_(linear.weight, gain=out_gain if k == len(sizes) - 2 else gain)
                nn.init.zeros_(linear.bias)
            member.norms = nn.ModuleList(nn.LayerNorm(h) for h in hidden) if layer_norm else nn.ModuleList()
            member.input = nn.LayerNorm(in_features) if input_norm else nn.Identity()
            self.members.append(member)

    def forward_member(self, i: int, x: torch.Tensor) -> torch.Tensor:
        member = self.members[i]
        x = member.input(x)
        last = len(member.linears) - 1
        for k, linear in enumerate(member.linears):
            x = linear(x)
            if k < last:
                x = self.activation(x)
                if self.layer_norm:
                    x = member.norms[k](x)
        return x

    def _stack(self) -> tuple:
        """The members' parameters stacked on a leading member axis: ``(input norm, [(weight,
        bias, norm)] per layer)``, each norm a ``(weight, bias, eps)`` or ``None``."""
        members = self.members

        def norm(modules):
            weight = torch.stack([m.weight for m in modules]).unsqueeze(1)
            bias = torch.stack([m.bias for m in modules]).unsqueeze(1)
            return weight, bias, modules[0].eps

        first = norm([m.input for m in members]) if self.input_norm else None
        last = len(members[0].linears) - 1
        layers = []
        for k in range(last + 1):
            weight = torch.stack([m.linears[k].weight for m in members]).transpose(1, 2)
            bias = torch.stack([m.linears[k].bias for m in members]).unsqueeze(1)
            layers.append((weight, bias, norm([m.norms[k] for m in members]) if k < last and self.layer_norm else None))
        return first, layers

    def _stacked(self) -> tuple:
        """:meth:`_stack`, built anew where gradients flow, else kept until a parameter changes
        (an optimiser step, ``load_state_dict``, a move: each changes a version or an address), so
        that acting for all agents does not restack them at every env step."""
        if torch.is_grad_enabled():
            return self._stack()
        params = self.__dict__.get("_flat_params")
        if params is None:
            params = self.__dict__["_flat_params"] = list(self.parameters())
        key = tuple((p._version, p.data_ptr()) for p in params)
        cached = self.__dict__.get("_stack_cache")
        if cached is None or cached[0] != key:
            cached = self.__dict__["_stack_cache"] = (key, self._stack())
        return cached[1]

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        if x.dim() != 3 or x.shape[0] != self.n_members:
            raise ValueError(f"input must be (n_members={self.n_members}, batch, features), got {tuple(x.shape)}")
        first, layers = self._stacked()
        if first is not None:
            x = self._apply_norm(x, first)
        last = len(layers) - 1
        for k, (weight, bias, norm) in enumerate(layers):
            x = torch.baddbmm(bias, x, weight)
            if k < last:
                x = self.activation(x)
                if norm is not None:
                    x = self._apply_norm(x, norm)
        return x

    @staticmethod
    def _apply_norm(x: torch.Tensor, norm: tuple) -> torch.Tensor:
        weight, bias, eps = norm
        return torch.addcmul(bias, F.layer_norm(x, x.shape[-1:], eps=eps), weight)

    def member_parameters(self, i: int) -> list[nn.Parameter]:
        return list(self.members[i].parameters())

    def linearize_member(self, i: int, x: torch.Tensor):
        """Member ``i`` at ``x`` and at its current parameters ``θ⁰``: its output (``forward_member``'s,
        with its autograd graph) and ``jvp``, the output's Jacobian with respect to the member's
        parameters applied to tangents (a list in :meth:`member_parameters` order): ``J v``.

        The forward pass's intermediates (every layer's input, activation slope and normalised
        values) are kept, so each ``jvp`` is the tangent pass alone: two matrix products a
        hidden layer (``dx Wᵀ + x dWᵀ + db``), the activation's slope, and the ``LayerNorm``'s
        tangent ``γ ⊙ (dx − mean(dx) − x̂ mean(dx ⊙ x̂)) / s + x̂ ⊙ dγ + dβ`` (``x̂`` the normalised
        input, ``s`` its standard deviation). With one backward pass through the output's graph
        for ``Jᵀ u``, that gives HATRPO's Fisher-vector products ``Jᵀ M J v`` without a second
        derivative (:meth:`baselines.hatrpo.HATRPO.fisher_operator`). The parameters must not
        change while ``jvp`` is used.
        """
        member = self.members[i]
        position = {id(p): k for k, p in enumerate(member.parameters())}

        def normalised(norm, value):
            with torch.no_grad():
                var, mean = torch.var_mean(value, dim=-1, unbiased=False, keepdim=True)
                inverse = torch.rsqrt(var + norm.eps)
                return (value - mean) * inverse, inverse

        inputs, slopes, norms = [], [], []
        first = None
        if self.input_norm:
            first = normalised(member.input, x)[0]
        x = member.input(x)
        last = len(member.linears) - 1
        for k, linear in enumerate(member.linears):
            inputs.append(x.detach())
            x = linear(x)
            if k < last:
                h = x.detach()
                x = self.activation(x)
                slopes.append(_slope(self.activation_name, h, x.detach()))
                if self.layer_norm:
                    norms.append(normalised(member.norms[k], x))
                    x = member.norms[k](x)

        def jvp(tangents) -> torch.Tensor:
            def of(p):
                return tangents[position[id(p)]]

            dx = None  # the observations do not move
            if self.input_norm:
                dx = first * of(member.input.weight) + of(member.input.bias)
            for k, linear in enumerate(member.linears):
                dh = torch.addmm(of(linear.bias), inputs[k], of(linear.weight).T)
                if dx is not None:
                    dh = torch.addmm(dh, dx, linear.weight.detach().T)
                if k < last:
                    dh = dh * slopes[k]
                    if self.layer_norm:
                        norm, (xhat, inverse) = member.norms[k], norms[k]
                        centred = dh - dh.mean(-1, keepdim=True) - xhat * (dh * xhat).mean(-1, keepdim=True)
                        dh = norm.weight.detach() * centred * inverse + xhat * of(norm.weight) + of(norm.bias)
                dx = dh
            return dx

        return x, jvp


class BatchedInputNorm(nn.Module):
    """``torch.nn.BatchNorm1d(features, affine=False)`` for each of ``n_members``, applied to
    ``(n_members, batch, features)``: in training mode each member's batch is normalised by its own
    mean and (biased) variance and the running statistics are updated (momentum 0.1, unbiased
    variance, as BatchNorm1d); in eval mode the running statistics normalise. One
    ``F.batch_norm`` call over the members' features side by side (several times faster than a
    reduction over the middle axis)."""

    def __init__(self, n_members: int, features: int, momentum: float = 0.1, eps: float = 1e-5):
        super().__init__()
        self.momentum, self.eps = momentum, eps
        self.register_buffer("running_mean", torch.zeros(n_members * features))
        self.register_buffer("running_var", torch.ones(n_members * features))

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        n, batch, features = x.shape
        training = self.training and batch > 1
        flat = x.transpose(0, 1).reshape(batch, n * features)
        out = torch.nn.functional.batch_norm(flat, self.running_mean, self.running_var, training=training,
                                             momentum=self.momentum, eps=self.eps)
        return out.view(batch, n, features).transpose(0, 1)

    def normalise_part(self, x: torch.Tensor, start: int) -> torch.Tensor:
        """Features ``start:start + x.shape[-1]`` of every member normalised by the running
        statistics (eval mode's normalisation of part of the input)."""
        n, _, k = x.shape
        mean = self.running_mean.view(n, 1, -1)[..., start:start + k]
        var = self.running_var.view(n, 1, -1)[..., start:start + k]
        return (x - mean) * torch.rsqrt(var + self.eps)


def clip_grad_norm_per_member(parameters, max_norm: float, n_members: int) -> torch.Tensor:
    """Clip the gradient of each member of batched modules to ``max_norm`` on its own (what
    ``clip_grad_norm_`` does to one agent's network); every parameter's leading axis is the member
    axis. Returns the members' norms before clipping."""
    grads = [p.grad for p in parameters if p.grad is not None]
    squares = torch.stack([g.reshape(n_members, -1).square().sum(1) for g in grads]).sum(0)
    norms = squares.sqrt()
    scale = (max_norm / (norms + 1e-6)).clamp(max=1.0)
    for g in grads:
        g.mul_(scale.view(n_members, *([1] * (g.dim() - 1))))
    return norms


def adam(params, **kwargs) -> torch.optim.Adam:
    """torch's Adam, with its multi-tensor step (``foreach=True``) on every device.

    torch takes the multi-tensor step by default on CUDA only; on CPU its default is a Python loop
    over the parameters, about ten ops each. The multi-tensor step does the same arithmetic in a
    few list ops (``_foreach_lerp_``, ``_foreach_addcdiv_``...), its numbers bit for bit the
    loop's (``tests/test_offpolicy_common.py``; every learner's runs, ``benchmarks/
    learning_identity.py``), 1.4-1.7x faster for an agent network's six parameters on one core.
    ``foreach`` is a speed setting, not state: :meth:`Learner.load <baselines.common.learner.Learner.load>`
    keeps the one chosen here over a checkpoint's.
    """
    return torch.optim.Adam(params, foreach=True, **kwargs)


@torch.no_grad()
def polyak_update(target: nn.Module, source: nn.Module, tau: float) -> None:
    """``target <- (1 - tau) * target + tau * source``, parameter by parameter, in place."""
    if not 0.0 <= tau <= 1.0:
        raise ValueError(f"tau must be in [0, 1], got {tau}")
    targets, sources = list(target.parameters()), list(source.parameters())
    if not targets:
        return
    torch._foreach_mul_(targets, 1.0 - tau)
    torch._foreach_add_(targets, sources, alpha=tau)


def gumbel_softmax_st(logits: torch.Tensor, temperature: float = 1.0, generator=None) -> torch.Tensor:
    """Straight-through Gumbel-softmax over the last axis (Jang et al. 2017).

    The forward value is the one-hot of ``argmax(logits + Gumbel noise)``; the gradient is that of
    the relaxed ``softmax((logits + noise) / temperature)``. (The official MADDPG code feeds the
    relaxed sample itself to the critic; the straight-through hard sample is the variant of
    EPyMARL's MADDPG, Papoudakis et al. 2021.)
    """
    uniform = torch.rand(logits.shape, generator=generator, dtype=logits.dtype, device=logits.device)
    gumbel = -torch.log((-torch.log(uniform.clamp_min(1e-20))).clamp_min(1e-20))
    soft = torch.softmax((logits + gumbel) / temperature, dim=-1)
    hard = torch.nn.functional.one_hot(soft.argmax(dim=-1), logits.shape[-1]).to(soft.dtype)
    return hard - soft.detach() + soft
