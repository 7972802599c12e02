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


class JointPointState(JointPoint):
    """:class:`JointPoint` with a global ``state()``: the target (what QMIX's mixer reads)."""

    metadata = {"name": "joint_point_state_v0", "render_modes": [], "is_parallelizable": True}
    state_space = gymnasium.spaces.Box(-1.0, 1.0, (1,), dtype=np.float32)

    def state(self):
        return np.array([self.target], dtype=np.float32)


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


class InvestOrCash(ParallelEnv):
    """A two-step task whose optimum needs bootstrapping, cut short by a time limit.

    Step 1: agent i's action a_i in [-1, 1] invests the fraction f_i = (1 + a_i) / 2 of its stake
    and cashes the rest; the team's reward now is ``cash * mean_i (1 - f_i)``. The agents then see
    ``[1, f_0, f_1]`` (phase 1; ``[0, 0, 0]`` before). Step 2 pays ``payoff * mean_i f_i``
    whatever the actions and the episode terminates. With probability ``truncate_prob`` (the
    episode's time limit, drawn at reset and not observed) the episode is instead truncated
    after step 1, *before* the payoff: the last state is then worth ``payoff * mean_i f_i``.

    With ``cash < gamma * payoff`` investing everything (a = +1) is optimal: return ``payoff``
    per untruncated episode, against ``cash`` for cashing out (a = -1). A learner without the
    bootstrap ``gamma * Q'`` sees only the immediate rewards and cashes out; one that treats the
    truncations as terminations values investing at ``(1 - truncate_prob) * gamma * payoff``,
    below ``cash`` for the defaults, and cashes out too.
    """

    metadata = {"name": "invest_or_cash_v0", "render_modes": [], "is_parallelizable": True}

    def __init__(self, cash: float = 0.6, payoff: float = 1.0, truncate_prob: float = 0.6):
        self.possible_agents = ["agent_0", "agent_1"]
        self.agents = []
        self.render_mode = None
        self.cash, self.payoff, self.truncate_prob = cash, payoff, truncate_prob
        self._obs_space = gymnasium.spaces.Box(0.0, 1.0, (3,), dtype=np.float32)
        self._act_space = gymnasium.spaces.Box(-1.0, 1.0, (1,), dtype=np.float32)
        self.rng = np.random.default_rng()

    def observation_space(self, agent):
        return self._obs_space

    def action_space(self, agent):
        return self._act_space

    def _observe(self):
        return {a: self.obs.copy() for a in self.agents}

    def reset(self, seed=None, options=None):
        if seed is not None:
            self.rng = np.random.default_rng(seed)
        self.agents = self.possible_agents[:]
        self.phase = 0
        self.truncate = bool(self.rng.random() < self.truncate_prob)
        self.obs = np.zeros(3, dtype=np.float32)
        return self._observe(), {a: {} for a in self.agents}

    def step(self, actions):
        if self.phase == 0:
            invested = np.array([(1.0 + float(np.clip(actions[a][0], -1, 1))) / 2 for a in self.possible_agents])
            reward = self.cash * float(np.mean(1.0 - invested))
            self.obs = np.array([1.0, *invested], dtype=np.float32)
            self.phase = 1
            terminated, truncated = False, self.truncate
        else:
            reward = self.payoff * float(np.mean(self.obs[1:]))
            terminated, truncated = True, False
        obs = self._observe()
        rewards = dict.fromkeys(self.agents, reward)
        terms = dict.fromkeys(self.agents, terminated)
        truncs = dict.fromkeys(self.agents, truncated)
        infos = {a: {} for a in self.agents}
        if terminated or truncated:
            self.agents = []
        return obs, rewards, terms, truncs, infos


class InvestOrCashDiscrete(InvestOrCash):
    """:class:`InvestOrCash` with three choices (``Discrete(3)``): invest nothing, half, or all."""

    metadata = {"name": "invest_or_cash_discrete_v0", "render_modes": [], "is_parallelizable": True}
    LEVELS = (-1.0, 0.0, 1.0)

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self._act_space = gymnasium.spaces.Discrete(3)

    def step(self, actions):
        return super().step({a: np.array([self.LEVELS[int(np.asarray(c).reshape(-1)[0])]]) for a, c in actions.items()})


def invest_or_cash_return(learner, episodes: int = 20, **kwargs) -> float:
    """Mean return of ``learner``'s noise-free actions over untruncated :class:`InvestOrCash`
    episodes (the optimum is ``payoff``, 1.0 by default)."""
    discrete = getattr(learner, "spec", None) is not None and learner.spec.branches is not None
    env = (InvestOrCashDiscrete if discrete else InvestOrCash)(truncate_prob=0.0, **kwargs)
    env.reset(seed=0)
    total = 0.0
    for _ in range(episodes):
        obs, _ = env.reset()
        while env.agents:
            actions = learner.env_actions(learner.act(np.stack([obs[a] for a in env.possible_agents])[None]))[0]
            obs, rewards, _, _, _ = env.step({a: actions[i] for i, a in enumerate(env.possible_agents)})
            total += rewards["agent_0"]
    return total / episodes


