"""MAPPO — multi-agent PPO with a centralised critic (Yu et al. 2022, "The Surprising Effectiveness
of PPO in Cooperative Multi-Agent Games"), the simultaneous-update reference of HAPPO and HATRPO.

Every agent's actor maximises PPO's clipped surrogate ``min(r A, clip(r, 1 ± ε) A)`` with
``r = π_new(a_i | o_i) / π_old(a_i | o_i)``, all agents at once on the same rollout and the same
advantages (GAE on the centralised ``V(s)``; see :mod:`baselines.common.onpolicy`), ``ppo_epochs``
epochs of ``actor_minibatches`` minibatches, each agent's gradient norm clipped. By default every
agent has its own actor; ``share_actor`` (``--algo-share-actor``) gives all agents one, as HARL's
MaMuJoCo MAPPO config (``share_param: true``; agents with fewer observations are zero-padded).

The loss of a minibatch: with one shared actor, the mean of ``−min(r A, clip(r, 1 ± ε) A)`` over
the samples of **all** agents together (HARL's ``MAPPO.share_param_train``,
``harl/algorithms/actors/mappo.py``, concatenates the agents' minibatches into one batch and takes
its mean), one gradient-norm clip over the shared network; with an actor per agent, the sum of the
agents' own mean losses: the agents' parameters are disjoint, so agent ``i``'s gradient is that of
its own mean loss (as HARL's ``MAPPO.train`` of each agent's actor on its own), each clipped on
its own. (The sum of the agents' means on a shared actor would be ``n`` times HARL's gradient.)

Defaults are HARL's ``tuned_configs/mamujoco/Ant-v2-4x2/mappo/config.json`` (clip 0.1, 5 epochs,
1 minibatch, no entropy bonus) except ``share_actor``, which is off so that the three learners
differ only in how the agents are updated.
"""

from __future__ import annotations

import sys

import torch

# MAPPOConfig is defined with the other configs, where the command line reads it without torch
from baselines.common.config import MAPPOConfig
from baselines.common.learner import LearnerSpec
from baselines.common.loop import train_learner
from baselines.common.onpolicy import OnPolicyLearner, spec_of, venv_state  # noqa: F401


class MAPPO(OnPolicyLearner):
    """All agents' actors updated together on the clipped surrogate."""

    CONFIG = MAPPOConfig

    def __init__(self, config: MAPPOConfig, spec: LearnerSpec, seed: int = 0, device: str = "cpu"):
        self.share_actor = config.share_actor
        super().__init__(config, spec, seed, device)

    def update_actors(self, obs, actions, advantages) -> dict:
        c, n = self.config, self.n_agents
        with torch.no_grad():
            old_log_prob, _ = self.log_prob_entropy(self.distribution(obs), actions)
        total, ratios = 0.0, []
        for _ in range(c.ppo_epochs):
            for index in self._minibatches(obs.shape[1], c.actor_minibatches):
                log_prob, entropy = self.log_prob_entropy(self.distribution(obs[:, index]), actions[:, index])
                ratio = torch.exp(log_prob - old_log_prob[:, index])
                surrogate = self.ppo_surrogate(ratio, advantages[:, index])
                per_agent = -(surrogate.mean(1) + c.entropy_coef * entropy.mean(1))  # each agent's mean loss
                # one shared actor: the mean over every agent's samples; own actors: the sum of the
                # agents' means, so that each agent's gradient is that of its own mean loss
                loss = per_agent.mean() if self.share_actor else per_agent.sum()
                self.actor_opt.zero_grad(set_to_none=True)
                loss.backward()
                if self.share_actor:
                    torch.nn.utils.clip_grad_norm_(self.member_parameters(0), c.max_grad_norm)
                else:
                    for i in range(n):
                        torch.nn.utils.clip_grad_norm_(self.member_parameters(i), c.max_grad_norm)
                self.actor_opt.step()
                total += per_agent.mean().item()
                ratios.append(ratio.detach().mean().item())
        return {"train/policy_loss": total / (c.ppo_epochs * c.actor_minibatches),
                "train/ratio": sum(ratios) / len(ratios)}


def make_learner(config: MAPPOConfig, venv, seed: int = 0, device: str = "cpu") -> MAPPO:
    """A learner sized for ``venv`` (a ``PettingZooVecEnv`` made with ``state=True``)."""
    return MAPPO(config, spec_of(venv), seed=seed, device=device)


def load_learner(path: str, device: str = "cpu") -> MAPPO:
    return MAPPO.load(path, device=device)


#: Self-play can play snapshots of this learner's ``actor``.
HAS_ACTOR = True


def train(config: MAPPOConfig, env_fns, total_steps: int, seed: int = 0, device: str = "cpu"):
    """Train for ``total_steps`` steps of each env copy made by ``env_fns``; returns the learner
    and the episode returns (the library entry point; the CLI's runs use the run driver)."""
    return train_learner(sys.modules[__name__], config, env_fns, total_steps, seed, device)
