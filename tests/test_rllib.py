"""RLlib's multi-agent PPO example (``examples/rllib_ppo.py``) at a tiny budget.

RLlib pins ``gymnasium==1.2.2``, so these run in an environment of their own: ``make test-rllib``
(``.venv-rllib``); ``make test`` leaves them out (marker ``rllib``)."""

import math
import os
import sys

import pytest

pytestmark = pytest.mark.rllib
pytest.importorskip("ray.rllib", reason="RLlib is not installed: make test-rllib builds its own environment")
sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", "examples"))
import rllib_ppo  # noqa: E402


@pytest.mark.parametrize("partition, policies, modules", [
    ("4x2", "shared", ["shared"]),
    ("4x2", "per-agent", [f"agent_{i}" for i in range(4)]),
    # one module for 8x1's hips (29 values) and ankles (32): padding gives them one space
    ("8x1", "shared", ["shared"]),
])
def test_ppo_trains_on_faulty_ant_with_the_leg_dying_halfway(partition, policies, modules):
    result = rllib_ppo.main(["--tiny", "--partition", partition, "--policies", policies])  # 2 iterations
    assert result["fault"] == "dead(leg_1, start_episode=9)"
    assert sorted(result["modules"]) == sorted(modules)
    steps = [h["env_steps"] for h in result["history"]]
    assert steps == [rllib_ppo.BATCH_EPISODES * 100, 2 * rllib_ppo.BATCH_EPISODES * 100]
    assert all(math.isfinite(h["return"]) for h in result["history"])


def test_one_module_for_agents_of_two_spaces_needs_the_padding():
    """Without ``pad_observations`` RLlib refuses a shared module on 8x1, as a user first meets it."""
    original = rllib_ppo.env_kwargs

    def unpadded(*args, **kwargs):
        env_id, kwargs = original(*args, **kwargs)
        return env_id, {**kwargs, "pad_observations": False}

    rllib_ppo.env_kwargs = unpadded
    try:
        with pytest.raises(Exception, match="observation space|same ModuleID"):
            rllib_ppo.main(["--partition", "8x1", "--policies", "shared", "--iterations", "1"])
    finally:
        rllib_ppo.env_kwargs = original


def test_ppo_self_plays_soccer_per_player_and_reports_each_module():
    result = rllib_ppo.main(["--env", "soccer", "--policies", "per-agent", "--iterations", "1"])
    assert result["fault"] is None
    returns = result["history"][0]["module_returns"]
    assert sorted(returns) == ["blue_goalie", "blue_striker", "purple_goalie", "purple_striker"]
    assert all(math.isfinite(r) for r in returns.values())
