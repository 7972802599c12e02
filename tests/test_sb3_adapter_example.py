"""The SB3 adapter example at a tiny budget: fixed scripted opponents per copy, the global state."""

import os
import sys

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", "examples"))
import sb3_adapter  # noqa: E402

import pz_faultyrobots  # noqa: E402
from pz_faultyrobots.wrappers.sb3 import PettingZooVecEnv  # noqa: E402


def test_trains_and_plays_the_scripted_team(capsys):
    record = sb3_adapter.main(["--tiny"])  # 512 steps, 2 copies, 2 games
    assert sum(record.values()) == 2
    out = capsys.readouterr().out
    assert "4 slots (2 copies x 2 blue players), 83 observation values" in out and "global state of 37" in out


def test_an_others_factory_gives_each_copy_players_of_its_own():
    """Scripted players read their copy's positions: the factory runs once per copy, on it."""
    seen = []

    def factory(env):
        seen.append(env)
        return sb3_adapter.scripted_purple(env)

    venv = PettingZooVecEnv([sb3_adapter.make_env] * 3, agents=sb3_adapter.BLUE, others=factory)
    assert len(seen) == 3 and len({id(e) for e in seen}) == 3
    assert [r.env for r in venv.runners] == seen
    for runner, env in zip(venv.runners, seen):
        assert all(player.env is env for player in runner.others.values())
    venv.reset()
    venv.step(np.zeros((venv.num_envs, 3), dtype=np.int64))
    venv.close()
    probe = pz_faultyrobots.make("soccer_twos-v0")
    assert probe.possible_agents[2:] == ["purple_striker", "purple_goalie"]
