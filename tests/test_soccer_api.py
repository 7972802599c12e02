"""The env contract of soccer twos beyond PettingZoo's battery (which runs in test_pettingzoo_api)."""

import numpy as np
import pytest

import pz_faultyrobots
from pz_faultyrobots import soccer_twos_v0
from pz_faultyrobots.soccer import SoccerTwosEnv

@pytest.mark.parametrize("camera", ["broadcast", "top"])
def test_rgb_frames(camera):
    env = soccer_twos_v0.parallel_env(render_mode="rgb_array", width=96, height=72, camera=camera)
    env.reset(seed=0)
    frame = env.render()
    assert frame.shape == (72, 96, 3) and frame.dtype == np.uint8 and frame.std() > 5
    env.close()


TERMS = ("reward_goal", "reward_existential", "reward_ball_seen", "reward_face_ball", "reward_ball_to_goal",
         "reward_approach_ball")


@pytest.mark.parametrize("kwargs", [dict(), dict(shaping=("ball_seen", "face_ball"), reward_mode="team"),
                                    dict(shaping=("ball_to_goal", "approach_ball", "face_ball"),
                                         shaping_roles=("striker", "goalie"), terminate_on_goal=False)])
def test_reward_terms_sum_to_the_reward(kwargs):
    env = soccer_twos_v0.parallel_env(max_cycles=200, **kwargs)
    env.reset(seed=0)
    while env.agents:
        _, rewards, _, _, infos = env.step({a: env.action_space(a).sample() for a in env.agents})
        for agent, info in infos.items():
            assert rewards[agent] == pytest.approx(sum(info[t] for t in TERMS), abs=1e-12)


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
        (dict(action_type="joystick"), "valid: discrete, discrete_flat, continuous"),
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
        ("discrete", np.array([0, -1, 2]), "integers in"),
        ("discrete", np.array([0, -1, 2], dtype=np.int32), "integers in"),
        ("discrete", np.array([2, 2, 3], dtype=np.uint8), "integers in"),
        ("discrete", np.array([0, 1]), "integers in"),
        ("discrete", np.array([0.0, 1.0, 1.0]), "must be integers, got dtype float64"),
        ("continuous", np.array([0.0, np.nan, 0.0]), "NaN or inf"),
        ("continuous", np.zeros(4), r"shape \(3,\)"),
    ],
)
def test_bad_actions(action_type, bad, message):
    env = soccer_twos_v0.parallel_env(action_type=action_type)
    env.reset(seed=0)
    actions = {a: env.action_space(a).sample() for a in env.agents}
    actions["blue_goalie"] = bad
    with pytest.raises((ValueError, TypeError), match=message):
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
