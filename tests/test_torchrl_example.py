"""TorchRL's multi-agent PPO example through ``PettingZooWrapper`` at a tiny budget."""

import json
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
def test_trains_with_one_group_per_kind_and_the_leg_dies_halfway(partition, groups, capsys, tmp_path):
    # two rollouts of 10 episodes: leg_1 dies from the env's episode 11 on (episode 0 is the
    # collector's first reset), so the training episodes split 10 healthy, 10 faulty
    result = torchrl_mappo.main(["--tiny", "--partition", partition,  # 2000 frames, 1 episode
                                 "--robustness", str(tmp_path / "robustness")])
    assert result["groups"] == groups
    assert result["frames"] == 2000
    assert result["fault"] == "dead(leg_1, start_episode=11)"
    assert result["train_episodes"] == {"healthy": 10, "faulty": 10}
    for key in ("train_before_fault", "train_after_fault", "eval_healthy", "eval_faulty"):
        assert math.isfinite(result[key])
    assert result["eval_healthy"] != result["eval_faulty"]
    assert f"faulty ant {partition}: groups" in capsys.readouterr().out
    record = json.loads((tmp_path / "robustness" / "robustness.json").read_text())["policies"][0]
    assert record["policy"] == "torchrl_mappo" and len(record["conditions"]) == 30  # the test split
    assert (record["score"] is None) == (record["healthy"]["mean_return"] <= 0)


@pytest.mark.parametrize("partition", ["4x2", "8x1"])
def test_a_torchrl_policy_as_a_robustness_callable_acts_as_torchrl_does(partition):
    """The callable's actions, from observation dicts, against the policy run by TorchRL itself
    on its own env's tensordict (the groups' agents stacked as TorchRL stacks them)."""
    import numpy as np
    import torch
    from tensordict.nn import TensorDictSequential
    from torchrl.envs.utils import ExplorationType, set_exploration_type

    from baselines import robustness

    torch.manual_seed(0)
    env = torchrl_mappo.make_env(partition, [], seed=3)
    policy = TensorDictSequential(*(torchrl_mappo.group_modules(env, g)[0] for g in env.group_map))
    td = env.rollout(5, policy=policy)  # TorchRL's own observations, five steps in
    with torch.no_grad(), set_exploration_type(ExplorationType.DETERMINISTIC):
        theirs = policy(td.clone())
    act = robustness.tensordict_policy(policy, env.group_map)
    observations = {a: td[g, "observation"][:, i].numpy() for g, agents in env.group_map.items()
                    for i, a in enumerate(agents)}
    ours = act(observations)
    for g, agents in env.group_map.items():
        for i, a in enumerate(agents):
            np.testing.assert_array_equal(ours[a], theirs[g, "action"][:, i].numpy())
