"""The collection loop shared by the off-policy learners (MADDPG, MQF).

Steps every env copy of a :class:`~pz_faultyrobots.wrappers.sb3.PettingZooVecEnv` at once, stores
one joint transition per copy (the copy's true last observation when it has just reset itself,
and whether it ended by termination rather than truncation), and gives the learner its updates.
A learner provides ``buffer``, ``act(obs, noise)``, ``noise(step)``, ``random_actions(shape)``,
``update()`` and ``to_env(actions)``: ``None`` for continuous actions in [-1, 1], which the loop
rescales to the env's box; otherwise the env's actions (e.g. discrete choices). When the buffer
stores the global state (a centralized critic on ``state()``), the loop reads each copy's state
from the slot infos of a ``PettingZooVecEnv(..., state=True)``, and its state at an episode's end
from ``terminal_state``.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import torch

from baselines.common.config import option


@dataclasses.dataclass
class OffPolicyConfig:
    """Hyperparameters every off-policy learner has (each learner's config adds its own and may
    set other defaults)."""

    total_steps: int = option(100_000, "env steps (of each copy) to train for, in train(); the CLI uses --total-timesteps")
    learning_starts: int = option(1_000, "env steps of uniformly random actions before learning")
    gamma: float = option(0.99, "discount factor")
    tau: float = option(0.005, "soft target update rate")
    batch_size: int = option(256, "joint transitions per update")
    buffer_size: int = option(1_000_000, "joint transitions kept")
    hidden: str = option("64,64", "hidden layer sizes of the networks")
    noise_start: float = option(0.2, "exploration noise std at the start (actions in [-1, 1])")
    noise_end: float = option(0.05, "exploration noise std after annealing")
    noise_anneal_steps: int = option(100_000, "env steps over which the noise std is annealed linearly")
    grad_clip: float = option(10.0, "gradient norm clipping")
    updates_per_step: int = option(1, "gradient updates per env step (of all copies together)")
    reward_scale: float = option(1.0, "rewards are multiplied by this before they are stored (logged returns are not)")
    seed: int = option(0, "seed of networks, noise and env copies (the CLI uses --seed)")


class OffPolicyLearner:
    """What MADDPG and MQF share: the exploration schedule and saving/loading.

    Subclasses set ``CONFIG`` (their config dataclass), ``STATE`` (names of the attributes with a
    ``state_dict``: networks and optimisers), and ``config``, ``n_agents``, ``obs_dim``,
    ``act_dim``, ``updates``; ``_extra_state()`` returns further constructor arguments.
    """

    CONFIG = None
    STATE: tuple[str, ...] = ()
    #: Config values for checkpoints saved before a field existed (when its default changes what
    #: a saved learner computes).
    LEGACY: dict = {}

    def noise(self, step: int) -> float:
        """Exploration noise std at env step ``step``: annealed linearly, then constant."""
        c = self.config
        fraction = min(1.0, step / max(1, c.noise_anneal_steps))
        return c.noise_start + fraction * (c.noise_end - c.noise_start)

    def _extra_state(self) -> dict:
        return {}

    def save(self, path: str) -> None:
        """Networks, optimisers, counters and config in one file (``torch.save``)."""
        torch.save({
            "config": dataclasses.asdict(self.config), "dims": (self.n_agents, self.obs_dim, self.act_dim),
            "extra": self._extra_state(), "state": {k: getattr(self, k).state_dict() for k in self.STATE},
            "updates": self.updates,
        }, path)

    @classmethod
    def load(cls, path: str):
        """The learner saved by :meth:`save` (its replay buffer starts empty)."""
        data = torch.load(path, weights_only=False)
        learner = cls(cls.CONFIG(**{**cls.LEGACY, **data["config"]}), *data["dims"], **data["extra"])
        for key, value in data["state"].items():
            getattr(learner, key).load_state_dict(value)
        learner.updates = data["updates"]
        return learner


def joint(venv, array) -> np.ndarray:
    """Slot array ``(copies * agents, ...)`` -> ``(copies, agents, ...)``."""
    return np.asarray(array).reshape(venv.n_copies, venv.n_agents, *np.shape(array)[1:])


def copy_states(venv, infos) -> np.ndarray:
    """``(copies, state_dim)``: each copy's ``info["state"]``, read from its first slot."""
    return np.stack([infos[c * venv.n_agents]["state"] for c in range(venv.n_copies)])


