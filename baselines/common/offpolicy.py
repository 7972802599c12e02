"""The collection loop shared by the off-policy learners (MADDPG, MQF).

Steps every env copy of a :class:`~pz_faultyrobots.wrappers.sb3.PettingZooVecEnv` at once, stores
one joint transition per copy (the copy's true last observation when it has just reset itself,
and whether it ended by termination rather than truncation), and gives the learner its updates.
A learner provides ``rng``, ``buffer``, ``act(obs, noise)``, ``noise(step)`` and ``update()``;
its actions live in [-1, 1] per dimension and are rescaled to the env's action box.
"""

from __future__ import annotations

import numpy as np


def joint(venv, array) -> np.ndarray:
    """Slot array ``(copies * agents, ...)`` -> ``(copies, agents, ...)``."""
    return np.asarray(array).reshape(venv.n_copies, venv.n_agents, *np.shape(array)[1:])


def run_off_policy(learner, venv, total_steps: int, learning_starts: int, updates_per_step: int,
                   seed: int) -> list[float]:
    """Collect and learn for ``total_steps`` steps of every copy; return the episode returns.

    An episode's return is the mean over agents of its summed rewards. Before ``learning_starts``
    the actions are uniformly random and nothing is learned.
    """
    n_agents = venv.n_agents
    act_dim = venv.action_space.shape[0]
    low, high = venv.action_space.low, venv.action_space.high
    venv.seed(seed)
    obs = joint(venv, venv.reset())
    returns, running = [], np.zeros(venv.n_copies)
    for step in range(total_steps):
        if step < learning_starts:
            actions = learner.rng.uniform(-1.0, 1.0, (venv.n_copies, n_agents, act_dim))
        else:
            actions = learner.act(obs, learner.noise(step))
        scaled = low + (actions + 1.0) * 0.5 * (high - low)
        next_slots, rewards, dones, infos = venv.step(scaled.reshape(-1, act_dim).astype(np.float32))
        rewards, dones = joint(venv, rewards), joint(venv, dones)
        next_obs = joint(venv, next_slots).copy()
        terminated = np.zeros(venv.n_copies)
        for c in np.flatnonzero(dones.all(axis=1)):  # the copy reset itself: keep its true last obs
            slots = infos[c * n_agents:(c + 1) * n_agents]
            next_obs[c] = np.stack([info["terminal_observation"] for info in slots])
            terminated[c] = float(not slots[0].get("TimeLimit.truncated", False))
        learner.buffer.add(obs, actions, rewards, next_obs, terminated)
        running += rewards.mean(axis=1)
        for c in np.flatnonzero(dones.all(axis=1)):
            returns.append(float(running[c]))
            running[c] = 0.0
        obs = joint(venv, next_slots)
        if step >= learning_starts:
            for _ in range(updates_per_step):
                learner.update()
    venv.close()
    return returns
