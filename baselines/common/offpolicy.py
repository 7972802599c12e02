"""The off-policy learners' family (MADDPG, MQF, MAAC): their config (defined in
:mod:`baselines.common.config`, exported here) and the half of the learner protocol
(:mod:`baselines.common.learner`) they share — a joint replay buffer filled at every env step,
Gaussian exploration noise annealed over env steps, ``updates_per_step`` gradient steps per step,
and the demonstration loss of a warm-started actor.
"""

from __future__ import annotations

import numpy as np
import torch

from baselines.common.buffers import JointReplayBuffer
from baselines.common.config import OffPolicyBase, OffPolicyConfig  # noqa: F401 (defined with the other configs)
from baselines.common.learner import Learner, LearnerSpec


class OffPolicyLearner(Learner):
    """The off-policy half of the protocol: exploration schedule, replay, demonstrations.

    Subclasses set ``CONFIG`` and ``STATE``, call :meth:`_setup` first in ``__init__`` and
    :meth:`_make_buffer`, and implement ``act``, ``random_actions``, ``update`` (and
    ``env_actions`` for discrete actions).
    """

    def _setup(self, config, spec: LearnerSpec, seed: int, device: str, stream: int) -> None:
        super()._setup(config, spec, seed, device, stream)
        self.demonstrations = None  # (obs, actions, weight) of keep_demonstrations

    # -- demonstrations ----------------------------------------------------------------------
    def keep_demonstrations(self, obs: torch.Tensor, actions: torch.Tensor, weight: float) -> None:
        """Keep ``(agents, n, ...)`` demonstrations (:func:`baselines.common.demonstrations.learner_rows`)
        for :meth:`demo_loss`: the actors' loss gains ``weight`` × their negative log-likelihood."""
        self.demonstrations = (obs, actions, float(weight))

    def demo_loss(self) -> torch.Tensor | None:
        """``weight`` × the actors' mean negative log-likelihood of a minibatch (``batch_size``) of
        the kept demonstrations, or None without them: the demonstration-augmented actor loss of
        DAPG (Rajeswaran et al. 2018) and TD3+BC (Fujimoto & Gu 2021), which keeps a cloned actor
        near its teacher while the critics' gradient moves it."""
        if self.demonstrations is None or not self.demonstrations[2]:
            return None
        obs, actions, weight = self.demonstrations
        index = torch.randint(obs.shape[1], (self.config.batch_size,), generator=self.generator, device=self.device)
        return -weight * self.demo_log_prob(obs[:, index], actions[:, index]).mean()

    def _make_buffer(self, act_dim: int) -> None:
        self.buffer = JointReplayBuffer(self.config.buffer_size, self.n_agents, self.obs_dim, act_dim,
                                        state_dim=self.state_dim)

    # -- acting ----------------------------------------------------------------------------
    def noise(self, step: int) -> float:
        """Exploration noise std at env step ``step``: annealed linearly, then constant."""
        c = self.config
        fraction = min(1.0, step / max(1, c.noise_anneal_steps))
        return c.noise_start + fraction * (c.noise_end - c.noise_start)

    def updates_due(self, step: int, n_copies: int) -> int:
        """Gradient updates after loop step ``step`` (an env step of each of ``n_copies`` copies):
        ``updates_per_step`` at every step by default."""
        return self.config.updates_per_step

    # -- replay ----------------------------------------------------------------------------
    def observe(self, obs, actions, rewards, next_obs, terminated, state=None, next_state=None, ended=None) -> None:
        """Store one joint transition per env copy; rewards are scaled by ``reward_scale``
        (``ended``, the copies whose episode ended either way, is for on-policy learners)."""
        rewards = self.config.reward_scale * np.asarray(rewards)
        if self.state_dim:
            self.buffer.add(obs, actions, rewards, next_obs, terminated, state, next_state)
        else:
            self.buffer.add(obs, actions, rewards, next_obs, terminated)
