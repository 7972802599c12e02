"""Self-play for soccer twos: the learner's team against snapshots of itself (an opponent pool).

Follows the scheme of Unity ML-Agents' self-play trainer (Juliani et al. 2018; parameter names
as its ``self_play`` section): every ``save_steps`` learner steps a snapshot of the policy joins
a pool holding the latest ``window`` snapshots; every ``swap_steps`` a new opponent is drawn —
the current policy itself with probability ``play_latest_ratio``, otherwise a snapshot drawn
uniformly from the pool. Two built-in teams can be drawn too, before those: the random team with
probability ``random_ratio`` (easy games that reach goals early) and the scripted team (the
tournament's heuristic striker and goalkeeper) with probability ``scripted_ratio``, a fixed and
stronger opponent; games against them are not rated but logged as ``self_play/result_vs_*``.
The learner plays the blue team; soccer twos' observations are team-relative and its pitch
symmetric under a half turn, so the policy learns to play either side (ML-Agents swaps sides for
the same reason).

Progress is tracked as ML-Agents does, by an Elo rating (:meth:`OpponentPool.record`): the learner
starts at ``initial_elo`` (ML-Agents' 1200); after each of its games the rating moves by
``elo_k · (result − expected)`` (result 1 / 0.5 / 0 for a win, draw or loss; expected
``1 / (1 + 10^((opponent − learner) / 400))``; ML-Agents' ghost trainer moves it by the bare
difference, a K of 1) and the snapshot it played moves by the opposite; a snapshot enters the pool
with the learner's rating at that moment, and a game against the current policy itself changes
nothing (ML-Agents' two changes cancel). The driver logs it as ``self_play/elo``.

The opponents act in one batch: ``PettingZooVecEnv(..., opponents=purple_agents,
opponent_policy=opponent_policy(pool))`` formats their observations like the learner's slots
(padding, agent indicator) and asks :meth:`OpponentPool.act_batch` once per step for every
opponent of every copy (in-process or with ``processes=True``); while the scripted team is drawn
it answers ``None`` and every copy's scripted players (``scripted_opponents``, built in the copy,
reading its physics) act instead. :class:`OpponentPlayer` is the
older per-agent path (``others=``, one ``predict`` per opponent and copy on the raw
observation, ``processes=False`` only).
"""

from __future__ import annotations

import copy
import functools
from collections import deque
from collections.abc import Callable

import gymnasium
import numpy as np
import torch
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.distributions import (
    CategoricalDistribution,
    DiagGaussianDistribution,
    MultiCategoricalDistribution,
)
from stable_baselines3.common.policies import ActorCriticPolicy

from baselines.common.config import SelfPlayConfig  # defined with the other configs, which import no torch
from baselines.common.training import LEARNER_TEAM


#: ``OpponentPool.current`` while the random team is the opponent
RANDOM = "random"
#: ``OpponentPool.current`` while the scripted team is the opponent (it acts inside each env copy)
SCRIPTED = "scripted"
#: the drawn opponents that are not snapshots: games against them are not rated
BUILT_IN_OPPONENTS = (RANDOM, SCRIPTED)


class RandomOpponents:
    """The random team as a drawn opponent: uniform actions of ``space`` (the opponents' action
    space, in the env's form) for every row of a batch, from the pool's generator."""

    def __init__(self, space, rng: np.random.Generator):
        self.space, self.rng = space, rng

    def __call__(self, observations: np.ndarray) -> np.ndarray:
        n, space = len(observations), self.space
        if isinstance(space, gymnasium.spaces.MultiDiscrete):
            return self.rng.integers(0, space.nvec, size=(n, *space.nvec.shape)).astype(space.dtype)
        if isinstance(space, gymnasium.spaces.Discrete):
            return (space.start + self.rng.integers(0, space.n, size=n)).astype(space.dtype)
        if isinstance(space, gymnasium.spaces.Box):
            return self.rng.uniform(space.low, space.high, size=(n, *space.shape)).astype(space.dtype)
        raise TypeError(f"random opponents need a Discrete, MultiDiscrete or Box action space, not {space}")


