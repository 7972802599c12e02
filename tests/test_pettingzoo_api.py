"""PettingZoo's own test battery over both envs: every ant partition, both soccer action and
observation types, and a few fault configurations of each (one parametrised file, as PettingZoo's
own env tests)."""

import functools
import os
import pickle
import warnings

import numpy as np
import pytest
from pettingzoo.test import (
    api_test,
    max_cycles_test,
    parallel_api_test,
    parallel_seed_test,
    render_test,
    seed_test,
    state_test,
)

from pz_faultyrobots import faulty_ant_v0, soccer_twos_v0

ANT = {
    "4x2": dict(partition="4x2"),
    "2x4": dict(partition="2x4"),
    "2x4d": dict(partition="2x4d", obsk=2),
    "8x1": dict(partition="8x1", obsk=0),
    "custom": dict(partition=[["hip_1", "ankle_1", "hip_2"], ["ankle_2"], ["hip_3", "ankle_3", "hip_4", "ankle_4"]]),
    "4x2-r2-dead": dict(partition="4x2", faults=["dead(leg_1, start_step=5)"], **faulty_ant_v0.PAPER_R2),
    "4x2-noisy-sensors": dict(partition="4x2", faults=["noisy(leg_2)", "sensor_noise(leg_3, magnitude=0.2)"]),
    "8x1-health": dict(
        partition="8x1",
        fault_observation=True,
        faults=["weak(hip_1|hip_2, magnitude=0.3, probability=0.5)", "delay(agent_5, magnitude=2)",
                "sensor_stuck(leg_4, start_step=3)", "sensor_dropout(ankle_1)", "stuck(hip_3)", "inverted(leg_2)"],
    ),
    "8x1-padded-float32": dict(partition="8x1", pad_observations=True, observation_dtype="float32",
                               fault_observation=True, faults=["dead(leg_1, start_step=5)"]),
}
SOCCER = {
    "discrete-rays": dict(),
    "continuous-rays": dict(action_type="continuous"),
    "discrete-vector": dict(obs_type="vector", frame_stack=1),
    "continuous-vector-team": dict(action_type="continuous", obs_type="vector", reward_mode="team"),
    "shaping-no-terminate": dict(shaping=("ball_seen", "face_ball"), terminate_on_goal=False),
    "flat-float64-dense": dict(action_type="discrete_flat", observation_dtype="float64", obs_type="vector",
                               shaping=("ball_to_goal", "approach_ball"), terminate_on_goal=False),
    "faults": dict(
        fault_observation=True,
        faults=["dead(blue_striker, start_step=3)", "noisy(purple, magnitude=0.3)",
                "sensor_noise(blue_goalie, magnitude=0.1)", "sensor_dropout(purple_striker, probability=0.5)",
                "delay(blue_goalie.rotate, magnitude=2)"],
    ),
}
CONFIGS = {f"ant-{k}": (faulty_ant_v0, v) for k, v in ANT.items()}
CONFIGS.update({f"soccer-{k}": (soccer_twos_v0, v) for k, v in SOCCER.items()})


def quiet(fn, *args, **kwargs):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return fn(*args, **kwargs)


@pytest.fixture(params=list(CONFIGS))
def config(request):
    module, kwargs = CONFIGS[request.param]
    return module, dict(kwargs)


def test_parallel_api(config):
    module, kwargs = config
    quiet(parallel_api_test, module.parallel_env(**kwargs), num_cycles=300)


def test_aec_api(config):
    module, kwargs = config
    quiet(api_test, module.env(**kwargs), num_cycles=100)


def test_seed(config):
    module, kwargs = config
    quiet(parallel_seed_test, functools.partial(module.parallel_env, **kwargs), num_cycles=100)
    quiet(seed_test, functools.partial(module.env, **kwargs), num_cycles=50)


def test_state(config):
    module, kwargs = config
    quiet(state_test, module.env(**kwargs), module.parallel_env(**kwargs), num_cycles=20)


def test_max_cycles(config):
    module, kwargs = config
    if module is faulty_ant_v0:
        kwargs["terminate_when_unhealthy"] = False

    class Module:
        @staticmethod
        def parallel_env(**extra):
            return module.parallel_env(**{**kwargs, **extra})

        @staticmethod
        def env(**extra):
            return module.env(**{**kwargs, **extra})

    quiet(max_cycles_test, Module)


def test_render_rgb_array(config):
    """PettingZoo's render_test; 'human' needs a display, so headless it runs rgb_array only."""
    module, kwargs = config
    headless = not os.environ.get("DISPLAY")

    def env_fn(render_mode=None):
        env = module.env(render_mode=None if (headless and render_mode == "human") else render_mode,
                         width=64, height=48, **kwargs)
        if headless:
            env.unwrapped.metadata = {**env.unwrapped.metadata, "render_modes": ["rgb_array"]}
        return env

    quiet(render_test, env_fn)
    env = module.parallel_env(render_mode="rgb_array", width=64, height=48, **kwargs)
    env.reset(seed=0)
    frame = env.render()
    assert frame.shape == (48, 64, 3) and frame.dtype == np.uint8 and frame.std() > 0
    env.close()


@pytest.mark.parametrize("module", [faulty_ant_v0, soccer_twos_v0])
def test_human_render_without_display_says_why(monkeypatch, module):
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    env = module.parallel_env(render_mode="human")
    with pytest.raises(RuntimeError, match="needs a display"):
        env.reset(seed=0)


def test_pickle_round_trip(config):
    module, kwargs = config
    env = module.parallel_env(**kwargs)
    clone = pickle.loads(pickle.dumps(env))
    first, _ = env.reset(seed=3)
    second, _ = clone.reset(seed=3)
    for agent in env.possible_agents:
        np.testing.assert_array_equal(first[agent], second[agent])
    actions = {agent: env.action_space(agent).sample() for agent in env.possible_agents}
    a = env.step(actions)
    b = clone.step(actions)
    for agent in env.possible_agents:
        np.testing.assert_array_equal(a[0][agent], b[0][agent])
        assert a[1][agent] == b[1][agent]


def test_info_keys_same_at_reset_and_every_step(config):
    module, kwargs = config
    env = module.parallel_env(**{**kwargs, "max_cycles": 60})
    _, infos = env.reset(seed=0)
    keys = {agent: set(info) for agent, info in infos.items()}
    assert set(keys) == set(env.possible_agents)

    def numeric(value):
        return isinstance(value, (int, float, np.number)) or (
            isinstance(value, np.ndarray) and np.issubdtype(value.dtype, np.number)
        )

    for _ in range(3):
        while env.agents:
            for agent, info in infos.items():
                assert set(info) == keys[agent]
                assert all(numeric(v) for v in info.values()), info
                space = env.action_space(agent)  # Discrete(27): one choice of 3 drives
                assert info["fault_mask"].shape == ((3,) if space.shape == () else space.shape)
            actions = {agent: env.action_space(agent).sample() for agent in env.agents}
            _, _, _, _, infos = env.step(actions)
        for agent, info in infos.items():
            assert set(info) == keys[agent]
        _, infos = env.reset()
