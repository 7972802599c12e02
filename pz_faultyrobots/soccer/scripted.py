"""Scripted soccer players, for evaluation and as a self-play opponent: random, a ball-chasing
striker, a goalkeeper.

Each is a callable ``player(observation) -> action`` for one agent of a soccer-twos env, giving
actions in the env's own action type. The heuristics read the true positions from the env
(``env.unwrapped.physics``) rather than from the observation: they are reference opponents, not
policies an agent could run on its rays. Drive faults still reach them through the env.

* :class:`RandomPlayer` — uniform actions from its own seeded generator.
* :class:`StrikerHeuristic` — gets behind the ball on the line to the opponent goal (going
  round it if it is on the wrong side), then drives through it, kicking towards the goal.
* :class:`GoalkeeperHeuristic` — holds a point just in front of its goal, between the ball and
  the goal centre, facing the ball; clears the ball like a striker when it comes close.

:func:`scripted_team` builds a team of them by role.
:func:`play_game` runs one game between any four such callables.
"""

from __future__ import annotations

import math

import numpy as np

from pz_faultyrobots.soccer.arena import PLAYERS
from pz_faultyrobots.soccer.soccer_base import BEHIND_GAP, GUARD_DEPTH, GUARD_TRACK

DEADBAND = 0.3  # continuous command below this magnitude -> "none" for discrete actions


def _wrap(angle: float) -> float:
    return (angle + math.pi) % (2 * math.pi) - math.pi


class RandomPlayer:
    """Uniformly random actions from the agent's action space, seeded."""

    def __init__(self, env, agent: str, seed: int | None = None):
        self.space = env.action_space(agent)
        self.rng = np.random.default_rng(seed)

    def __call__(self, observation=None):
        if hasattr(self.space, "nvec"):
            return self.rng.integers(0, self.space.nvec)
        if hasattr(self.space, "n"):  # Discrete(27): one choice
            return int(self.rng.integers(0, self.space.n))
        return self.rng.uniform(self.space.low, self.space.high).astype(np.float32)


class _Heuristic:
    """Shared geometry and the drive law: move along a world direction, turn to a heading."""

    def __init__(self, env, agent: str):
        if agent not in PLAYERS:
            raise ValueError(f"Unknown player {agent!r}; valid: {', '.join(PLAYERS)}")
        self.env = env.unwrapped
        self.index = PLAYERS.index(agent)
        physics = self.env.physics
        spec = physics.spec
        self.spec = spec
        self.sign = float(physics.attack_sign[self.index])
        self.opponent_goal = np.array([self.sign * spec.half_length, 0.0])
        self.own_goal = -self.opponent_goal
        self.discrete = self.env.action_type != "continuous"
        self.flat = self.env.action_type == "discrete_flat"

    def _pose(self):
        physics = self.env.physics
        pose = physics.players()[self.index]
        return pose[:2], pose[2], physics.ball()[:2]

    def _inside(self, point: np.ndarray) -> np.ndarray:
        margin = self.spec.player_radius + 0.1
        return np.clip(point, [-self.spec.half_length + margin, -self.spec.half_width + margin],
                       [self.spec.half_length - margin, self.spec.half_width - margin])

    def _drive(self, me, yaw, target, face, speed: float = 1.0):
        """Command towards ``target`` (world point) while turning to look at ``face``."""
        offset = target - me
        distance = float(np.hypot(*offset))
        gain = min(1.0, distance / 0.5) * speed
        direction = offset / distance if distance > 1e-6 else np.zeros(2)
        c, s = math.cos(yaw), math.sin(yaw)
        forward = gain * (c * direction[0] + s * direction[1])
        lateral = gain * (-s * direction[0] + c * direction[1])
        look = face - me
        turn = _wrap(math.atan2(look[1], look[0]) - yaw)
        command = np.clip([forward / 0.7, lateral / 0.7, 2.0 * turn], -1.0, 1.0)
        return self._action(command)

    def _action(self, command: np.ndarray):
        if not self.discrete:
            return command.astype(np.float32)
        choice = np.zeros(3, dtype=np.int64)
        choice[command > DEADBAND] = 1
        choice[command < -DEADBAND] = 2
        if self.flat:
            return int(choice[0] * 9 + choice[1] * 3 + choice[2])
        return choice

    def _attack(self, me, yaw, ball):
        """Get behind the ball on its line to the opponent goal, then drive through it."""
        to_goal = self.opponent_goal - ball
        aim = to_goal / max(float(np.hypot(*to_goal)), 1e-6)
        reach = self.spec.player_radius + self.spec.ball_radius
        behind = ball - aim * (reach + BEHIND_GAP)  # the point the env's behind_ball term measures
        rel = me - ball
        along = float(rel @ aim)  # < 0: on our side of the ball
        across = float(rel[0] * aim[1] - rel[1] * aim[0])
        if along < -0.2 and abs(across) < 0.45:
            # Lined up: drive through the ball (forward contact kicks it towards the goal).
            return self._drive(me, yaw, ball + aim * reach, ball)
        if along > -0.2 and abs(across) < reach + 0.6:
            # On the wrong side: go round the ball, on the side we are already on.
            side = 1.0 if across >= 0 else -1.0
            detour = ball + np.array([aim[1], -aim[0]]) * side * (reach + 0.9) - aim * 0.3
            return self._drive(me, yaw, self._inside(detour), ball)
        return self._drive(me, yaw, self._inside(behind), ball)


