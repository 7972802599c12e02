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

ACTIVATIONS = {"relu": torch.relu, "tanh": torch.tanh, "identity": lambda x: x}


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


DEVICES = ("cpu", "cuda", "auto")


def resolve_device(name) -> torch.device:
    """``"cpu"``, ``"cuda"`` (``"cuda:1"``...) or ``"auto"`` (CUDA when available) as a device."""
    if isinstance(name, torch.device):
        return name
    text = str(name)
    if text == "auto":
        return torch.device("cuda" if torch.cuda.is_available() else "cpu")
    if text.split(":")[0] not in ("cpu", "cuda"):
        raise ValueError(f"Unknown device {text!r}; valid: {', '.join(DEVICES)} (or cuda:N)")
    if text.startswith("cuda") and not torch.cuda.is_available():
        raise ValueError(f"device {text!r}: no CUDA device is available here; use cpu or auto")
    return torch.device(text)


@torch.no_grad()
def polyak_update(target: nn.Module, source: nn.Module, tau: float) -> None:
    """``target <- (1 - tau) * target + tau * source``, parameter by parameter, in place."""
    if not 0.0 <= tau <= 1.0:
        raise ValueError(f"tau must be in [0, 1], got {tau}")
    targets, sources = list(target.parameters()), list(source.parameters())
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
