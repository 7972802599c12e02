"""Reliability: what a fault, a blown-up simulation or a malformed action can do to an env.

Each test is one finding of the reliability probe (issue 10) and failed before its fix.
"""

from __future__ import annotations

import time

import numpy as np
import pytest
import torch

import pz_faultyrobots
from pz_faultyrobots.faults import MAX_DELAY, MAX_STD, Fault
from pz_faultyrobots.stability import MAX_SPEED


def ant(**kwargs):
    return pz_faultyrobots.make("faulty_ant-v0", partition="2x4", **kwargs)


def soccer(**kwargs):
    return pz_faultyrobots.make("soccer_twos-v0", obs_type="vector", **kwargs)


def ant_actions(env, rng):
    return {a: rng.uniform(-1, 1, env.action_space(a).shape) for a in env.possible_agents}


def play(env, steps: int, seed: int = 1):
    """``steps`` steps of seeded random actions: observations and rewards, for comparing twins."""
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(steps):
        if not env.agents:
            env.reset()
        obs, rewards, *_ = env.step(ant_actions(env, rng))
        out.append((np.concatenate(list(obs.values())), list(rewards.values())))
    return out


def assert_same_play(a, b):
    assert len(a) == len(b)
    for (obs_a, rew_a), (obs_b, rew_b) in zip(a, b):
        np.testing.assert_array_equal(obs_a, obs_b)
        assert rew_a == rew_b


# -- 1. a fault that parses cannot break the env --------------------------------------------
@pytest.mark.parametrize("magnitude", [1e12, 1e6, MAX_DELAY + 1])
def test_a_delay_beyond_the_maximum_is_refused_and_leaves_the_env_as_it_was(magnitude):
    env, twin = ant(faults=["weak(leg_2)"]), ant(faults=["weak(leg_2)"])
    env.reset(seed=3)
    twin.reset(seed=3)
    play(env, 5)
    play(twin, 5)
    with pytest.raises(ValueError, match=rf"\[1, {MAX_DELAY}\]"):
        env.set_faults([f"delay(leg_1, magnitude={magnitude})"])
    assert env.faults == twin.faults
    start = time.perf_counter()
    assert_same_play(play(env, 50, seed=2), play(twin, 50, seed=2))
    assert time.perf_counter() - start < 5.0


def test_an_unknown_target_later_in_the_schedule_changes_nothing():
    env, twin = ant(faults=["noisy(leg_3)"]), ant(faults=["noisy(leg_3)"])
    for e in (env, twin):
        e.reset(seed=0)
        play(e, 7)
    with pytest.raises(ValueError, match="'leg_9'.*checked against an env's targets.*valid targets: leg_1"):
        env.set_faults(["delay(leg_1, magnitude=3)", "dead(leg_9)"])
    assert env.faults == twin.faults
    assert_same_play(play(env, 30), play(twin, 30))  # same noise stream: the RNG was not advanced


def test_the_longest_delay_is_usable_at_normal_speed():
    env = ant(faults=[f"delay(leg_1, magnitude={MAX_DELAY})"])
    env.reset(seed=0)
    start = time.perf_counter()
    play(env, 200)
    assert time.perf_counter() - start < 5.0  # ~0.1 s; a million-step delay took 27 ms per step


def test_changing_the_delay_mid_episode_keeps_the_command_history():
    """A longer delay set mid-episode applies the commands already given, not zeros."""
    env = ant(faults=["delay(leg_1, magnitude=2)"], max_cycles=50)
    env.reset(seed=0)
    commands = []
    for k in range(4):
        action = {a: np.full(4, 0.1 * (k + 1)) for a in env.agents}
        env.step(action)
        commands.append(env.data.ctrl.copy())
    env.set_faults(["delay(leg_1, magnitude=3)"])
    leg_1 = env.injector.targets["leg_1"].actuators
    env.step({a: np.full(4, 0.9) for a in env.agents})
    # the step at t=4 applies the command of t=1 (three steps earlier): 0.2 on leg_1's motors
    np.testing.assert_allclose(env.data.ctrl[leg_1], 0.2)


# -- 2. fault validation ----------------------------------------------------------------------
@pytest.mark.parametrize("kind, field", [("weak", "magnitude"), ("delay", "magnitude"), ("noisy", "magnitude"),
                                         ("dead", "probability")])
