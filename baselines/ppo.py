"""PPO (Schulman et al. 2017) from Stable-Baselines3, one policy shared by all agents.

Defaults are SB3's ``PPO`` defaults (themselves those of OpenAI Baselines' ``ppo2`` for MuJoCo
control). ``n_steps`` is per slot: with 4 copies of a 4-agent env an update sees ``16 × n_steps``
transitions, collected in ``4 × n_steps`` env steps.
"""

from __future__ import annotations

# PPOConfig is defined with the other configs, where the command line reads it without torch
from baselines.common.config import EnvConfig, PPOConfig, RunConfig, parse_sizes
from baselines.common.sb3_runner import train_sb3
from baselines.common.selfplay import SelfPlayConfig


def train(config: PPOConfig, env: EnvConfig, run: RunConfig, selfplay: SelfPlayConfig | None = None,
          given: set[str] | None = None) -> str:
    """Train PPO; returns the run directory (``given``: see :func:`~baselines.common.sb3_runner.train_sb3`)."""
    from stable_baselines3 import PPO

    return train_sb3(PPO, "ppo", config, env, run, {"net_arch": list(parse_sizes("net_arch", config.net_arch))},
                     selfplay, given)
