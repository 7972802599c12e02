"""Version shim of soccer twos (PettingZoo convention): ``env``, ``parallel_env``, ``raw_env``."""

from pettingzoo.utils.conversions import parallel_to_aec, parallel_to_aec_wrapper

from pz_faultyrobots.soccer.soccer_twos import SoccerTwosEnv
from pz_faultyrobots.soccer.soccer_twos import __doc__  # noqa: F401  (the documentation page)

__all__ = ["env", "parallel_env", "raw_env"]

parallel_env = SoccerTwosEnv


def raw_env(**kwargs):
    """The AEC form of the env, without wrappers."""
    return parallel_to_aec_wrapper(SoccerTwosEnv(**kwargs))


def env(**kwargs):
    """The AEC form of the env with PettingZoo's order-enforcing wrapper."""
    return parallel_to_aec(SoccerTwosEnv(**kwargs))
