"""PPO (Schulman et al. 2017) from Stable-Baselines3, one policy shared by all agents.

Defaults are SB3's ``PPO`` defaults (themselves those of OpenAI Baselines' ``ppo2`` for MuJoCo
control). ``n_steps`` is per slot: with 4 copies of a 4-agent env an update sees ``16 × n_steps``
transitions.
"""

from __future__ import annotations

import dataclasses

from baselines.common.config import EnvConfig, RunConfig, option
from baselines.common.sb3_runner import net_arch, train_sb3
from baselines.common.selfplay import SelfPlayConfig


@dataclasses.dataclass
class PPOConfig:
    """PPO hyperparameters (SB3 names and defaults)."""

    learning_rate: float = option(3e-4, "Adam step size")
    n_steps: int = option(2048, "env steps per slot between updates")
    batch_size: int = option(64, "minibatch size")
    n_epochs: int = option(10, "passes over each rollout")
    gamma: float = option(0.99, "discount factor")
    gae_lambda: float = option(0.95, "GAE lambda")
    clip_range: float = option(0.2, "policy ratio clipping")
    ent_coef: float = option(0.0, "entropy bonus weight")
    vf_coef: float = option(0.5, "value loss weight")
    max_grad_norm: float = option(0.5, "gradient clipping norm")
    net_arch: str = option("64,64", "hidden layer sizes of the policy and value networks")


def train(config: PPOConfig, env: EnvConfig, run: RunConfig, selfplay: SelfPlayConfig | None = None) -> str:
    """Train PPO; returns the run directory."""
    from stable_baselines3 import PPO

    return train_sb3(PPO, "ppo", config, env, run, {"net_arch": net_arch(config.net_arch)}, selfplay)