class StrikerHeuristic(_Heuristic):
    """Chases the ball and pushes it towards the opponent goal."""

    def __call__(self, observation=None):
        me, yaw, ball = self._pose()
        return self._attack(me, yaw, ball)


class GoalkeeperHeuristic(_Heuristic):
    """Guards the goal mouth, facing the ball; clears balls that come within ``reach`` metres."""

    def __init__(self, env, agent: str, reach: float = 4.0, depth: float = GUARD_DEPTH):
        super().__init__(env, agent)
        self.reach = reach
        self.depth = depth

    def __call__(self, observation=None):
        me, yaw, ball = self._pose()
        if float(np.hypot(*(ball - self.own_goal))) < self.reach:
            return self._attack(me, yaw, ball)
        limit = self.spec.goal_half_width - self.spec.player_radius
        guard = np.array([self.own_goal[0] + self.sign * self.depth, np.clip(GUARD_TRACK * ball[1], -limit, limit)])
        return self._drive(me, yaw, guard, ball)


def scripted_team(env, agents) -> dict:
    """The scripted players of ``agents`` on ``env``: a :class:`StrikerHeuristic` for each
    ``*_striker``, a :class:`GoalkeeperHeuristic` for each ``*_goalie`` (the tournament's
    ``scripted`` team; a self-play pool's scripted opponent, built in each env copy)."""
    roles = {"striker": StrikerHeuristic, "goalie": GoalkeeperHeuristic}
    team = {}
    for agent in agents:
        role = agent.rsplit("_", 1)[-1]
        if role not in roles:
            raise ValueError(f"{agent!r} is not a soccer player; valid: {', '.join(PLAYERS)}")
        team[agent] = roles[role](env, agent)
    return team


def play_game(env, players: dict, seed: int | None = None) -> dict:
    """Play one game; ``players`` maps each agent to a callable. Returns score and winner.

    ``winner`` is ``"blue"``, ``"purple"`` or ``None`` (a draw at ``max_cycles``).
    """
    observations, _ = env.reset(seed=seed)
    steps = 0
    while env.agents:
        actions = {agent: players[agent](observations[agent]) for agent in env.agents}
        observations, _, _, _, _ = env.step(actions)
        steps += 1
    score = dict(env.unwrapped.score)
    winner = None if score["blue"] == score["purple"] else max(score, key=score.get)
    return {"score": score, "winner": winner, "steps": steps}
