"""Joint replay buffer for off-policy multi-agent learners (MADDPG, MQF, MAAC).

A transition holds every agent's observation, action, reward and next observation at once (and
optionally the global state), in preallocated arrays of shape ``(capacity, n_agents, ...)``.
Sampling draws **one** set of indices for all agents, so the agents' entries of a sampled row
always belong to the same joint transition. (The official MQF code samples each agent's buffer
separately and then sums the agents' unrelated transitions in its mixer; that is exactly what
this layout rules out.)
"""

from __future__ import annotations

import dataclasses

import numpy as np


@dataclasses.dataclass
class JointBatch:
    """A sampled batch: arrays with a leading batch axis, then the agent axis where per agent."""

    obs: np.ndarray  # (batch, n_agents, obs_dim)
    actions: np.ndarray  # (batch, n_agents, act_dim)
    rewards: np.ndarray  # (batch, n_agents)
    next_obs: np.ndarray  # (batch, n_agents, obs_dim)
    terminated: np.ndarray  # (batch,) 1.0 where the episode ended by termination (no bootstrap)
    state: np.ndarray | None = None  # (batch, state_dim)
    next_state: np.ndarray | None = None


class JointReplayBuffer:
    """Ring buffer of joint transitions; ``add`` takes one or many (e.g. one per env copy)."""

    def __init__(self, capacity: int, n_agents: int, obs_dim: int, act_dim: int, state_dim: int = 0,
                 dtype=np.float32):
        if min(capacity, n_agents, obs_dim, act_dim) < 1:
            raise ValueError("capacity, n_agents, obs_dim and act_dim must be >= 1")
        self.capacity = int(capacity)
        self.obs = np.zeros((capacity, n_agents, obs_dim), dtype=dtype)
        self.next_obs = np.zeros((capacity, n_agents, obs_dim), dtype=dtype)
        self.actions = np.zeros((capacity, n_agents, act_dim), dtype=dtype)
        self.rewards = np.zeros((capacity, n_agents), dtype=dtype)
        self.terminated = np.zeros(capacity, dtype=dtype)
        self.state = np.zeros((capacity, state_dim), dtype=dtype) if state_dim else None
        self.next_state = np.zeros((capacity, state_dim), dtype=dtype) if state_dim else None
        self.position = 0
        self.size = 0

    def __len__(self) -> int:
        return self.size

    def add(self, obs, actions, rewards, next_obs, terminated, state=None, next_state=None) -> None:
        """Store ``k`` joint transitions; every argument has a leading axis of length ``k``."""
        obs = np.asarray(obs)
        k = obs.shape[0]
        if k > self.capacity:
            raise ValueError(f"cannot add {k} transitions to a buffer of capacity {self.capacity}")
        index = (self.position + np.arange(k)) % self.capacity
        self.obs[index] = obs
        self.actions[index] = actions
        self.rewards[index] = rewards
        self.next_obs[index] = next_obs
        self.terminated[index] = terminated
        if self.state is not None:
            if state is None or next_state is None:
                raise ValueError("this buffer stores the global state: pass state and next_state")
            self.state[index] = state
            self.next_state[index] = next_state
        self.position = (self.position + k) % self.capacity
        self.size = min(self.size + k, self.capacity)

    FIELDS = ("obs", "next_obs", "actions", "rewards", "terminated", "state", "next_state")

    def state_dict(self) -> dict:
        """The stored transitions (only the filled rows) and the ring position, for checkpoints."""
        data = {k: getattr(self, k)[:self.size].copy() for k in self.FIELDS if getattr(self, k) is not None}
        return {**data, "position": self.position, "size": self.size, "capacity": self.capacity}

    def load_state_dict(self, data: dict) -> None:
        """Restore :meth:`state_dict`'s transitions into this (empty, same-shaped) buffer."""
        if data["capacity"] != self.capacity:
            raise ValueError(f"the saved buffer holds {data['capacity']} transitions, this one {self.capacity}")
        for key in self.FIELDS:
            if getattr(self, key) is not None:
                getattr(self, key)[:data["size"]] = data[key]
        self.position, self.size = int(data["position"]), int(data["size"])

    def sample(self, batch_size: int, rng: np.random.Generator) -> JointBatch:
        """``batch_size`` joint transitions drawn uniformly with replacement, one index per row."""
        if self.size == 0:
            raise ValueError("cannot sample from an empty buffer")
        index = rng.integers(0, self.size, size=batch_size)
        return JointBatch(
            obs=self.obs[index],
            actions=self.actions[index],
            rewards=self.rewards[index],
            next_obs=self.next_obs[index],
            terminated=self.terminated[index],
            state=None if self.state is None else self.state[index],
            next_state=None if self.next_state is None else self.next_state[index],
        )