class OffPolicyModel:
    """An off-policy learner seen as an SB3 model, so that SB3 callbacks (the training monitor)
    can watch its run: ``num_timesteps``, ``get_env()``, ``logger``, ``save`` and ``predict``."""

    def __init__(self, learner, venv, logger=None, total_timesteps: int = 0, num_timesteps: int = 0):
        self.learner = learner
        self.venv = venv
        self.logger = logger
        self._total_timesteps = total_timesteps
        self.num_timesteps = num_timesteps

    def get_env(self):
        return self.venv

    def save(self, path: str) -> None:
        self.learner.save(path)

    def predict(self, observation, state=None, episode_start=None, deterministic: bool = True):
        """Actions for slot observations ``(copies * agents, obs_dim)`` (actions in [-1, 1])."""
        n = self.learner.n_agents
        obs = np.asarray(observation).reshape(-1, n, np.shape(observation)[-1])
        actions = self.learner.act(obs, noise=0.0 if deterministic else self.learner.noise(0))
        env_actions = self.learner.to_env(actions)
        env_actions = actions if env_actions is None else env_actions
        return env_actions.reshape(len(observation), *env_actions.shape[2:]), None


def run_off_policy(learner, venv, total_steps: int, learning_starts: int, updates_per_step: int,
                   seed: int, callback=None, model: OffPolicyModel | None = None, start_step: int = 0) -> list[float]:
    """Collect and learn for ``total_steps`` steps of every copy; return the episode returns.

    An episode's return is the mean over agents of its summed rewards. Before ``learning_starts``
    the actions are uniformly random and nothing is learned. ``callback`` (an SB3 callback, with
    ``model`` the :class:`OffPolicyModel` it watches) sees every step's slot ``dones`` and
    ``infos``. ``start_step`` continues the exploration schedule of a resumed run.
    """
    n_agents = venv.n_agents
    scale = float(getattr(learner.config, "reward_scale", 1.0))
    low, high = getattr(venv.action_space, "low", None), getattr(venv.action_space, "high", None)
    venv.seed(seed)
    obs = joint(venv, venv.reset())
    with_state = learner.buffer.state is not None
    if with_state:
        base = venv.unwrapped  # under SB3 wrappers (VecMonitor) the slot VecEnv holds the reset infos
        if not getattr(base, "state", False):
            raise ValueError("the learner's critic reads the global state: make the VecEnv with state=True")
        state = copy_states(venv, base.reset_infos)
    returns, running = [], np.zeros(venv.n_copies)
    if callback is not None:
        callback.init_callback(model)
        callback.on_training_start(locals(), globals())
    for step in range(start_step, start_step + total_steps):
        if step < learning_starts:
            actions = learner.random_actions((venv.n_copies, n_agents))
        else:
            actions = learner.act(obs, learner.noise(step))
        env_actions = learner.to_env(actions)
        if env_actions is None:  # continuous, in [-1, 1]: rescale to the env's box
            env_actions = (low + (actions + 1.0) * 0.5 * (high - low)).astype(np.float32)
        next_slots, rewards, slot_dones, infos = venv.step(env_actions.reshape(venv.num_envs, *env_actions.shape[2:]))
        rewards, dones = joint(venv, rewards), joint(venv, slot_dones)
        next_obs = joint(venv, next_slots).copy()
        terminated = np.zeros(venv.n_copies)
        for c in np.flatnonzero(dones.all(axis=1)):  # the copy reset itself: keep its true last obs
            slots = infos[c * n_agents:(c + 1) * n_agents]
            next_obs[c] = np.stack([info["terminal_observation"] for info in slots])
            terminated[c] = float(not slots[0].get("TimeLimit.truncated", False))
        if with_state:
            next_state = copy_states(venv, infos)
            after_reset = next_state.copy()
            for c in np.flatnonzero(dones.all(axis=1)):
                next_state[c] = infos[c * n_agents]["terminal_state"]
            learner.buffer.add(obs, actions, scale * rewards, next_obs, terminated, state, next_state)
            state = after_reset
        else:
            learner.buffer.add(obs, actions, scale * rewards, next_obs, terminated)
        running += rewards.mean(axis=1)
        for c in np.flatnonzero(dones.all(axis=1)):
            returns.append(float(running[c]))
            running[c] = 0.0
        obs = joint(venv, next_slots)
        if step >= learning_starts:
            for _ in range(updates_per_step):
                learner.update()
        if callback is not None:
            model.num_timesteps += venv.num_envs
            callback.update_locals({"dones": slot_dones, "infos": infos})
            callback.on_step()
    if callback is not None:
        callback.on_training_end()
    venv.close()
    return returns
