"""PPO (Schulman et al. 2017) from Stable-Baselines3, one policy shared by all agents.

Defaults are SB3's ``PPO`` defaults (themselves those of OpenAI Baselines' ``ppo2`` for MuJoCo
control). ``n_steps`` is per slot: with 4 copies of a 4-agent env an update sees ``16 × n_steps``
transitions, collected in ``4 × n_steps`` env steps.
"""

from __future__ import annotations

import dataclasses

from baselines.common.config import EnvConfig, EnvDims, RunConfig, option, parse_sizes, sb3_memory, validate
from baselines.common.sb3_runner import train_sb3
from baselines.common.selfplay import SelfPlayConfig


@dataclasses.dataclass
class PPOConfig:
    """PPO hyperparameters (SB3 names and defaults)."""

    learning_rate: float = option(3e-4, "Adam step size", low=0.0, low_open=True)
    n_steps: int = option(2048, "env steps per slot between updates", low=1)
    batch_size: int = option(64, "minibatch size (SB3 needs at least 2)", low=2)
    n_epochs: int = option(10, "passes over each rollout", low=1)
    gamma: float = option(0.99, "discount factor", low=0.0, high=1.0)
    gae_lambda: float = option(0.95, "GAE lambda", low=0.0, high=1.0)
    clip_range: float = option(0.2, "policy ratio clipping", low=0.0, low_open=True)
    ent_coef: float = option(0.0, "entropy bonus weight", low=0.0)
    vf_coef: float = option(0.5, "value loss weight", low=0.0)
    max_grad_norm: float = option(0.5, "gradient clipping norm", low=0.0, low_open=True)
    net_arch: str = option("64,64", "hidden layer sizes of the policy and value networks")

    STRUCTURE = ("net_arch",)

    def __post_init__(self):
        validate(self)
        parse_sizes("net_arch", self.net_arch)

    def check(self, dims: EnvDims) -> None:
        """SB3's PPO normalises advantages over a rollout: each model's holds more than one step."""
        slots = dims.copies * dims.n_agents // dims.models
        if self.n_steps * slots < 2:
            raise ValueError(f"n_steps x n_envs must be more than 1 for each PPO model (it normalises advantages "
                             f"over its rollout): n_steps {self.n_steps} x n_envs {dims.copies} in "
                             f"{'independent' if dims.models > 1 else 'shared'} mode")

    def memory(self, dims: EnvDims) -> list[tuple[str, int]]:
        return sb3_memory(self, dims)


def train(config: PPOConfig, env: EnvConfig, run: RunConfig, selfplay: SelfPlayConfig | None = None,
          given: set[str] | None = None) -> str:
    """Train PPO; returns the run directory (``given``: see :func:`~baselines.common.sb3_runner.train_sb3`)."""
    from stable_baselines3 import PPO

    return train_sb3(PPO, "ppo", config, env, run, {"net_arch": list(parse_sizes("net_arch", config.net_arch))},
                     selfplay, given)
