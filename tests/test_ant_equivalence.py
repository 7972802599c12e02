"""The faulty ant without faults against independent references: Gymnasium Ant-v5, MaMuJoCo."""

import warnings

import gymnasium
import numpy as np
import pytest
from conftest import random_actions

import pz_faultyrobots
from pz_faultyrobots.faulty_ant_v0 import PAPER_R1, PAPER_R2

with warnings.catch_warnings():
    warnings.simplefilter("ignore")
    from gymnasium_robotics import mamujoco_v1
    from gymnasium_robotics.envs.multiagent_mujoco.obsk import get_parts_and_edges

GYM_KWARGS = {
    "default": {},
    "paper_r1": dict(PAPER_R1),
    "paper_r2": dict(PAPER_R2),
    "custom": dict(
        contact_force_range=(-0.5, 0.5),
        healthy_z_range=(0.3, 0.9),
        reset_noise_scale=0.3,
        exclude_current_positions_from_observation=False,
        main_body="torso",
        forward_reward_weight=2.0,
        ctrl_cost_weight=0.1,
        contact_cost_weight=1e-3,
        healthy_reward=0.5,
        frame_skip=3,
    ),
}

INFO_KEYS = (
    "x_position", "y_position", "distance_from_origin", "x_velocity", "y_velocity",
    "reward_forward", "reward_ctrl", "reward_contact", "reward_survive",
)


def global_action(env, actions):
    """The Ant-v5 action (data.ctrl order) that the per-agent actions amount to."""
    ctrl = np.zeros(env.model.nu)
    for agent, names in env.agent_actuators.items():
        for value, name in zip(actions[agent], names):
            ctrl[env.layout.actuator_of_joint[name]] = value
    return ctrl


@pytest.mark.parametrize("name", list(GYM_KWARGS))
@pytest.mark.parametrize("partition", ["4x2", "8x1"])
def test_matches_gymnasium_ant_v5(name, partition, rng):
    kwargs = dict(GYM_KWARGS[name])
    max_cycles = kwargs.pop("max_cycles", 1000)
    if name == "paper_r2":
        max_cycles = 100  # keep the preset's episode length, to cross several resets
    reference = gymnasium.make("Ant-v5", max_episode_steps=max_cycles, **kwargs)
    env = pz_faultyrobots.make("faulty_ant-v0", partition=partition, max_cycles=max_cycles, **kwargs)
    ref_obs, _ = reference.reset(seed=7)
    env.reset(seed=7)
    np.testing.assert_array_equal(env.state(), ref_obs)
    resets = 0
    for _ in range(400):
        actions = random_actions(env, rng)
        ref_obs, ref_reward, ref_term, ref_trunc, ref_info = reference.step(global_action(env, actions))
        _, rewards, terms, truncs, infos = env.step(actions)
        np.testing.assert_array_equal(env.state(), ref_obs)
        np.testing.assert_array_equal(env.data.ctrl, reference.unwrapped.data.ctrl)
        for agent in env.possible_agents:
            assert rewards[agent] == ref_reward
            assert terms[agent] == ref_term
            assert truncs[agent] == ref_trunc
            for key in INFO_KEYS:
                assert infos[agent][key] == ref_info[key], key
        if ref_term or ref_trunc:
            assert env.agents == []
            resets += 1
            ref_obs, _ = reference.reset()
            env.reset()
            np.testing.assert_array_equal(env.state(), ref_obs)
    if name in ("default", "custom"):
        assert resets >= 1, "the comparison should cross an episode boundary"


def test_reward_terms_sum_to_reward(rng):
    env = pz_faultyrobots.make("faulty_ant-v0", faults=["weak(leg_2, magnitude=0.4)"])
    env.reset(seed=1)
    for _ in range(100):
        _, rewards, terms, truncs, infos = env.step(random_actions(env, rng))
        info = infos["agent_0"]
        total = sum(info[k] for k in ("reward_forward", "reward_ctrl", "reward_contact", "reward_survive"))
        assert rewards["agent_0"] == pytest.approx(total, rel=1e-12, abs=1e-12)
        if not env.agents:
            env.reset()


