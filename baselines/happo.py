"""HAPPO — heterogeneous-agent PPO (Kuba et al. 2022, "Trust Region Policy Optimisation in
Multi-Agent Reinforcement Learning", ICLR; Zhong et al. 2024, "Heterogeneous-Agent Reinforcement
Learning", JMLR; the HARL code, ``harl/algorithms/actors/happo.py`` and
``harl/runners/on_policy_ha_runner.py``).

Each update draws a fresh random permutation ``i_1 … i_n`` of the agents (``fixed_order`` keeps
``0 … n−1``) and updates them **one after another** on the same rollout. Agent ``i_m`` maximises
the clipped surrogate of the advantage weighted by what the agents before it have already changed::

    M_{i_m} = Π_{k<m} π^{new}_{i_k}(a_{i_k} | o_{i_k}) / π^{old}_{i_k}(a_{i_k} | o_{i_k}),
    L_{i_m} = E[ M_{i_m} · min(r A, clip(r, 1 ± ε) A) ],   r = π_{i_m}(a_{i_m} | o_{i_m}) / π^{old}_{i_m},

``π^{old}`` the policies that collected the rollout, ``π^{new}_{i_k}`` agent ``i_k``'s policy
after its update (``M_{i_1} = 1``); ``M`` multiplies the clipped term from outside, as HARL. The
advantages are GAE on the centralised ``V(s)`` (:mod:`baselines.common.onpolicy`), normalised
over the rollout. Defaults: HARL's ``tuned_configs/mamujoco/Ant-v2-4x2/happo/config.json``
(clip 0.1, 5 epochs, 1 minibatch, no entropy bonus).

``factors`` and ``order`` keep the last update's ``M`` of every agent and its permutation.
"""

from __future__ import annotations

import sys

import torch

# HAPPOConfig is defined with the other configs, where the command line reads it without torch
from baselines.common.config import HAPPOConfig
from baselines.common.learner import LearnerSpec
from baselines.common.loop import train_learner
from baselines.common.onpolicy import OnPolicyLearner, spec_of, venv_state  # noqa: F401


class HAPPO(OnPolicyLearner):
    """Agents updated in a random order, each on the advantage weighted by ``M``."""

    CONFIG = HAPPOConfig

    def __init__(self, config: HAPPOConfig, spec: LearnerSpec, seed: int = 0, device: str = "cpu"):
        super().__init__(config, spec, seed, device)
        self.factors, self.order = None, None

    def update_actors(self, obs, actions, advantages) -> dict:
        c, n, batch = self.config, self.n_agents, obs.shape[1]
        with torch.no_grad():
            old_log_prob, _ = self.log_prob_entropy(self.distribution(obs), actions)  # (agents, B)
        factor = torch.ones(batch, device=self.device)
        self.order, self.factors = self._agent_order(), torch.ones(n, batch, device=self.device)
        total, ratios = 0.0, []
        for i in self.order:
            self.factors[i] = factor
            params = self.member_parameters(i)
            for _ in range(c.ppo_epochs):
                for index in self._minibatches(batch, c.actor_minibatches):
                    log_prob, entropy = self.log_prob_entropy(self.distribution(obs[i, index], agent=i), actions[i, index])
                    ratio = torch.exp(log_prob - old_log_prob[i, index])
                    surrogate = factor[index] * self.ppo_surrogate(ratio, advantages[i, index])
                    loss = -(surrogate.mean() + c.entropy_coef * entropy.mean())
                    self.actor_opt.zero_grad(set_to_none=True)  # the others have no gradient: Adam skips them
                    loss.backward()
                    torch.nn.utils.clip_grad_norm_(params, c.max_grad_norm)
                    self.actor_opt.step()
                    total += loss.item()
                    ratios.append(ratio.detach().mean().item())
            with torch.no_grad():
                new_log_prob, _ = self.log_prob_entropy(self.distribution(obs[i], agent=i), actions[i])
                factor = factor * torch.exp(new_log_prob - old_log_prob[i])
        updates = n * c.ppo_epochs * c.actor_minibatches
        return {"train/policy_loss": total / updates, "train/ratio": sum(ratios) / len(ratios),
                "train/factor": factor.mean().item()}


def make_learner(config: HAPPOConfig, venv, seed: int = 0, device: str = "cpu") -> HAPPO:
    """A learner sized for ``venv`` (a ``PettingZooVecEnv`` made with ``state=True``)."""
    return HAPPO(config, spec_of(venv), seed=seed, device=device)


def load_learner(path: str, device: str = "cpu") -> HAPPO:
    return HAPPO.load(path, device=device)


#: Self-play can play snapshots of this learner's ``actor``.
HAS_ACTOR = True


def train(config: HAPPOConfig, env_fns, total_steps: int, seed: int = 0, device: str = "cpu"):
    """Train for ``total_steps`` steps of each env copy made by ``env_fns``; returns the learner
    and the episode returns (the library entry point; the CLI's runs use the run driver)."""
    return train_learner(sys.modules[__name__], config, env_fns, total_steps, seed, device)
