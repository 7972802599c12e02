"""QMIX's monotonic mixing network (Rashid et al. 2018, "QMIX: Monotonic Value Function
Factorisation for Deep Multi-Agent Reinforcement Learning", ICML).

``Q_tot(Q_1 … Q_n, s) = w_2(s) · ELU(Σ_i Q_i w_1(s)_i + b_1(s)) + V(s)``: hypernetworks on the
global state give the weights ``w_1`` (``n × embed``) and ``w_2`` (``embed``), made non-negative
by an absolute value so that ``∂Q_tot / ∂Q_i ≥ 0`` (the greedy joint action is every agent's
greedy action), the bias ``b_1(s)`` (one linear layer) and the state value ``V(s)`` (two layers)
unconstrained. Sizes are PyMARL's QMIX defaults (``oxwhirl/pymarl``, ``src/config/algs/qmix.yaml``):
``mixing_embed_dim`` 32, ``hypernet_layers`` 2 with ``hypernet_embed`` 64.
"""

from __future__ import annotations

import torch
from torch import nn
from torch.nn import functional as F


class QMixer(nn.Module):
    """The mixing network: ``forward(q (B, agents), state (B, state_dim)) -> (B,)``."""

    def __init__(self, n_agents: int, state_dim: int, embed: int = 32, hypernet_embed: int = 64):
        super().__init__()
        self.n_agents, self.embed = n_agents, embed
        self.hyper_w1 = nn.Sequential(nn.Linear(state_dim, hypernet_embed), nn.ReLU(),
                                      nn.Linear(hypernet_embed, n_agents * embed))
        self.hyper_w2 = nn.Sequential(nn.Linear(state_dim, hypernet_embed), nn.ReLU(), nn.Linear(hypernet_embed, embed))
        self.hyper_b1 = nn.Linear(state_dim, embed)
        self.value = nn.Sequential(nn.Linear(state_dim, embed), nn.ReLU(), nn.Linear(embed, 1))

    def forward(self, q: torch.Tensor, state: torch.Tensor) -> torch.Tensor:
        batch = q.shape[0]
        w1 = self.hyper_w1(state).abs().view(batch, self.n_agents, self.embed)
        hidden = F.elu(torch.bmm(q.unsqueeze(1), w1).squeeze(1) + self.hyper_b1(state))  # (B, embed)
        w2 = self.hyper_w2(state).abs()  # (B, embed)
        return (hidden * w2).sum(-1) + self.value(state).squeeze(-1)
