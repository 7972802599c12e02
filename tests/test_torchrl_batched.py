"""A batched env as one TorchRL env (``pz_faultyrobots.contrib.torchrl.BatchedTorchRLEnv``): TorchRL's
own spec check, and the same numbers as the package's single PettingZoo envs, step by step, across
the copies' resets (the true last observations in ``next``, the new episodes' first after
TorchRL's ``_reset``), with one group (4x2) and two of different sizes (8x1's hips and ankles)."""

import numpy as np
import pytest

pytest.importorskip("torchrl", reason="TorchRL is not installed (pip install -e '.[clients]')")
import torch  # noqa: E402
from torchrl.envs.utils import check_env_specs  # noqa: E402

import pz_faultyrobots  # noqa: E402
from pz_faultyrobots.contrib.torchrl import BatchedTorchRLEnv  # noqa: E402
from pz_faultyrobots.faulty_ant_v0 import PAPER_R2  # noqa: E402


@pytest.mark.parametrize("partition", ["4x2", "8x1"])
def test_specs_and_the_single_envs_numbers_across_resets(partition):
    n, seed, steps = 3, 7, 13
    kw = {"partition": partition, **PAPER_R2, "max_cycles": 5, "faults": ["dead(leg_1, start_episode=1)"],
          "observation_dtype": "float32"}
    check_env_specs(BatchedTorchRLEnv(pz_faultyrobots.make_batched("faulty_ant-v0", num_envs=n, **kw)))
    env = BatchedTorchRLEnv(pz_faultyrobots.make_batched("faulty_ant-v0", num_envs=n, **kw))  # episodes from 0
    singles = [pz_faultyrobots.make("faulty_ant-v0", **kw) for _ in range(n)]
    agents = singles[0].possible_agents
    expected = [s.reset(seed=seed + c)[0] for c, s in enumerate(singles)]
    env.set_seed(seed)
    td = env.reset()
    rng = np.random.default_rng(0)
    ended = 0
    for _ in range(steps):
        for c in range(n):
            for group, members in env.group_map.items():
                for i, agent in enumerate(members):
                    np.testing.assert_array_equal(td[group, "observation"][c, i].numpy(), expected[c][agent])
        actions = {a: rng.uniform(-1, 1, (n,) + singles[0].action_space(a).shape).astype(np.float32) for a in agents}
        for group, members in env.group_map.items():
            td[group, "action"] = torch.as_tensor(np.stack([actions[a] for a in members], axis=1))
        td, root = env.step_and_maybe_reset(td)
        for c, single in enumerate(singles):
            obs, rewards, terminations, truncations, _ = single.step({a: actions[a][c] for a in agents})
            for group, members in env.group_map.items():
                for i, agent in enumerate(members):
                    np.testing.assert_array_equal(td["next", group, "observation"][c, i].numpy(), obs[agent])
                    assert td["next", group, "reward"][c, i, 0].item() == pytest.approx(rewards[agent], abs=1e-6)
                    assert td["next", group, "truncated"][c, i, 0].item() == truncations[agent]
            done = any(terminations.values()) or any(truncations.values())
            assert td["next", "done"][c, 0].item() == done
            if done:
                ended += 1
                obs, _ = single.reset()
            expected[c] = obs
        td = root
    assert ended == 2 * n  # every copy's episodes ended at steps 5 and 10, and the fault came on


def test_a_warp_batched_env_is_a_torchrl_env_on_its_device():
    pytest.importorskip("mujoco_warp", reason="MuJoCo Warp is not installed (pip install -e '.[warp]')")
    batched = pz_faultyrobots.make_batched("faulty_ant-v0", num_envs=2, backend="warp", device="cpu",
                                           partition="4x2", **{**PAPER_R2, "max_cycles": 3})
    env = BatchedTorchRLEnv(batched)
    check_env_specs(env)
    rollout = env.rollout(4, break_when_any_done=False)
    assert rollout.batch_size == torch.Size([2, 4]) and rollout["next", "done"].sum().item() == 2
    assert env.device == torch.device("cpu") and torch.isfinite(rollout["next", "hip_ankle", "reward"]).all()


def test_discrete_actions_are_refused_in_one_line():
    with pytest.raises(TypeError, match="continuous \\(Box\\) actions"):
        BatchedTorchRLEnv(pz_faultyrobots.make_batched("soccer_twos-v0", num_envs=2))
