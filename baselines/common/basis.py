"""Action bases for Q-functionals (Lobel et al. 2023) and Mixed Q-Functionals (Findik & Ahmadzadeh 2024).

A Q-functional maps a state to the coefficients of ``Q(s, ·)`` over a fixed basis of the action
space: ``Q(s, a) = Σ_k c_k(s) φ_k(a)``. The bases here are products of one-dimensional functions
over the action dimensions, with multi-indices ``α`` of total degree ``Σ α_j ≤ rank``:

* ``legendre``: ``φ_α(a) = Π_j P_{α_j}(a_j)`` with Legendre polynomials on [-1, 1] (the default
  of both papers' code),
* ``polynomial``: ``φ_α(a) = Π_j a_j^{α_j}``,
* ``fourier``: ``φ_α(a) = cos(π α · x)`` with ``x = (a + 1) / 2`` in [0, 1] (the Fourier basis of
  Konidaris et al. 2011).

Because ``Q(s, ·)`` is cheap to evaluate on many actions at once, the greedy action is the best of
``n`` uniformly sampled actions, scored against a precomputed basis table.
"""

from __future__ import annotations

import itertools

import numpy as np
import torch

from baselines.common.config import BASES


def multi_indices(action_dim: int, rank: int) -> np.ndarray:
    """All ``α`` in ``{0..rank}^action_dim`` with ``Σ α ≤ rank``, in a fixed (lexicographic) order."""
    if action_dim < 1 or rank < 0:
        raise ValueError(f"action_dim must be >= 1 and rank >= 0, got {action_dim}, {rank}")
    return np.array([a for a in itertools.product(range(rank + 1), repeat=action_dim) if sum(a) <= rank])


def _legendre_table(a: torch.Tensor, rank: int) -> torch.Tensor:
    """``P_0..P_rank`` at ``a`` (any shape) -> shape ``(*a.shape, rank + 1)`` (Bonnet's recursion)."""
    values = [torch.ones_like(a), a]
    for n in range(1, rank):
        values.append(((2 * n + 1) * a * values[n] - n * values[n - 1]) / (n + 1))
    return torch.stack(values[: rank + 1], dim=-1)


class ActionBasis:
    """Evaluate a basis at actions: ``(..., action_dim)`` -> ``(..., n_features)``."""

    def __init__(self, kind: str, action_dim: int, rank: int):
        if kind not in BASES:
            raise ValueError(f"Unknown basis {kind!r}; valid: {', '.join(BASES)}")
        self.kind, self.action_dim, self.rank = kind, action_dim, rank
        self.alpha = multi_indices(action_dim, rank)
        self.n_features = len(self.alpha)
        self._alpha = torch.as_tensor(self.alpha)

    def __call__(self, actions: torch.Tensor) -> torch.Tensor:
        actions = torch.as_tensor(actions)
        if actions.shape[-1] != self.action_dim:
            raise ValueError(f"actions must end with {self.action_dim} dimensions, got {tuple(actions.shape)}")
        alpha = self._alpha.to(actions.device)
        if self.kind == "fourier":
            x = (actions + 1.0) / 2.0
            return torch.cos(torch.pi * x @ alpha.T.to(actions.dtype))
        if self.kind == "legendre":
            table = _legendre_table(actions, self.rank)  # (..., d, rank + 1)
        else:
            table = torch.stack([actions**k for k in range(self.rank + 1)], dim=-1)
        # φ_α(a) = Π_j table[..., j, α_j]
        picked = torch.stack([table[..., j, alpha[:, j]] for j in range(self.action_dim)], dim=-1)
        return picked.prod(dim=-1)


def greedy_from_samples(coefficients: torch.Tensor, table: torch.Tensor, samples: torch.Tensor):
    """Best sampled action per row: ``coefficients (batch, k)``, ``table (n, k)``, ``samples (n, d)``.

    Returns ``(actions (batch, d), values (batch,))`` where ``values`` is ``max_i Q(s, a_i)``.
    With a leading axis of ``sets`` on all three (``(sets, batch, k)``, ``(sets, n, k)``,
    ``(sets, n, d)``), each set of rows is scored against its own samples.
    """
    scores = coefficients @ table.transpose(-1, -2)  # (..., batch, n)
    values, best = scores.max(dim=-1)
    if samples.dim() == 2:
        return samples[best], values
    return torch.gather(samples, 1, best.unsqueeze(-1).expand(-1, -1, samples.shape[-1])), values