class OpponentPool:
    """Snapshots of the learner's policy and the opponent currently drawn from them (or the
    random team, with ``random_ratio``; ``action_space``: the opponents' action space)."""

    def __init__(self, config: SelfPlayConfig, seed: int, action_space=None):
        self.config = config
        self.rng = np.random.default_rng(seed)
        if config.random_ratio > 0 and action_space is None:
            raise ValueError("random_ratio > 0 needs the opponents' action_space")
        self.random_team = RandomOpponents(action_space, self.rng) if action_space is not None else None
        self.model = None  # the learner, set once it exists
        self.snapshots: deque = deque(maxlen=config.window)
        self.frozen = None  # a policy object that holds the drawn snapshot's weights
        self.current: int | None = None  # index of the drawn snapshot; None: the latest policy
        self.draws = 0
        self.elo = float(config.initial_elo)  # the learner's rating
        self.snapshot_elos: deque = deque(maxlen=config.window)  # each snapshot's rating

    def attach(self, model) -> None:
        """Play snapshots of ``model``: an SB3 model (its ``policy``), a per-role
        :class:`~baselines.common.independent.Team` of SB3 models (its models' policies;
        :class:`TeamOpponents` acts with them, each opponent with its role's policy) or one of
        this package's learners (its ``actor``; :class:`LearnerOpponents` acts with it)."""
        self.model = model
        if hasattr(model, "policy"):
            self.frozen = copy.deepcopy(model.policy)
            self.frozen.set_training_mode(False)
        elif hasattr(model, "models"):
            self.frozen = TeamOpponents(copy.deepcopy(self._live()))
            self.frozen.policies.train(False)
        else:
            self.frozen = LearnerOpponents(model, copy.deepcopy(model.actor))
        self.snapshot()

    def _live(self):
        """The module whose weights the snapshots copy."""
        if hasattr(self.model, "policy"):
            return self.model.policy
        if hasattr(self.model, "models"):  # the live policies themselves, not copies
            return torch.nn.ModuleList([m.policy for m in self.model.models])
        return self.model.actor

    def snapshot(self) -> None:
        """Add the learner's current weights to the pool."""
        self.snapshots.append({k: v.detach().clone() for k, v in self._live().state_dict().items()})
        self.snapshot_elos.append(self.elo)

    def record(self, result: float) -> float:
        """Rate one finished game of the learner against the opponent drawn now (``result``: +1
        won, 0 drew, −1 lost, from the learner's side); return the learner's new rating."""
        # the current policy against itself (ML-Agents' changes cancel), or an unrated built-in team
        if self.current is None or self.current in BUILT_IN_OPPONENTS:
            return self.elo
        score = 0.5 * (float(np.sign(result)) + 1.0)
        opponent = self.snapshot_elos[self.current]
        expected = 1.0 / (1.0 + 10.0 ** ((opponent - self.elo) / 400.0))
        change = self.config.elo_k * (score - expected)
        self.elo += change
        self.snapshot_elos[self.current] = opponent - change
        return self.elo

    def draw(self) -> None:
        """Choose the opponent until the next draw."""
        self.draws += 1
        # drawn only when on: runs without them keep their random streams
        if self.config.random_ratio > 0 and self.rng.random() < self.config.random_ratio:
            self.current = RANDOM
            return
        if self.config.scripted_ratio > 0:
            # of the draws left after random_ratio's, this share: scripted_ratio of all draws
            share = self.config.scripted_ratio / (1.0 - self.config.random_ratio)
            if self.rng.random() < share:
                self.current = SCRIPTED
                return
        if self.rng.random() < self.config.play_latest_ratio or not self.snapshots:
            self.current = None
            return
        self.current = int(self.rng.integers(len(self.snapshots)))
        self.frozen.load_state_dict(self.snapshots[self.current])

    def state_dict(self) -> dict:
        """What resuming needs: the snapshots, the drawn opponent, the draw count, the rng's state."""
        return {"snapshots": list(self.snapshots), "current": self.current, "draws": self.draws,
                "rng": copy.deepcopy(self.rng.bit_generator.state), "elo": self.elo,
                "snapshot_elos": list(self.snapshot_elos)}

    def load_state_dict(self, state: dict) -> None:
        """Restore :meth:`state_dict` (after :meth:`attach`): the same opponent and later draws."""
        self.snapshots = deque(state["snapshots"], maxlen=self.config.window)
        self.current, self.draws = state["current"], state["draws"]
        self.rng.bit_generator.state = state["rng"]
        # checkpoints from before the ratings: every snapshot at the initial rating
        self.elo = float(state.get("elo", self.config.initial_elo))
        self.snapshot_elos = deque(state.get("snapshot_elos", [self.config.initial_elo] * len(self.snapshots)),
                                   maxlen=self.config.window)
        if self.current is not None and self.current not in BUILT_IN_OPPONENTS:
            self.frozen.load_state_dict(self.snapshots[self.current])

    @property
    def policy(self):
        """The policy the opponents play now: the learner's own, the drawn snapshot, or the
        random team (:class:`RandomOpponents`); ``None`` for the scripted team, which acts in the
        env copies (``PettingZooVecEnv(scripted_opponents=...)``)."""
        if self.current == RANDOM:
            return self.random_team
        if self.current == SCRIPTED:
            return None
        if hasattr(self.model, "policy"):
            return self.model.policy if self.current is None else self.frozen
        if hasattr(self.model, "models"):
            return TeamOpponents(self._live()) if self.current is None else self.frozen
        return LearnerOpponents(self.model, self.model.actor) if self.current is None else self.frozen

    def step(self, steps: int) -> bool:
        """Snapshots and draws due at ``steps`` learner slot steps (the schedule of
        :class:`SelfPlayCallback`, for learners that are not SB3 models); whether it drew."""
        config = self.config
        if not hasattr(self, "_next_save"):
            self._next_save = (steps // config.save_steps + 1) * config.save_steps
            self._next_swap = (steps // config.swap_steps + 1) * config.swap_steps
        drew = False
        while steps >= self._next_save:
            self.snapshot()
            self._next_save += config.save_steps
        while steps >= self._next_swap:
            self.draw()
            self._next_swap += config.swap_steps
            drew = True
        return drew

    def act(self, observation: np.ndarray):
        if self.current == SCRIPTED:
            raise ValueError("the scripted opponent reads its env copy: use the batched path "
                             "(PettingZooVecEnv(opponents=..., scripted_opponents=...)), not OpponentPlayer")
        if self.current == RANDOM:
            return self.random_team(np.asarray(observation)[None])[0]
        action, _ = self.policy.predict(observation[None], deterministic=False)
        return action[0]

    def act_batch(self, observations: np.ndarray) -> np.ndarray | None:
        """Stochastic actions of the drawn opponent for a batch of slot-formatted observations
        (one forward for every opponent of every copy); shaped and clipped like ``predict``'s.
        ``None`` while the scripted team is drawn: the env copies' scripted opponents act."""
        if self.current == SCRIPTED:
            return None
        policy = self.policy
        if isinstance(policy, (LearnerOpponents, TeamOpponents, RandomOpponents)):
            return policy(observations)
        return policy_actions(policy, observations)


def policy_actions(policy: ActorCriticPolicy, observations: np.ndarray) -> np.ndarray:
    """Stochastic actions of an SB3 policy for a batch, shaped and clipped as ``predict``'s."""
    actions = sample_actions(policy, torch.as_tensor(observations, device=policy.device)).cpu().numpy()
    space = policy.action_space
    actions = actions.reshape((-1, *space.shape))
    if isinstance(space, gymnasium.spaces.Box):  # as predict: tanh-squashed policies rescale, others clip
        squashed = policy.squash_output
        actions = policy.unscale_action(actions) if squashed else np.clip(actions, space.low, space.high)
    return actions


class TeamOpponents:
    """Per-role SB3 policies playing the opponents: rows ``(copies * opponents, obs)`` are read as
    ``(copies, opponents, obs)``, and opponent ``j`` (the striker, then the goalie) acts with
    policy ``j``, the learner's model for the same role; one forward per role for all copies."""

    def __init__(self, policies: torch.nn.ModuleList):
        self.policies = policies

    def load_state_dict(self, state: dict) -> None:
        self.policies.load_state_dict(state)

    def __call__(self, observations: np.ndarray) -> np.ndarray:
        n = len(self.policies)
        parts = [policy_actions(p, observations[j::n]) for j, p in enumerate(self.policies)]
        actions = np.empty((len(observations), *parts[0].shape[1:]), dtype=parts[0].dtype)
        for j, part in enumerate(parts):
            actions[j::n] = part
        return actions


class LearnerOpponents:
    """An off-policy learner's actor playing the opponents: rows ``(copies * opponents, obs)`` are
    read as ``(copies, opponents, obs)`` (opponent ``j`` in the place of the learner's agent ``j``,
    whose one-hot it carries) and answered with the learner's sampled actions in the env's form.
    The learner's own random streams draw the samples."""

    def __init__(self, learner, actor):
        self.learner, self.actor = learner, actor

    def load_state_dict(self, state: dict) -> None:
        self.actor.load_state_dict(state)

    def __call__(self, observations: np.ndarray) -> np.ndarray:
        learner = self.learner
        n = learner.n_agents
        obs = np.asarray(observations).reshape(-1, n, observations.shape[-1])
        own, learner.actor = learner.actor, self.actor
        try:
            actions = learner.env_actions(learner.act(obs, noise=learner.noise(0)))
        finally:
            learner.actor = own
        return actions.reshape(len(observations), *actions.shape[2:])


def opponent_policy(pool: OpponentPool) -> Callable[[np.ndarray], np.ndarray]:
    """The ``opponent_policy`` of ``PettingZooVecEnv``: the pool's current opponent for all
    opponents of all copies at once (the pool may get its model after the VecEnv is built)."""
    return pool.act_batch


@torch.no_grad()
def sample_actions(policy: ActorCriticPolicy, obs: torch.Tensor) -> torch.Tensor:
    """Actions sampled from an SB3 actor-critic policy (PPO, A2C): the actor alone, no value head.

    The same distributions as ``policy.get_distribution(obs).get_actions()``, without building
    ``torch.distributions`` objects (SB3's ``MultiCategorical`` makes, validates and samples one
    ``Categorical`` per action dimension, several times the cost of the network here):
    categorical choices by the Gumbel-max trick, ``argmax(logits + Gumbel noise)``, Gaussian
    ones as ``mean + std * noise``. Other distributions (gSDE, Bernoulli) go through SB3.
    """
    features = super(ActorCriticPolicy, policy).extract_features(obs, policy.pi_features_extractor)
    latent = policy.mlp_extractor.forward_actor(features)
    dist = policy.action_dist
    if isinstance(dist, (CategoricalDistribution, MultiCategoricalDistribution)):
        logits = policy.action_net(latent)
        gumbel = -torch.log(torch.empty_like(logits).exponential_())
        if isinstance(dist, CategoricalDistribution):
            return torch.argmax(logits + gumbel, dim=1)
        dims = dist.action_dims
        if len(set(dims)) == 1:  # equal choices per dimension (soccer's 3 x 3): one argmax
            return torch.argmax((logits + gumbel).view(len(logits), len(dims), dims[0]), dim=2)
        return torch.stack([torch.argmax(part, dim=1) for part in torch.split(logits + gumbel, dims, dim=1)], dim=1)
    if type(dist) is DiagGaussianDistribution:  # not its tanh-squashed subclass
        mean = policy.action_net(latent)
        return mean + torch.exp(policy.log_std) * torch.randn_like(mean)
    return policy._get_action_dist_from_latent(latent).get_actions(deterministic=False)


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


def scripted_opponents(pool: OpponentPool, opponents):
    """The ``scripted_opponents`` factory of ``PettingZooVecEnv`` for ``pool``: the scripted team
    playing ``opponents`` in each copy when drawn, or ``None`` where ``scripted_ratio`` is 0."""
    if not pool.config.scripted_ratio:
        return None
    from pz_faultyrobots.soccer.scripted import scripted_team

    return functools.partial(scripted_team, agents=tuple(opponents))


def split_teams(possible_agents) -> tuple[list[str], list[str]]:
    """The learner's agents and the opponents'."""
    learners = [a for a in possible_agents if a.startswith(LEARNER_TEAM + "_")]
    if not learners:
        raise ValueError(f"self-play needs a team-based env (soccer twos); agents: {list(possible_agents)}")
    return learners, [a for a in possible_agents if a not in learners]
