"""PettingZoo's battery and the env contract for soccer twos."""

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

import pz_faultyrobots
from pz_faultyrobots import soccer_twos_v0
from pz_faultyrobots.soccer import SoccerTwosEnv

CONFIGS = {
    "discrete-rays": dict(),
    "continuous-rays": dict(action_type="continuous"),
    "discrete-vector": dict(obs_type="vector", frame_stack=1),
    "continuous-vector-team": dict(action_type="continuous", obs_type="vector", reward_mode="team"),
    "shaping-no-terminate": dict(shaping=("ball_seen", "face_ball"), terminate_on_goal=False),
    "faults": dict(
        fault_observation=True,
        faults=["dead(blue_striker, start_step=3)", "noisy(purple, magnitude=0.3)",
                "sensor_noise(blue_goalie, magnitude=0.1)", "sensor_dropout(purple_striker, probability=0.5)",
                "delay(blue_goalie.rotate, magnitude=2)"],
    ),
}


def quiet(fn, *args, **kwargs):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return fn(*args, **kwargs)


@pytest.fixture(params=list(CONFIGS))
def kwargs(request):
    return dict(CONFIGS[request.param])


def test_parallel_api(kwargs):
    quiet(parallel_api_test, soccer_twos_v0.parallel_env(**kwargs), num_cycles=300)


def test_aec_api(kwargs):
    quiet(api_test, soccer_twos_v0.env(**kwargs), num_cycles=100)


def test_seed(kwargs):
    quiet(parallel_seed_test, functools.partial(soccer_twos_v0.parallel_env, **kwargs), num_cycles=100)
    quiet(seed_test, functools.partial(soccer_twos_v0.env, **kwargs), num_cycles=50)


def test_state(kwargs):
    quiet(state_test, soccer_twos_v0.env(**kwargs), soccer_twos_v0.parallel_env(**kwargs), num_cycles=20)


def test_max_cycles(kwargs):
    class Module:
        @staticmethod
        def parallel_env(**extra):
            return soccer_twos_v0.parallel_env(**{**kwargs, "kickoff_jitter": 0.0, **extra})

        @staticmethod
        def env(**extra):
            return soccer_twos_v0.env(**{**kwargs, "kickoff_jitter": 0.0, **extra})

    quiet(max_cycles_test, Module)


def test_render(kwargs):
    headless = not os.environ.get("DISPLAY")

    def env_fn(render_mode=None):
        env = soccer_twos_v0.env(render_mode=None if (headless and render_mode == "human") else render_mode,
                                 width=80, height=60, **kwargs)
        if headless:
            env.unwrapped.metadata = {**env.unwrapped.metadata, "render_modes": ["rgb_array"]}
        return env

    quiet(render_test, env_fn)


@pytest.mark.parametrize("camera", ["broadcast", "top"])
def test_rgb_frames(camera):
    env = soccer_twos_v0.parallel_env(render_mode="rgb_array", width=96, height=72, camera=camera)
    env.reset(seed=0)
    frame = env.render()
    assert frame.shape == (72, 96, 3) and frame.dtype == np.uint8 and frame.std() > 5
    env.close()


def test_pickle_round_trip(kwargs):
    env = soccer_twos_v0.parallel_env(**kwargs)
    clone = pickle.loads(pickle.dumps(env))
    a, _ = env.reset(seed=4)
    b, _ = clone.reset(seed=4)
    for agent in env.possible_agents:
        np.testing.assert_array_equal(a[agent], b[agent])


def test_info_keys_same_at_reset_and_every_step(kwargs):
    env = soccer_twos_v0.parallel_env(**{**kwargs, "max_cycles": 40})
    _, infos = env.reset(seed=0)
    keys = {agent: set(info) for agent, info in infos.items()}
    assert set(keys) == set(env.possible_agents)
    for _ in range(2):
        while env.agents:
            for agent, info in infos.items():
                assert set(info) == keys[agent]
                for value in info.values():
                    assert isinstance(value, (int, float, np.number)) or (
                        isinstance(value, np.ndarray) and np.issubdtype(value.dtype, np.number)
                    )
                assert info["fault_mask"].shape == (3,)
            _, rewards, _, _, infos = env.step({a: env.action_space(a).sample() for a in env.agents})
            for agent, info in infos.items():
                terms = info["reward_goal"] + info["reward_existential"] + info["reward_ball_seen"] + info["reward_face_ball"]
                assert rewards[agent] == pytest.approx(terms, abs=1e-12)
        _, infos = env.reset()


