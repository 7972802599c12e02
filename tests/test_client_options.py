"""Env options for other libraries' clients: padded observations, the observation dtype, agent
groups, and soccer's one-choice discrete actions. Each is checked against the plain env."""

import gymnasium
import numpy as np
import pytest

import pz_faultyrobots
from pz_faultyrobots.ant.layout import PARTITIONS


def _steps(env, rng, n=30):
    """The observations of up to ``n`` steps of random actions (to the episode's end), seeded by ``rng``."""
    out = []
    for _ in range(n):
        if not env.agents:
            break
        actions = {a: rng.uniform(-1, 1, env.action_space(a).shape) for a in env.agents}
        out.append(env.step(actions)[0])
    return out


@pytest.mark.parametrize("fault_observation", [False, True])
def test_padded_observations_are_the_plain_ones_then_zeros(fault_observation):
    kwargs = dict(partition="8x1", fault_observation=fault_observation, faults=["sensor_noise(leg_2, magnitude=0.1)"])
    plain = pz_faultyrobots.make("faulty_ant-v0", **kwargs)
    padded = pz_faultyrobots.make("faulty_ant-v0", pad_observations=True, **kwargs)
    width = max(plain.observation_space(a).shape[0] for a in plain.possible_agents)
    assert {padded.observation_space(a).shape for a in padded.possible_agents} == {(width,)}
    first = [plain.reset(seed=4)[0], padded.reset(seed=4)[0]]
    rows = [first] + list(zip(_steps(plain, np.random.default_rng(0)), _steps(padded, np.random.default_rng(0))))
    for a_obs, b_obs in rows:
        for agent, obs in a_obs.items():
            np.testing.assert_array_equal(b_obs[agent][:len(obs)], obs)
            assert not b_obs[agent][len(obs):].any()
            assert padded.observation_space(agent).contains(b_obs[agent])


def test_float32_observations_are_the_float64_ones_rounded():
    plain = pz_faultyrobots.make("faulty_ant-v0")
    single = pz_faultyrobots.make("faulty_ant-v0", observation_dtype=np.float32)
    a, b = plain.reset(seed=1)[0], single.reset(seed=1)[0]
    for step_a, step_b in [(a, b)] + list(zip(_steps(plain, np.random.default_rng(1)),
                                              _steps(single, np.random.default_rng(1)))):
        for agent in step_a:
            assert step_b[agent].dtype == np.float32
            np.testing.assert_array_equal(step_b[agent], step_a[agent].astype(np.float32))
    soccer = pz_faultyrobots.make("soccer_twos-v0", observation_dtype="float64")
    assert soccer.reset(seed=0)[0]["blue_striker"].dtype == np.float64
    for bad in ("float16", "int32", "double-ish", None):  # None, no dtype at all: a TypeError
        with pytest.raises(TypeError if bad is None else ValueError, match="valid: float32, float64"):
            pz_faultyrobots.make("faulty_ant-v0", observation_dtype=bad)


def test_the_state_comes_in_the_observation_dtype():
    """A torch client reading ``state()`` for a critic gets the dtype it asked for (BenchMARL's
    MAPPO critic failed on a float64 state), rounded from the same numbers."""
    plain = pz_faultyrobots.make("faulty_ant-v0")
    single = pz_faultyrobots.make("faulty_ant-v0", observation_dtype="float32")
    plain.reset(seed=2), single.reset(seed=2)
    for _ in zip(_steps(plain, np.random.default_rng(2)), _steps(single, np.random.default_rng(2))):
        assert single.state().dtype == single.state_space.dtype == np.float32
        np.testing.assert_array_equal(single.state(), plain.state().astype(np.float32))
    assert plain.state().dtype == plain.state_space.dtype == np.float64
    for dtype in ("float32", "float64"):
        soccer = pz_faultyrobots.make("soccer_twos-v0", observation_dtype=dtype)
        soccer.reset(seed=0)
        assert soccer.state().dtype == soccer.state_space.dtype == np.dtype(dtype)
        np.testing.assert_array_equal(
            soccer.state(), np.concatenate((soccer.physics.data.qpos, soccer.physics.data.qvel)).astype(dtype))
    gym_env = gymnasium.make("faultyrobots/FaultyAnt-v0", observation_dtype="float32")
    obs, _ = gym_env.reset(seed=0)
    assert obs.dtype == gym_env.observation_space.dtype == np.float32


@pytest.mark.parametrize("partition", list(PARTITIONS))
def test_agent_groups_hold_agents_of_the_same_kind_and_spaces(partition):
    env = pz_faultyrobots.make("faulty_ant-v0", partition=partition)
    groups = env.agent_groups
    assert sorted(a for members in groups.values() for a in members) == sorted(env.possible_agents)
    for members in groups.values():
        assert len({env.observation_space(a).shape for a in members}) == 1
        assert len({env.action_space(a).shape for a in members}) == 1
    if partition == "8x1":  # hip and ankle agents alternate: agent_0 holds hip_1, agent_1 ankle_1, ...
        assert groups == {"hip": ["agent_0", "agent_2", "agent_4", "agent_6"],
                          "ankle": ["agent_1", "agent_3", "agent_5", "agent_7"]}
        assert all(env.agent_actuators[a][0].startswith("hip") for a in groups["hip"])
    else:
        assert len(groups) == 1
    assert pz_faultyrobots.make("soccer_twos-v0").agent_groups == {
        "blue": ["blue_striker", "blue_goalie"], "purple": ["purple_striker", "purple_goalie"]}


def test_one_choice_actions_drive_as_their_three_branches():
    """Discrete(27) choice 9·a0 + 3·a1 + a2 plays exactly as MultiDiscrete's (a0, a1, a2)."""
    branches = pz_faultyrobots.make("soccer_twos-v0", obs_type="vector", shaping=("approach_ball",))
    flat = pz_faultyrobots.make("soccer_twos-v0", obs_type="vector", shaping=("approach_ball",),
                                action_type="discrete_flat")
    assert all(flat.action_space(a).n == 27 for a in flat.possible_agents)
    branches.reset(seed=2)
    flat.reset(seed=2)
    rng = np.random.default_rng(0)
    for _ in range(60):
        choice = {a: rng.integers(0, 3, 3) for a in branches.agents}
        one = {a: int(c[0] * 9 + c[1] * 3 + c[2]) for a, c in choice.items()}
        b = branches.step(choice)
        f = flat.step(one)
        np.testing.assert_array_equal(branches.state(), flat.state())
        assert b[1] == f[1]
        if not branches.agents:
            break
    flat.reset(seed=0)
    for bad in (27, -1, [1, 2]):
        with pytest.raises(ValueError, match=r"one integer in \[0, 27\)"):
            flat.step({a: bad for a in flat.possible_agents})
    with pytest.raises(TypeError):
        flat.step({a: 1.5 for a in flat.possible_agents})
