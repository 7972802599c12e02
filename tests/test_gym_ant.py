"""faultyrobots/FaultyAnt-v0, the single-agent Gymnasium face: Gymnasium's own checker, bit-identity
with Gymnasium's Ant-v5, and the fault model through it."""

import warnings

import gymnasium
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import pz_faultyrobots  # noqa: F401  (registers the env)
from pz_faultyrobots.faulty_ant_v0 import PAPER_R2

INFO_KEYS = ("x_position", "y_position", "distance_from_origin", "x_velocity", "y_velocity",
             "reward_forward", "reward_ctrl", "reward_contact", "reward_survive")


@pytest.mark.parametrize("kwargs", [{}, {"fault_observation": True, "faults": ["dead(leg_1, start_step=5)"]}])
def test_passes_gymnasiums_checker(kwargs):
    env = gymnasium.make("faultyrobots/FaultyAnt-v0", **kwargs)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the unbounded Box's advice, as Ant-v5 gets it
        check_env(env.unwrapped, skip_render_check=True)  # "human" needs a display
    assert env.observation_space.shape == ((113,) if kwargs else (105,))
    assert env.action_space == gymnasium.spaces.Box(-1.0, 1.0, (8,), np.float32)


@pytest.mark.parametrize("kwargs", [{}, dict(PAPER_R2)], ids=["default", "paper_r2"])
def test_is_bit_identical_to_ant_v5(kwargs):
    """With float64 actions (with float32 ones Ant-v5 sums its control cost in float32)."""
    kwargs = dict(kwargs)
    max_cycles = kwargs.pop("max_cycles", 1000)
    reference = gymnasium.make("Ant-v5", max_episode_steps=max_cycles, **kwargs)
    env = gymnasium.make("faultyrobots/FaultyAnt-v0", max_cycles=max_cycles, **kwargs)
    rng = np.random.default_rng(0)
    ref_obs, _ = reference.reset(seed=3)
    obs, _ = env.reset(seed=3)
    np.testing.assert_array_equal(obs, ref_obs)
    ends = 0
    for _ in range(1200 if not kwargs else 250):
        action = rng.uniform(-1, 1, 8)
        ref = reference.step(action)
        mine = env.step(action)
        np.testing.assert_array_equal(mine[0], ref[0])
        assert mine[1:4] == ref[1:4]
        for key in INFO_KEYS:
            assert mine[4][key] == ref[4][key], key
        if ref[2] or ref[3]:
            ends += 1
            np.testing.assert_array_equal(env.reset()[0], reference.reset()[0])
    assert ends >= 1  # across an episode boundary


def test_faults_act_on_the_actuators_in_action_order():
    env = gymnasium.make("faultyrobots/FaultyAnt-v0", fault_observation=True,
                         faults=["dead(leg_1, start_step=3)", "weak(ankle_4, magnitude=0.5)"])
    obs, _ = env.reset(seed=0)
    np.testing.assert_array_equal(obs[-8:], [1, 0.5, 1, 1, 1, 1, 1, 1])  # ankle_4 (action 1) at half strength
    ant = env.unwrapped.ant
    action = np.full(8, 0.7)
    for t in range(5):
        obs, *_ = env.step(action)
        ctrl = ant.data.ctrl  # Ant-v5's order: hip_4, ankle_4, hip_1, ankle_1, ...
        assert ctrl[1] == pytest.approx(0.35)
        dead = t >= 3  # leg_1 (hip_1, ankle_1: actions 2 and 3) from step 3 on
        np.testing.assert_array_equal(ctrl[2:4], [0.0, 0.0] if dead else [0.7, 0.7])
        np.testing.assert_array_equal(ctrl[[0, 4, 5, 6, 7]], 0.7)
    np.testing.assert_array_equal(obs[-8:], [1, 0.5, 0, 0, 1, 1, 1, 1])
    env.unwrapped.set_faults([])
    env.reset(seed=1)
    env.step(action)
    np.testing.assert_array_equal(ant.data.ctrl, 0.7)


def test_multi_agent_options_are_refused():
    with pytest.raises(TypeError, match="partition"):
        gymnasium.make("faultyrobots/FaultyAnt-v0", partition="4x2")
