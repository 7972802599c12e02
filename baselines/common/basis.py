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


#: below this many scores, ``row_max`` is ``max(dim=-1)`` itself (its own cost is then the dispatch)
_BLOCKED_FROM = 1 << 16


def _block(n: int) -> int:
    """The block length of ``row_max`` over rows of ``n`` scores: the multiple of 4 (a length
    ``amax`` vectorises well; odd ones run 2-5x slower here) dividing ``n`` nearest ``n / 10``,
    among those in ``[16, n / 4]``; 0 where there is none (then ``max(dim)`` itself)."""
    divisors = [b for b in range(16, n // 4 + 1, 4) if n % b == 0]
    return min(divisors, key=lambda b: (abs(b - n / 10), b)) if divisors else 0


def row_max(scores: torch.Tensor):
    """``scores.max(dim=-1)``: the largest score of each row and its first index, the same
    numbers faster on CPU.

    On CPU, ``max(dim)`` with indices runs an element at a time (about 0.8 ns an element here:
    0.8 ms for the 1,024 × 1,000 scores of an MQF batch), while ``amax`` without indices is
    vectorised. So each row is cut into blocks: ``amax`` gives every block's largest score,
    ``max(dim)`` over those few picks the first block holding the row's largest, and ``max(dim)``
    over that block alone gives the index within it (2.6x faster at that size: 0.30 against
    0.78 ms). The value is the same float; the index is the first of the row's largest, as
    ``max(dim)``'s is on CPU (ties: the first block holding the maximum, then the first index
    inside it).
    """
    n = scores.shape[-1]
    block = _block(n) if scores.device.type == "cpu" and scores.numel() >= _BLOCKED_FROM else 0
    if not block:
        return scores.max(dim=-1)
    lead, per_row = scores.shape[:-1], n // block
    blocks = scores.reshape(-1, per_row, block)
    first_block = blocks.amax(dim=-1).max(dim=-1).indices  # (rows,)
    rows = torch.arange(blocks.shape[0], device=scores.device) * per_row + first_block
    values, offset = blocks.reshape(-1, block).index_select(0, rows).max(dim=-1)
    return values.view(lead), (first_block * block + offset).view(lead)


def greedy_from_samples(coefficients: torch.Tensor, table: torch.Tensor, samples: torch.Tensor):
    """Best sampled action per row: ``coefficients (batch, k)``, ``table (n, k)``, ``samples (n, d)``.

    Returns ``(actions (batch, d), values (batch,))`` where ``values`` is ``max_i Q(s, a_i)``.
    With a leading axis of ``sets`` on all three (``(sets, batch, k)``, ``(sets, n, k)``,
    ``(sets, n, d)``), each set of rows is scored against its own samples.
    """
    scores = coefficients @ table.transpose(-1, -2)  # (..., batch, n)
    values, best = row_max(scores)
    if samples.dim() == 2:
        return samples[best], values
    return torch.gather(samples, 1, best.unsqueeze(-1).expand(-1, -1, samples.shape[-1])), values
