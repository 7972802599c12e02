"""The on-policy building blocks: rollout storage over env copies and agents, GAE, and value
normalisation (used by :mod:`baselines.common.onpolicy`, whose docstring gives the equations and
their references)."""

from __future__ import annotations

import numpy as np
import torch


class ValueNorm(torch.nn.Module):
    """Running mean and variance of the critic's targets, per agent, debiased (HARL's
    ``harl/common/valuenorm.py``: an exponential average with weight ``beta`` per update, the
    variance at least 1e-2)."""

    def __init__(self, size: int, beta: float = 0.99999, epsilon: float = 1e-5):
        super().__init__()
        self.beta, self.epsilon = beta, epsilon
        self.register_buffer("mean", torch.zeros(size))
        self.register_buffer("mean_sq", torch.zeros(size))
        self.register_buffer("debias", torch.zeros(()))

    def stats(self):
        debias = self.debias.clamp(min=self.epsilon)
        mean, mean_sq = self.mean / debias, self.mean_sq / debias
        return mean, (mean_sq - mean ** 2).clamp(min=1e-2)

    @torch.no_grad()
    def update(self, x: torch.Tensor) -> None:
        """``x``: ``(batch, size)``."""
        self.mean.mul_(self.beta).add_(x.mean(0) * (1 - self.beta))
        self.mean_sq.mul_(self.beta).add_((x ** 2).mean(0) * (1 - self.beta))
        self.debias.mul_(self.beta).add_(1 - self.beta)

    def normalize(self, x: torch.Tensor) -> torch.Tensor:
        mean, var = self.stats()
        return (x - mean) / var.sqrt()

    def denormalize(self, x: torch.Tensor) -> torch.Tensor:
        mean, var = self.stats()
        return x * var.sqrt() + mean


def gae(rewards: torch.Tensor, values: torch.Tensor, next_values: torch.Tensor, terminated: torch.Tensor,
        ended: torch.Tensor, gamma: float, lam: float) -> tuple[torch.Tensor, torch.Tensor]:
    """Advantages and returns ``(T, copies, agents)`` (module docstring): ``rewards``, ``values``
    (of ``s_t``) and ``next_values`` (of ``s'_t``) are ``(T, copies, agents)``, ``terminated``
    and ``ended`` ``(T, copies)``."""
    not_terminated = (1.0 - terminated).unsqueeze(-1)
    not_ended = (1.0 - ended).unsqueeze(-1)
    deltas = rewards + gamma * not_terminated * next_values - values
    advantages = torch.zeros_like(rewards)
    running = torch.zeros_like(rewards[0])
    for t in range(len(rewards) - 1, -1, -1):
        running = deltas[t] + gamma * lam * not_ended[t] * running
        advantages[t] = running
    return advantages, advantages + values


class RolloutStorage:
    """``n_steps`` steps of every env copy: observations ``(T, copies, agents, obs)``, actions,
    rewards ``(T, copies, agents)``, terminations and episode ends ``(T, copies)``, global states
    and next states ``(T, copies, state)``. Arrays are made at the first step (when the number
    of copies is known): NumPy arrays, or with ``device`` set float32 torch tensors on that device
    (what a learner training on an env of the same device keeps: each step is written there, the
    update reads it there; :meth:`state_dict` is NumPy either way, so checkpoints do not change)."""

    FIELDS = ("obs", "actions", "rewards", "terminated", "ended", "state", "next_state")

    def __init__(self, n_steps: int, n_agents: int, obs_dim: int, act_dim: int, state_dim: int, device=None):
        self.n_steps, self.n_agents, self.obs_dim, self.act_dim, self.state_dim = \
            n_steps, n_agents, obs_dim, act_dim, state_dim
        self.device = None if device is None else torch.device(device)
        self.arrays: dict[str, np.ndarray] | None = None
        self.size = 0

    def __len__(self) -> int:
        return self.size

    def full(self) -> bool:
        return self.size == self.n_steps

    def _allocate(self, copies: int) -> None:
        t, n = self.n_steps, self.n_agents
        shapes = {"obs": (t, copies, n, self.obs_dim), "actions": (t, copies, n, self.act_dim),
                  "rewards": (t, copies, n), "terminated": (t, copies), "ended": (t, copies),
                  "state": (t, copies, self.state_dim), "next_state": (t, copies, self.state_dim)}
        if self.device is None:
            self.arrays = {k: np.zeros(v, dtype=np.float32) for k, v in shapes.items()}
        else:
            self.arrays = {k: torch.zeros(v, dtype=torch.float32, device=self.device) for k, v in shapes.items()}

    def add(self, **step) -> None:
        if self.full():
            raise RuntimeError("the rollout is full: update() empties it")
        copies = len(step["obs"])
        if self.arrays is None or self.arrays["obs"].shape[1] != copies:
            self._allocate(copies)
        if self.device is None:
            for key in self.FIELDS:
                self.arrays[key][self.size] = step[key]
        else:
            for key in self.FIELDS:
                self.arrays[key][self.size] = torch.as_tensor(step[key], dtype=torch.float32, device=self.device)
        self.size += 1

    def clear(self) -> None:
        self.size = 0

    def state_dict(self) -> dict:
        if self.arrays is None:
            return {"size": 0}
        def host(value):  # NumPy either way (a CPU tensor's .numpy() shares its memory: copied below)
            return value[:self.size].cpu().numpy() if self.device is not None else value[:self.size]

        return {"size": self.size, **{k: host(v).copy() for k, v in self.arrays.items()}}

    def load_state_dict(self, state: dict) -> None:
        self.size = 0
        if state["size"]:
            self._allocate(state["obs"].shape[1])
            for key in self.FIELDS:
                value = state[key]
                self.arrays[key][:state["size"]] = (value if self.device is None else
                                                    torch.as_tensor(np.asarray(value), device=self.device))
            self.size = int(state["size"])
