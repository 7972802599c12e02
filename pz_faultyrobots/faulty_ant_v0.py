"""Version shim of the faulty ant (PettingZoo convention): ``env``, ``parallel_env``, ``raw_env``."""

from pettingzoo.utils.conversions import parallel_to_aec, parallel_to_aec_wrapper

from pz_faultyrobots.ant.faulty_ant import PAPER_R1, PAPER_R2, FaultyAntEnv
from pz_faultyrobots.ant.faulty_ant import __doc__  # noqa: F401  (the documentation page)

__all__ = ["PAPER_R1", "PAPER_R2", "env", "parallel_env", "raw_env"]

parallel_env = FaultyAntEnv


def raw_env(**kwargs):
    """The AEC form of the env, without wrappers."""
    return parallel_to_aec_wrapper(FaultyAntEnv(**kwargs))


def env(**kwargs):
    """The AEC form of the env with PettingZoo's order-enforcing wrapper."""
    return parallel_to_aec(FaultyAntEnv(**kwargs))
