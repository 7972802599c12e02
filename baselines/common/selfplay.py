"""Self-play for soccer twos: the learner's team against snapshots of itself (an opponent pool).

Follows the scheme of Unity ML-Agents' self-play trainer (Juliani et al. 2018; parameter names
as its ``self_play`` section): every ``save_steps`` learner steps a snapshot of the policy joins
a pool holding the latest ``window`` snapshots; every ``swap_steps`` a new opponent is drawn —
the current policy itself with probability ``play_latest_ratio``, otherwise a snapshot drawn
uniformly from the pool. The learner plays the blue team; soccer twos' observations are
team-relative and its pitch symmetric under a half turn, so the policy learns to play either
side (ML-Agents swaps sides for the same reason).

The opponents act through ``PettingZooVecEnv(..., others=...)`` in this process (self-play
needs ``processes=False``): :class:`OpponentPlayer` callables that ask the pool for an action.
"""

from __future__ import annotations

import copy
import dataclasses
from collections import deque

import numpy as np
from stable_baselines3.common.callbacks import BaseCallback

from baselines.common.config import option

LEARNER_TEAM = "blue"


@dataclasses.dataclass
class SelfPlayConfig:
    """Self-play settings (soccer twos only)."""

    self_play: bool = option(False, "soccer: train the blue team against a pool of its own snapshots")
    save_steps: int = option(20_000, "learner steps (all its slots) between snapshots added to the pool")
    swap_steps: int = option(5_000, "learner steps between opponent draws")
    window: int = option(10, "how many of the latest snapshots the pool keeps")
    play_latest_ratio: float = option(0.5, "chance that a draw makes the current policy the opponent")

    def __post_init__(self):
        if min(self.save_steps, self.swap_steps, self.window) < 1:
            raise ValueError("save_steps, swap_steps and window must be >= 1")
        if not 0.0 <= self.play_latest_ratio <= 1.0:
            raise ValueError(f"play_latest_ratio must be in [0, 1], got {self.play_latest_ratio}")


class OpponentPool:
    """Snapshots of the learner's policy and the opponent currently drawn from them."""

    def __init__(self, config: SelfPlayConfig, seed: int):
        self.config = config
        self.rng = np.random.default_rng(seed)
        self.model = None  # the learner, set once it exists
        self.snapshots: deque = deque(maxlen=config.window)
        self.frozen = None  # a policy object that holds the drawn snapshot's weights
        self.current: int | None = None  # index of the drawn snapshot; None: the latest policy
        self.draws = 0

    def attach(self, model) -> None:
        self.model = model
        self.frozen = copy.deepcopy(model.policy)
        self.frozen.set_training_mode(False)
        self.snapshot()

    def snapshot(self) -> None:
        """Add the learner's current weights to the pool."""
        self.snapshots.append({k: v.detach().clone() for k, v in self.model.policy.state_dict().items()})

    def draw(self) -> None:
        """Choose the opponent until the next draw."""
        self.draws += 1
        if self.rng.random() < self.config.play_latest_ratio or not self.snapshots:
            self.current = None
            return
        self.current = int(self.rng.integers(len(self.snapshots)))
        self.frozen.load_state_dict(self.snapshots[self.current])

    def act(self, observation: np.ndarray):
        policy = self.model.policy if self.current is None else self.frozen
        action, _ = policy.predict(observation[None], deterministic=False)
        return action[0]


class OpponentPlayer:
    """One opponent agent's policy: an action from the pool's current opponent."""

    def __init__(self, pool: OpponentPool):
        self.pool = pool

    def __call__(self, observation):
        return self.pool.act(np.asarray(observation))


class SelfPlayCallback(BaseCallback):
    """Takes snapshots and draws opponents on the learner's step counter."""

    def __init__(self, pool: OpponentPool):
        super().__init__()
        self.pool = pool

    def _on_training_start(self) -> None:
        config = self.pool.config
        self._next_save = (self.num_timesteps // config.save_steps + 1) * config.save_steps
        self._next_swap = (self.num_timesteps // config.swap_steps + 1) * config.swap_steps

    def _on_step(self) -> bool:
        config = self.pool.config
        if self.num_timesteps >= self._next_save:
            self.pool.snapshot()
            self._next_save += config.save_steps
        if self.num_timesteps >= self._next_swap:
            self.pool.draw()
            self._next_swap += config.swap_steps
            self.logger.record("selfplay/opponent", -1 if self.pool.current is None else self.pool.current)
            self.logger.record("selfplay/pool_size", len(self.pool.snapshots))
        return True


def split_teams(possible_agents) -> tuple[list[str], list[str]]:
    """The learner's agents and the opponents'."""
    learners = [a for a in possible_agents if a.startswith(LEARNER_TEAM + "_")]
    if not learners:
        raise ValueError(f"self-play needs a team-based env (soccer twos); agents: {list(possible_agents)}")
    return learners, [a for a in possible_agents if a not in learners]