def mamujoco(partition, obsk, **kwargs):
    """The reference: MaMuJoCo's Ant, with 8x1 as the equivalent custom factorization."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        if partition == "8x1":
            parts, edges, globals_ = get_parts_and_edges("Ant", "4x2")
            factorization = {
                "partition": [(node,) for group in parts for node in group],
                "edges": edges,
                "globals": globals_,
            }
            return mamujoco_v1.parallel_env(
                "Ant", "8x1", agent_obsk=obsk, agent_factorization=factorization, **kwargs
            )
        return mamujoco_v1.parallel_env("Ant", partition, agent_obsk=obsk, **kwargs)


def compare_with_mamujoco(reference, env, rng, steps=150):
    ref_obs, _ = reference.reset(seed=11)
    obs, _ = env.reset(seed=11)
    assert reference.possible_agents == env.possible_agents
    for agent in env.possible_agents:
        assert reference.observation_space(agent).shape == env.observation_space(agent).shape
        assert reference.action_space(agent).shape == env.action_space(agent).shape
        np.testing.assert_array_equal(obs[agent], ref_obs[agent])
    for _ in range(steps):
        actions = random_actions(env, rng)
        ref_obs, ref_rewards, ref_terms, _, _ = reference.step(actions)
        obs, rewards, terms, _, _ = env.step(actions)
        # The same per-agent actions land on the same motors...
        np.testing.assert_array_equal(env.data.ctrl, reference.single_agent_env.unwrapped.data.ctrl)
        np.testing.assert_array_equal(
            reference.map_local_actions_to_global_action(actions), global_action(env, actions)
        )
        # ...and every agent sees the same vector.
        for agent in env.possible_agents:
            np.testing.assert_array_equal(obs[agent], ref_obs[agent])
            assert rewards[agent] == ref_rewards[agent]
        if ref_terms["agent_0"]:
            reference.reset()
            env.reset()


@pytest.mark.parametrize("obsk", [0, 1, 2])
@pytest.mark.parametrize("partition", ["2x4", "2x4d", "4x2", "8x1"])
def test_matches_mamujoco(partition, obsk, rng):
    reference = mamujoco(partition, obsk)
    env = pz_faultyrobots.make("faulty_ant-v0", partition=partition, obsk=obsk)
    compare_with_mamujoco(reference, env, rng)


@pytest.mark.parametrize("partition", ["2x4", "4x2", "8x1"])
def test_without_contact_forces_matches_mamujoco_local_categories(partition, rng):
    """R2 drops cfrc_ext: equal to MaMuJoCo told to observe only qpos and qvel."""
    reward_kwargs = {k: v for k, v in PAPER_R2.items() if k != "max_cycles"}
    reference = mamujoco(partition, 1, local_categories=[["qpos", "qvel"], ["qpos"]], **reward_kwargs)
    env = pz_faultyrobots.make("faulty_ant-v0", partition=partition, **PAPER_R2)
    env.max_cycles = 1000
    compare_with_mamujoco(reference, env, rng)


def test_custom_categories_match_mamujoco(rng):
    categories = [["qpos", "qvel"], ["qvel"], ["qpos"]]
    reference = mamujoco("4x2", 2, local_categories=categories, global_categories=("qvel",))
    env = pz_faultyrobots.make(
        "faulty_ant-v0", partition="4x2", obsk=2, local_categories=categories, global_categories=("qvel",)
    )
    compare_with_mamujoco(reference, env, rng, steps=50)


def test_custom_partition_matches_mamujoco(rng):
    """A custom partition given as actuator names equals MaMuJoCo given the same nodes."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        parts, edges, globals_ = get_parts_and_edges("Ant", "4x2")
        nodes = {node.label: node for group in parts for node in group}
        factorization = {
            "partition": [(nodes["hip1"], nodes["hip4"]), (nodes["ankle1"],),
                          (nodes["hip2"], nodes["ankle2"], nodes["hip3"], nodes["ankle3"], nodes["ankle4"])],
            "edges": edges,
            "globals": globals_,
        }
        reference = mamujoco_v1.parallel_env("Ant", "custom", agent_obsk=1, agent_factorization=factorization)
    env = pz_faultyrobots.make(
        "faulty_ant-v0",
        partition=[["hip_1", "hip_4"], ["ankle_1"], ["hip_2", "ankle_2", "hip_3", "ankle_3", "ankle_4"]],
    )
    compare_with_mamujoco(reference, env, rng, steps=50)