class EpisodeSchedule(ParallelEnv):
    """Episodes that end as a schedule says, for checking what the collection loop stores.

    ``schedule`` is a list of ``(length, end)``, cycled: episode k lasts ``length`` steps and ends
    by ``end``: ``"term"`` (all agents terminated), ``"trunc"`` (all truncated, the time limit),
    ``"both"`` (terminated and truncated at once) or ``"mixed"`` (agent_0 terminated, agent_1
    truncated). Agent i's observation after t steps of episode k is ``[k, t, i]`` and the global
    ``state()`` is ``[-k, -t]``, so every stored row says where it came from; the reward is
    ``10 k + t`` after step t.
    """

    metadata = {"name": "episode_schedule_v0", "render_modes": [], "is_parallelizable": True}
    state_space = gymnasium.spaces.Box(-np.inf, np.inf, (2,), dtype=np.float32)

    def __init__(self, schedule=((3, "term"), (2, "trunc"), (1, "trunc"), (2, "both"), (3, "mixed"))):
        self.possible_agents = ["agent_0", "agent_1"]
        self.agents = []
        self.render_mode = None
        self.schedule = list(schedule)
        self.episode = -1
        self._obs_space = gymnasium.spaces.Box(-np.inf, np.inf, (3,), dtype=np.float32)
        self._act_space = gymnasium.spaces.Box(-1.0, 1.0, (1,), dtype=np.float32)

    def observation_space(self, agent):
        return self._obs_space

    def action_space(self, agent):
        return self._act_space

    def _observe(self):
        return {a: np.array([self.episode, self.t, i], dtype=np.float32)
                for i, a in enumerate(self.possible_agents) if a in self.agents}

    def state(self):
        return np.array([-self.episode, -self.t], dtype=np.float32)

    def reset(self, seed=None, options=None):
        self.agents = self.possible_agents[:]
        self.episode += 1
        self.t = 0
        return self._observe(), {a: {} for a in self.agents}

    def step(self, actions):
        self.t += 1
        length, end = self.schedule[self.episode % len(self.schedule)]
        over = self.t >= length
        term = over and end in ("term", "both")
        trunc = over and end in ("trunc", "both")
        terms = dict.fromkeys(self.agents, term)
        truncs = dict.fromkeys(self.agents, trunc)
        if over and end == "mixed":
            terms, truncs = {"agent_0": True, "agent_1": False}, {"agent_0": False, "agent_1": True}
        obs = self._observe()
        rewards = dict.fromkeys(self.agents, float(10 * self.episode + self.t))
        infos = {a: {} for a in self.agents}
        if over:
            self.agents = []
        return obs, rewards, terms, truncs, infos


class InvestOrCashState(InvestOrCash):
    """:class:`InvestOrCash` with a global ``state()`` (what everyone sees), for learners whose
    critic reads the state."""

    metadata = {"name": "invest_or_cash_state_v0", "render_modes": [], "is_parallelizable": True}
    state_space = gymnasium.spaces.Box(0.0, 1.0, (3,), dtype=np.float32)

    def state(self):
        return self.obs.copy()


class InvestOrCashDiscreteState(InvestOrCashDiscrete):
    """:class:`InvestOrCashDiscrete` with a global ``state()`` (what everyone sees)."""

    metadata = {"name": "invest_or_cash_discrete_state_v0", "render_modes": [], "is_parallelizable": True}
    state_space = InvestOrCashState.state_space

    def state(self):
        return self.obs.copy()


class OppositeTargets(ParallelEnv):
    """Heterogeneous agents: the same observations, opposite meanings of the same action.

    Episodes of ``length`` steps; both agents (and the state) see ``[t / length]``. The team's
    reward each step is ``-mean_i (a_i - target_i)^2`` with ``target = (+0.6, -0.6)``: agent 0
    must push its action up, agent 1 down. The optimum is 0 per step; one policy shared by both
    agents (no agent indicator: they see the same thing) can at best play ``a = 0`` for both, at
    ``-0.36`` per step.
    """

    metadata = {"name": "opposite_targets_v0", "render_modes": [], "is_parallelizable": True}
    state_space = gymnasium.spaces.Box(0.0, 1.0, (1,), dtype=np.float32)
    TARGETS = (0.6, -0.6)

    def __init__(self, length: int = 5):
        self.possible_agents = ["agent_0", "agent_1"]
        self.agents = []
        self.render_mode = None
        self.length = length
        self._obs_space = gymnasium.spaces.Box(0.0, 1.0, (1,), dtype=np.float32)
        self._act_space = gymnasium.spaces.Box(-1.0, 1.0, (1,), dtype=np.float32)

    def observation_space(self, agent):
        return self._obs_space

    def action_space(self, agent):
        return self._act_space

    def state(self):
        return np.array([self.t / self.length], dtype=np.float32)

    def reset(self, seed=None, options=None):
        self.agents = self.possible_agents[:]
        self.t = 0
        return {a: self.state() for a in self.agents}, {a: {} for a in self.agents}

    def step(self, actions):
        errors = [(float(np.clip(actions[a][0], -1, 1)) - target) ** 2 for a, target in zip(self.possible_agents,
                                                                                            self.TARGETS)]
        self.t += 1
        over = self.t >= self.length
        rewards = dict.fromkeys(self.agents, -float(np.mean(errors)))
        obs = {a: self.state() for a in self.agents}
        terms = dict.fromkeys(self.agents, False)
        truncs = dict.fromkeys(self.agents, over)
        infos = {a: {} for a in self.agents}
        if over:
            self.agents = []
        return obs, rewards, terms, truncs, infos


def greedy_return(learner, env) -> float:
    """One episode of ``learner``'s noise-free actions on ``env``: the first agent's return."""
    obs, _ = env.reset(seed=0)
    total = 0.0
    while env.agents:
        actions = learner.env_actions(learner.act(np.stack([obs[a] for a in env.possible_agents])[None]))[0]
        obs, rewards, _, _, _ = env.step({a: actions[i] for i, a in enumerate(env.possible_agents)})
        total += rewards[env.possible_agents[0]]
    return total
