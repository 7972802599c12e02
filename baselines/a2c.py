"""A2C (Mnih et al. 2016, synchronous) from Stable-Baselines3, one policy shared by all agents.

Defaults are SB3's ``A2C`` defaults (RMSprop, 5-step rollouts, as OpenAI Baselines' ``a2c``).
"""

from __future__ import annotations

# A2CConfig is defined with the other configs, where the command line reads it without torch
from baselines.common.config import A2CConfig, EnvConfig, RunConfig, parse_sizes
from baselines.common.sb3_runner import train_sb3
from baselines.common.selfplay import SelfPlayConfig


def train(config: A2CConfig, env: EnvConfig, run: RunConfig, selfplay: SelfPlayConfig | None = None,
          given: set[str] | None = None) -> str:
    """Train A2C; returns the run directory (``given``: see :func:`~baselines.common.sb3_runner.train_sb3`)."""
    from stable_baselines3 import A2C

    return train_sb3(A2C, "a2c", config, env, run, {"net_arch": list(parse_sizes("net_arch", config.net_arch))},
                     selfplay, given)
