"""A2C (Mnih et al. 2016, synchronous) from Stable-Baselines3, one policy shared by all agents.

Defaults are SB3's ``A2C`` defaults (RMSprop, 5-step rollouts, as OpenAI Baselines' ``a2c``).
"""

from __future__ import annotations

import dataclasses

from baselines.common.config import EnvConfig, EnvDims, RunConfig, option, parse_sizes, sb3_memory, validate
from baselines.common.sb3_runner import train_sb3
from baselines.common.selfplay import SelfPlayConfig


@dataclasses.dataclass
class A2CConfig:
    """A2C hyperparameters (SB3 names and defaults)."""

    learning_rate: float = option(7e-4, "RMSprop step size", low=0.0, low_open=True)
    n_steps: int = option(5, "env steps per slot between updates", low=1)
    gamma: float = option(0.99, "discount factor", low=0.0, high=1.0)
    gae_lambda: float = option(1.0, "GAE lambda (1: plain n-step returns)", low=0.0, high=1.0)
    ent_coef: float = option(0.0, "entropy bonus weight", low=0.0)
    vf_coef: float = option(0.5, "value loss weight", low=0.0)
    max_grad_norm: float = option(0.5, "gradient clipping norm", low=0.0, low_open=True)
    use_rms_prop: bool = option(True, "RMSprop (as the paper) instead of Adam")
    normalize_advantage: bool = option(False, "normalise advantages per update")
    net_arch: str = option("64,64", "hidden layer sizes of the policy and value networks")

    STRUCTURE = ("net_arch", "use_rms_prop")

    def __post_init__(self):
        validate(self)
        parse_sizes("net_arch", self.net_arch)

    def memory(self, dims: EnvDims) -> list[tuple[str, int]]:
        return sb3_memory(self, dims)


def train(config: A2CConfig, env: EnvConfig, run: RunConfig, selfplay: SelfPlayConfig | None = None,
          given: set[str] | None = None) -> str:
    """Train A2C; returns the run directory (``given``: see :func:`~baselines.common.sb3_runner.train_sb3`)."""
    from stable_baselines3 import A2C

    return train_sb3(A2C, "a2c", config, env, run, {"net_arch": list(parse_sizes("net_arch", config.net_arch))},
                     selfplay, given)