def test_registry_and_metadata():
    env = pz_faultyrobots.make("soccer_twos-v0")
    assert isinstance(env, SoccerTwosEnv)
    assert env.possible_agents == ["blue_striker", "blue_goalie", "purple_striker", "purple_goalie"]
    assert env.metadata["name"] == "soccer_twos_v0" and env.metadata["render_fps"] == 10
    assert env.dt == pytest.approx(0.1)
    assert env.observation_space("blue_goalie").shape == (336,)
    assert pz_faultyrobots.make("soccer_twos-v0", obs_type="vector").observation_space("blue_goalie").shape == (81,)
    assert env.action_space("purple_striker").nvec.tolist() == [3, 3, 3]
    assert env.state_space.shape == (37,)
    import pettingzoo

    assert len(pettingzoo.make("aec", "faultyrobots/soccer_twos-v0").possible_agents) == 4


@pytest.mark.parametrize(
    "kwargs, message",
    [
        (dict(action_type="joystick"), "valid: discrete, continuous"),
        (dict(obs_type="pixels"), "valid: rays, vector"),
        (dict(reward_mode="sparse"), "valid: roles, team"),
        (dict(shaping=("dribble",)), "valid: ball_seen, face_ball"),
        (dict(shaping_roles=("keeper",)), "valid: striker, goalie"),
        (dict(frame_stack=0), "frame_stack"),
        (dict(kick_speed=-1.0), "kick_speed"),
        (dict(ray_length=0.0), "ray_length"),
        (dict(camera="drone"), "valid: broadcast, top"),
        (dict(faults=["dead(blue_keeper)"]), "valid targets: blue_striker"),
        (dict(render_mode="ansi"), "valid: None"),
    ],
)
def test_bad_arguments(kwargs, message):
    with pytest.raises(ValueError, match=message):
        soccer_twos_v0.parallel_env(**kwargs)


@pytest.mark.parametrize(
    "action_type, bad, message",
    [
        ("discrete", np.array([0, 1, 3]), "integers in"),
        ("discrete", np.array([0, 1]), "integers in"),
        ("discrete", np.array([0.0, 1.0, 1.0]), "integers in"),
        ("continuous", np.array([0.0, np.nan, 0.0]), "NaN or inf"),
        ("continuous", np.zeros(4), r"shape \(3,\)"),
    ],
)
def test_bad_actions(action_type, bad, message):
    env = soccer_twos_v0.parallel_env(action_type=action_type)
    env.reset(seed=0)
    actions = {a: env.action_space(a).sample() for a in env.agents}
    actions["blue_goalie"] = bad
    with pytest.raises(ValueError, match=message):
        env.step(actions)
    with pytest.raises(ValueError, match="missing agents"):
        env.step({"blue_goalie": env.action_space("blue_goalie").sample()})


def test_step_before_reset():
    env = soccer_twos_v0.parallel_env()
    with pytest.raises(RuntimeError, match="before reset"):
        env.step({a: np.zeros(3, dtype=int) for a in env.possible_agents})


@pytest.mark.parametrize(
    "options, message",
    [
        ({"ball": (1.0,)}, "options\\['ball'\\]"),
        ({"ball": (np.nan, 0.0)}, "finite"),
        ({"players": {"referee": (0, 0, 0)}}, "Unknown player"),
        ({"players": {"blue_goalie": (0, 0)}}, "x, y, yaw"),
    ],
)
def test_bad_reset_options(options, message):
    env = soccer_twos_v0.parallel_env()
    with pytest.raises(ValueError, match=message):
        env.reset(seed=0, options=options)


def test_unknown_reset_options_warn():
    env = soccer_twos_v0.parallel_env()
    with pytest.warns(UserWarning, match="valid: ball, players"):
        env.reset(seed=0, options={"weather": "rain"})
