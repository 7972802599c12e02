"""Tiny cooperative tasks with known optima, for learning tests that can fail in seconds."""

import gymnasium
import numpy as np
from pettingzoo import ParallelEnv


class JointTarget(ParallelEnv):
    """Two agents see a target t in [-0.8, 0.8]; the shared reward is 1 - (a_0 + a_1 - t)^2.

    Only the sum of the actions matters, so the agents must coordinate; the optimum (1 per step,
    reached whenever a_0 + a_1 = t) is known. Uniformly random actions earn about 0.1 per step.
    """

    metadata = {"name": "joint_target_v0", "render_modes": [], "is_parallelizable": True}

    def __init__(self, episode_length: int = 1):
        self.possible_agents = ["agent_0", "agent_1"]
        self.agents = []
        self.episode_length = episode_length
        self.render_mode = None
        self._obs_space = gymnasium.spaces.Box(-1.0, 1.0, (1,), dtype=np.float32)
        self._act_space = gymnasium.spaces.Box(-1.0, 1.0, (1,), dtype=np.float32)
        self.rng = np.random.default_rng()

    def observation_space(self, agent):
        return self._obs_space

    def action_space(self, agent):
        return self._act_space

    def _observe(self):
        return {a: np.array([self.target], dtype=np.float32) for a in self.agents}

    def reset(self, seed=None, options=None):
        if seed is not None:
            self.rng = np.random.default_rng(seed)
        self.agents = self.possible_agents[:]
        self.t = 0
        self.target = float(self.rng.uniform(-0.8, 0.8))
        return self._observe(), {a: {} for a in self.agents}

    def _reward(self, a0: float, a1: float) -> float:
        return 1.0 - (a0 + a1 - self.target) ** 2

    def step(self, actions):
        reward = self._reward(float(actions["agent_0"][0]), float(actions["agent_1"][0]))
        self.t += 1
        done = self.t >= self.episode_length
        self.target = float(self.rng.uniform(-0.8, 0.8))
        obs = self._observe()
        rewards = dict.fromkeys(self.agents, reward)
        terms = dict.fromkeys(self.agents, done)
        truncs = dict.fromkeys(self.agents, False)
        infos = {a: {} for a in self.agents}
        if done:
            self.agents = []
        return obs, rewards, terms, truncs, infos


class JointPoint(JointTarget):
    """Two agents see t; the shared reward is 1 - (a_0 - t)^2 - (a_1 + t)^2: the joint action must
    reach the point (t, -t). The optimum (1 per step) is known and, unlike :class:`JointTarget`'s,
    additive over the agents, so value-decomposition learners (VDN) can represent it.
    Uniformly random actions earn about -0.1 per step.
    """

    metadata = {"name": "joint_point_v0", "render_modes": [], "is_parallelizable": True}

    def _reward(self, a0: float, a1: float) -> float:
        return 1.0 - (a0 - self.target) ** 2 - (a1 + self.target) ** 2


class CoordinationGame(ParallelEnv):
    """A one-step two-player matrix game with a shared payoff and one best joint action.

    Each agent picks one of three actions (``Discrete(3)``); the payoff is ``PAYOFF[a_0, a_1]``:
    matching on 0 pays 1 (the optimum), matching on 2 pays 0.8, matching on 1 pays 0.5, and any
    mismatch pays 0. Both agents see a constant observation.
    """

    metadata = {"name": "coordination_game_v0", "render_modes": [], "is_parallelizable": True}
    PAYOFF = np.array([[1.0, 0.0, 0.0], [0.0, 0.5, 0.0], [0.0, 0.0, 0.8]])

    def __init__(self):
        self.possible_agents = ["agent_0", "agent_1"]
        self.agents = []
        self.render_mode = None
        self._obs_space = gymnasium.spaces.Box(0.0, 1.0, (1,), dtype=np.float32)
        self._act_space = gymnasium.spaces.Discrete(3)

    def observation_space(self, agent):
        return self._obs_space

    def action_space(self, agent):
        return self._act_space

    def reset(self, seed=None, options=None):
        self.agents = self.possible_agents[:]
        return {a: np.ones(1, dtype=np.float32) for a in self.agents}, {a: {} for a in self.agents}

    def step(self, actions):
        reward = float(self.PAYOFF[int(actions["agent_0"]), int(actions["agent_1"])])
        obs = {a: np.ones(1, dtype=np.float32) for a in self.agents}
        rewards = dict.fromkeys(self.agents, reward)
        terms = dict.fromkeys(self.agents, True)
        truncs = dict.fromkeys(self.agents, False)
        infos = {a: {} for a in self.agents}
        self.agents = []
        return obs, rewards, terms, truncs, infos


def mean_greedy_return(env_cls, learner, episodes: int = 200, seed: int = 321) -> float:
    """Mean return of ``learner``'s noise-free actions over one-step episodes of ``env_cls``."""
    env = env_cls()
    env.reset(seed=seed)
    total = 0.0
    for _ in range(episodes):
        obs, _ = env.reset()
        actions = learner.act(np.stack([obs[a] for a in env.possible_agents])[None])[0]
        _, rewards, _, _, _ = env.step({a: actions[i] for i, a in enumerate(env.possible_agents)})
        total += rewards["agent_0"]
    return total / episodes


def mean_random_return(env_cls, episodes: int = 2000) -> float:
    """Mean return of uniformly random actions over one-step episodes of ``env_cls``."""
    env = env_cls()
    env.reset(seed=0)
    rng = np.random.default_rng(1)  # not the env's stream: actions must not track the targets
    total = 0.0
    for _ in range(episodes):
        env.reset()
        _, rewards, _, _, _ = env.step({a: rng.uniform(-1, 1, 1) for a in env.possible_agents})
        total += rewards["agent_0"]
    return total / episodes


class JointTargetState(JointTarget):
    """:class:`JointTarget` with a global ``state()``: the target (what a centralized critic needs)."""

    metadata = {"name": "joint_target_state_v0", "render_modes": [], "is_parallelizable": True}
    state_space = gymnasium.spaces.Box(-1.0, 1.0, (1,), dtype=np.float32)

    def state(self):
        return np.array([self.target], dtype=np.float32)


class JointTargetNoiseState(JointTargetState):
    """A control: ``state()`` is noise, unrelated to the target, so a critic on it cannot tell
    good joint actions from bad ones."""

    metadata = {"name": "joint_target_noise_state_v0", "render_modes": [], "is_parallelizable": True}

    def state(self):
        return self.rng.uniform(-0.8, 0.8, 1).astype(np.float32)