def test_huge_integers_are_a_value_error_not_an_overflow(kind, field):
    with pytest.raises(ValueError, match=f"{field}.* must be a finite number.*, got an integer of about 401 digits"):
        Fault("leg_1", kind, **{field: 10**400})


@pytest.mark.parametrize("name", ["leg_1\n", "leg_1 ", "\nleg_1"])
def test_target_names_with_trailing_or_leading_whitespace_are_refused(name):
    with pytest.raises(ValueError, match="identifiers"):
        Fault(name)


@pytest.mark.parametrize("kind", ["noisy", "sensor_noise"])
def test_noise_above_the_maximum_is_refused(kind):
    Fault("leg_1", kind, MAX_STD)
    with pytest.raises(ValueError, match=r"\(0, 100\]"):
        Fault("leg_1", kind, MAX_STD * 1.01)


# -- 3. blow-ups end the episode with a flag ------------------------------------------------------
def _blow_up(env, how: str):
    data = env.data
    if how == "nan velocities":
        data.qvel[:] = np.nan
    elif how == "huge velocities":
        data.qvel[:] = 1e10
    elif how == "ball far away":
        data.qpos[env.physics.ball_qpos] = 1e12
    elif how == "ball moved by 1e9":
        data.qpos[env.physics.ball_qpos] = 1e9
    elif how == "fast but finite":
        data.qvel[env.physics.ball_qvel] = 10 * MAX_SPEED


@pytest.mark.parametrize("how", ["nan velocities", "huge velocities", "ball far away", "ball moved by 1e9",
                                 "fast but finite"])
def test_soccer_flags_a_blow_up_and_ends_the_episode(how):
    env = soccer(terminate_on_goal=False)
    _, infos = env.reset(seed=0)
    assert all(info["physics_unstable"] == 0.0 for info in infos.values())
    actions = {a: np.ones(3, dtype=np.int64) for a in env.agents}
    _, _, _, _, infos = env.step(actions)
    assert all(info["physics_unstable"] == 0.0 for info in infos.values())  # the key at every step
    _blow_up(env, how)
    obs, rewards, terms, truncs, infos = env.step(actions)
    assert all(terms.values()) and not any(truncs.values())
    assert env.end_reason == "physics_unstable" and env.agents == []
    assert all(info["physics_unstable"] == 1.0 for info in infos.values())
    assert all(info["goal"] == 0.0 for info in infos.values())  # a ball teleported past a line is no goal
    assert env.score == {"blue": 0, "purple": 0}
    assert all(np.isfinite(o).all() for o in obs.values())
    assert all(np.isfinite(r) and abs(r) < 1 for r in rewards.values())


def test_soccer_play_without_blow_ups_is_never_flagged():
    env = soccer(terminate_on_goal=False, max_cycles=400)
    env.reset(seed=0)
    rng = np.random.default_rng(0)
    for _ in range(400):
        _, _, _, _, infos = env.step({a: rng.integers(0, 3, 3) for a in env.agents})
        assert infos["blue_striker"]["physics_unstable"] == 0.0
    assert env.end_reason == "max_cycles"


@pytest.mark.parametrize("how", ["torso moved by 1e9", "joint velocity 1e5"])
def test_the_ant_flags_implausible_motion_and_pays_nothing_for_it(how):
    env = ant()
    env.reset(seed=0)
    if how == "torso moved by 1e9":
        env.data.qpos[0] += 1e9  # Ant-v5 would pay 2e10 for this "step"
    else:
        env.data.qvel[8] = 1e5
    obs, rewards, terms, _, infos = env.step({a: np.zeros(4) for a in env.agents})
    assert all(terms.values()) and env.end_reason == "physics_unstable"
    assert all(info["physics_unstable"] == 1.0 for info in infos.values())
    assert all(r == 0.0 for r in rewards.values())
    assert all(info["reward_forward"] == 0.0 for info in infos.values())
    assert all(np.isfinite(o).all() for o in obs.values())


# -- 4. actions: real numbers only --------------------------------------------------------------------
@pytest.mark.parametrize("bad, dtype", [
    (["0.5", "0.7", "0.1", "0.2"], "<U3"),
    ([True, False, True, False], "bool"),
    (np.array([0.5, None, 0.1, 0.2], dtype=object), "object"),
    (np.array([0.5 + 1j, 0.2, 0.1, 0.0]), "complex128"),
])
def test_the_ant_refuses_actions_that_are_not_real_numbers(bad, dtype):
    env = ant()
    env.reset(seed=0)
    actions = {a: np.zeros(4) for a in env.agents}
    actions["agent_1"] = bad
    with pytest.raises(TypeError, match=f"action of agent_1 must be real numbers.*got dtype {dtype}"):
        env.step(actions)
    assert env.step_count == 0  # nothing was applied


