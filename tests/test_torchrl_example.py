"""TorchRL's multi-agent PPO example through ``PettingZooWrapper`` at a tiny budget."""

import math
import os
import sys

import pytest

pytest.importorskip("torchrl", reason="TorchRL is not installed (pip install -e '.[test]')")
sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", "examples"))
import torchrl_mappo  # noqa: E402


@pytest.mark.parametrize("partition, groups", [
    ("4x2", {"hip_ankle": ["agent_0", "agent_1", "agent_2", "agent_3"]}),
    # 8x1's agents alternate hip_1, ankle_1, hip_2, ... (the env's partition table): TorchRL's
    # default grouping by name would stack a 29-value and a 32-value observation and fail
    ("8x1", {"hip": ["agent_0", "agent_2", "agent_4", "agent_6"], "ankle": ["agent_1", "agent_3", "agent_5", "agent_7"]}),
])
def test_trains_with_one_group_per_kind_and_the_leg_dies_halfway(partition, groups, capsys):
    # two rollouts of 10 episodes: leg_1 dies from the env's episode 11 on (episode 0 is the
    # collector's first reset), so the training episodes split 10 healthy, 10 faulty
    result = torchrl_mappo.main(["--partition", partition, "--frames", "2000", "--episodes", "1"])
    assert result["groups"] == groups
    assert result["frames"] == 2000
    assert result["fault"] == "dead(leg_1, start_episode=11)"
    assert result["train_episodes"] == {"healthy": 10, "faulty": 10}
    for key in ("train_before_fault", "train_after_fault", "eval_healthy", "eval_faulty"):
        assert math.isfinite(result[key])
    assert result["eval_healthy"] != result["eval_faulty"]
    assert f"faulty ant {partition}: groups" in capsys.readouterr().out
