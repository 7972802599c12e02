"""Soccer twos: a 2v2 MuJoCo soccer game. Documentation: :mod:`pz_faultyrobots.soccer.soccer_twos`."""

from pz_faultyrobots.soccer.arena import PLAYERS, TEAMS
from pz_faultyrobots.soccer.soccer_twos import SoccerTwosEnv

__all__ = ["PLAYERS", "TEAMS", "SoccerTwosEnv"]
