"""The loop that runs any learner of the protocol (:mod:`baselines.common.learner`) on the
copies of one slot VecEnv (:class:`~pz_faultyrobots.wrappers.sb3.PettingZooVecEnv`), in the shape
``(copies, agents, ...)`` from env to learner: :func:`run_learner` collects, stores and learns
(the off-policy learners update every step, the on-policy ones when their rollout is full), and
:func:`train_learner` is the library entry point of every learner the package implements (the
CLI's runs go through the run driver, :mod:`baselines.common.driver`, which sees every step).
"""

from __future__ import annotations

import numpy as np


def joint(venv, array) -> np.ndarray:
    """Slot array ``(copies * agents, ...)`` -> ``(copies, agents, ...)``."""
    return np.asarray(array).reshape(venv.n_copies, venv.n_agents, *np.shape(array)[1:])


def copy_states(venv, infos) -> np.ndarray:
    """``(copies, state_dim)``: each copy's ``info["state"]``, read from its first slot (or, from
    a batched env's :class:`~pz_faultyrobots.wrappers.sb3.SlotInfos`, its array)."""
    states = getattr(infos, "states", None)
    if states is not None:
        return states.copy()
    return np.stack([infos[c * venv.n_agents]["state"] for c in range(venv.n_copies)])


def ended_copies(venv, infos) -> np.ndarray:
    """Indices of the copies whose episode ended in this step (and which have reset themselves).

    A copy ends when its last agent is done; agents that left earlier are no longer ``done``, so
    the copy's end is read from the ``reset_info`` every slot of a reset copy carries.
    """
    ended = getattr(infos, "ended", None)  # a batched env's SlotInfos knows without a dict
    if ended is not None:
        return ended
    n = venv.n_agents
    return np.array([c for c in range(venv.n_copies) if "reset_info" in infos[c * n]], dtype=int)


def slot_actions(venv, actions: np.ndarray) -> np.ndarray:
    """``(copies, agents, ...)`` -> ``(copies * agents, ...)``."""
    return actions.reshape(venv.num_envs, *actions.shape[2:])


def run_learner(learner, venv, total_steps: int, seed: int = 0, driver=None, start_step: int = 0,
                   learn_from: int | None = None, random_until: int | None = None,
                   actors_from: int = 0) -> list[float]:
    """Collect and learn for ``total_steps`` steps of every copy; return the episode returns.

    Until step ``learn_from`` (default: the config's ``learning_starts``) nothing is learned, and
    until ``random_until`` (default: ``learn_from``; 0 for a warm-started learner, whose own
    policy fills the buffer) the actions are uniformly random. Until step ``actors_from`` the
    updates train the critics alone (``learner.update(actors=False)``: a warm-started actor
    waits for a critic that knows its values). A transition's ``terminated`` is 1 only when an agent's episode
    ended by termination: a truncated episode (time limit) is bootstrapped from its true last
    observation (``terminal_observation``) and state. An episode's return is the mean over agents
    of their summed rewards. ``driver`` (the run driver) sees every step; without one the copies
    are seeded with ``seed``, with one the driver has seeded or restored them. ``start_step``
    continues the exploration schedule of a resumed run.
    """
    n_agents = venv.n_agents
    learn_from = learner.config.learning_starts if learn_from is None else learn_from
    random_until = learn_from if random_until is None else random_until
    if driver is None:
        venv.seed(seed)
    obs = joint(venv, venv.reset())
    with_state = learner.state_dim > 0
    if with_state:
        base = venv.unwrapped  # under SB3 wrappers (VecMonitor) the slot VecEnv holds the reset infos
        if not getattr(base, "state", False):
            raise ValueError("the learner's critic reads the global state: make the VecEnv with state=True")
        state = copy_states(venv, base.reset_infos)
    returns, running = [], np.zeros(venv.n_copies)
    for step in range(start_step, start_step + total_steps):
        if step < random_until:
            actions = learner.random_actions((venv.n_copies, n_agents))
        else:
            actions = learner.act(obs, learner.noise(step))
        next_slots, rewards, slot_dones, infos = venv.step(slot_actions(venv, learner.env_actions(actions)))
        rewards, dones = joint(venv, rewards), joint(venv, slot_dones)
        next_obs = joint(venv, next_slots).copy()
        terminated = np.zeros(venv.n_copies)
        ended = ended_copies(venv, infos)
        for c in ended:  # the copy reset itself: its true last observations are in the infos
            slots = infos[c * n_agents:(c + 1) * n_agents]
            for i, info in enumerate(slots):
                if dones[c, i]:
                    next_obs[c, i] = info["terminal_observation"]
            # no bootstrap only if an agent's episode ended by termination, not by the time limit
            terminated[c] = float(any(dones[c, i] and not info.get("TimeLimit.truncated", False)
                                      for i, info in enumerate(slots)))
        ended_mask = np.zeros(venv.n_copies)
        ended_mask[ended] = 1.0
        if with_state:
            next_state = copy_states(venv, infos)
            after_reset = next_state.copy()
            for c in ended:
                next_state[c] = infos[c * n_agents]["terminal_state"]
            learner.observe(obs, actions, rewards, next_obs, terminated, state, next_state, ended=ended_mask)
            state = after_reset
        else:
            learner.observe(obs, actions, rewards, next_obs, terminated, ended=ended_mask)
        running += rewards.mean(axis=1)
        for c in ended:
            returns.append(float(running[c]))
            running[c] = 0.0
        obs = joint(venv, next_slots)
        losses = None
        if step >= learn_from:
            for _ in range(learner.updates_due(step, venv.n_copies)):
                losses = learner.update() if step >= actors_from else learner.update(actors=False)
        if driver is not None:
            driver.on_step(rewards.reshape(-1), slot_dones, infos, losses)
    return returns


def train_learner(module, config, env_fns, total_steps: int, seed: int = 0, device: str = "cpu"):
    """``module``'s learner (``venv_state``, ``make_learner``) trained for ``total_steps`` steps of
    each env copy made by ``env_fns``; returns the learner and the episode returns (the library
    entry point of every learner the package implements; the CLI's runs use the run driver)."""
    from baselines.common.config import configure_torch
    from pz_faultyrobots.wrappers.sb3 import PettingZooVecEnv

    configure_torch(0)  # denormals flushed; the caller's threads
    venv = PettingZooVecEnv(env_fns, state=module.venv_state(config))
    learner = module.make_learner(config, venv, seed, device)
    try:
        returns = run_learner(learner, venv, total_steps, seed)
    finally:
        venv.close()
    return learner, returns