@pytest.mark.parametrize("good", [[0, 1, 0, 1], [0.1, -0.2, 0.3, 1.0], np.zeros(4, dtype=np.float32),
                                  np.arange(4, dtype=np.int8), torch.zeros(4), torch.zeros(4, dtype=torch.float64)])
def test_the_ant_takes_real_arrays_lists_and_tensors(good):
    env = ant()
    env.reset(seed=0)
    env.step({"agent_0": good, "agent_1": np.zeros(4)})
    assert env.step_count == 1


@pytest.mark.parametrize("action_type, bad, dtype", [
    ("discrete", np.array([True, False, True]), "bool"),
    ("discrete", ["1", "1", "1"], "<U1"),
    ("discrete", np.array([1, 1, 1], dtype=object), "object"),
    ("continuous", np.array([True, False, True]), "bool"),
    ("continuous", np.array([0.5 + 1j, 0, 0]), "complex128"),
])
def test_soccer_refuses_actions_of_the_wrong_dtype_even_for_one_player(action_type, bad, dtype):
    env = soccer(action_type=action_type)
    env.reset(seed=0)
    actions = {a: env.action_space(a).sample() for a in env.agents}
    actions["purple_goalie"] = bad
    with pytest.raises(TypeError, match=f"action of purple_goalie must be .*got dtype {dtype}"):
        env.step(actions)
    assert env.step_count == 0


def test_soccer_takes_integer_tensors_and_lists():
    env = soccer()
    env.reset(seed=0)
    actions = {a: np.zeros(3, dtype=np.int64) for a in env.agents}
    actions["blue_striker"] = torch.tensor([1, 2, 0])
    actions["blue_goalie"] = [2, 2, 2]
    env.step(actions)
    assert env.step_count == 1


# -- 8. pickle and deepcopy mid-episode --------------------------------------------------------------
COPY_FAULTS = ["delay(leg_1, magnitude=3)", "stuck(leg_2, start_step=4)", "noisy(leg_3, magnitude=0.3)",
               "sensor_noise(leg_4, probability=0.5)", "weak(leg_1|leg_3, start_episode=1)"]


@pytest.mark.parametrize("how", ["pickle", "deepcopy"])
def test_an_ant_copied_mid_episode_continues_exactly_as_the_original(how):
    import copy
    import pickle

    env = ant(faults=COPY_FAULTS, max_cycles=40)
    env.reset(seed=5)
    play(env, 57, seed=3)  # into the second episode, past the stuck fault's start
    twin = pickle.loads(pickle.dumps(env)) if how == "pickle" else copy.deepcopy(env)
    assert (twin.episode, twin.step_count, twin.agents) == (env.episode, env.step_count, env.agents)
    # three more episodes: the same physics, fault draws, noise, delays and frozen controls
    assert_same_play(play(env, 120, seed=4), play(twin, 120, seed=4))
    assert twin.episode == env.episode == 4


def test_a_soccer_game_copied_mid_game_continues_exactly_as_the_original():
    import pickle

    env = soccer(frame_stack=3, terminate_on_goal=False, max_cycles=300, faults=["noisy(blue, magnitude=0.5)"])
    env.reset(seed=2)
    rng = np.random.default_rng(0)
    actions = rng.integers(0, 3, (400, 4, 3))
    for k in range(150):
        env.step(dict(zip(env.agents, actions[k])))
    twin = pickle.loads(pickle.dumps(env))
    assert twin.score == env.score and twin.step_count == env.step_count
    for k in range(150, 400):
        if not env.agents:
            env.reset()
            twin.reset()
        a = env.step(dict(zip(env.agents, actions[k])))
        b = twin.step(dict(zip(twin.agents, actions[k])))
        for x, y in zip(a[0].values(), b[0].values()):
            np.testing.assert_array_equal(x, y)
        assert a[1] == b[1] and a[2] == b[2]
    assert twin.score == env.score


def test_a_fresh_env_pickles_as_a_fresh_env():
    import pickle

    twin = pickle.loads(pickle.dumps(ant(faults=["dead(leg_1)"])))
    assert twin.episode == -1 and twin.agents == [] and [str(f) for f in twin.faults] == ["dead(leg_1)"]
