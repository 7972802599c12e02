"""Every fault kind's effect on the faulty ant, checked by hand against data.ctrl / observations.

Reference for the observation layout is MaMuJoCo's own index table
(``observation_factorization``), not ours, and the readings of a leg are looked up from the
MuJoCo model by name.
"""

import pickle
import warnings

import mujoco
import numpy as np
import pytest
from conftest import random_actions

import pz_faultyrobots
from pz_faultyrobots.faults import Fault

with warnings.catch_warnings():
    warnings.simplefilter("ignore")
    from gymnasium_robotics import mamujoco_v1

EPISODE, START, END = 1, 3, 7  # the window used below: episode 1, steps 3..6


def make(**kwargs):
    kwargs.setdefault("max_cycles", 12)
    kwargs.setdefault("terminate_when_unhealthy", False)
    return pz_faultyrobots.make("faulty_ant-v0", **kwargs)


def ctrl_index(env, joints):
    """Actuator indices of the named joints, from the model (not from the env's tables)."""
    ids = [mujoco.mj_name2id(env.model, mujoco.mjtObj.mjOBJ_JOINT, j) for j in joints]
    return np.array([a for a in range(env.model.nu) if env.model.actuator_trnid[a, 0] in ids])


def leg_readings(env, leg_number):
    """Indices in the Ant-v5 observation of leg i's joint angles, velocities and body forces."""
    model = env.model
    index = []
    for joint in (f"hip_{leg_number}", f"ankle_{leg_number}"):
        j = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, joint)
        index += [model.jnt_qposadr[j] - 2, model.nq - 2 + model.jnt_dofadr[j]]
    root = ["front_left_leg", "front_right_leg", "back_leg", "right_back_leg"][leg_number - 1]
    bodies = [mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, root)]
    bodies += [b for b in range(model.nbody) if model.body_parentid[b] == bodies[0]]
    bodies += [b for b in range(model.nbody) if model.body_parentid[b] == bodies[1]]
    start = model.nq - 2 + model.nv
    for body in bodies:
        index += list(range(start + 6 * (body - 1), start + 6 * body))
    return np.array(sorted(index))


def run_episodes(env, rng, episodes=3, check=None):
    """Step through ``episodes`` episodes, calling ``check(episode, t, command, ...)`` each step."""
    env.reset(seed=0)
    for episode in range(episodes):
        if episode:
            env.reset()
        t = 0
        while env.agents:
            actions = random_actions(env, rng)
            actions["agent_0"] = actions["agent_0"] * 1.5  # some out-of-range values get clipped
            command = np.clip(
                np.array([0.0] * env.model.nu), -1, 1
            )
            for agent, names in env.agent_actuators.items():
                command[ctrl_index(env, names)] = np.clip(actions[agent], -1, 1)
            before = env.data.ctrl.copy()
            out = env.step(actions)
            check(episode, t, command, before, out)
            t += 1


def in_window(episode, t):
    return episode == EPISODE and START <= t < END


@pytest.mark.parametrize("kind", ["dead", "stuck", "weak", "inverted", "delay"])
def test_actuator_fault_effect_on_ctrl(kind, rng):
    magnitude = {"weak": 0.3, "delay": 2}.get(kind)
    fault = Fault("leg_2", kind, magnitude, start_episode=EPISODE, end_episode=EPISODE + 1,
                  start_step=START, end_step=END)
    env = make(faults=[fault])
    hit = ctrl_index(env, ["hip_2", "ankle_2"])
    commands = []

    def check(episode, t, command, before, out):
        commands.append(command)
        expected = command.copy()
        if in_window(episode, t):
            if kind == "dead":
                expected[hit] = 0.0
            elif kind == "stuck":
                expected[hit] = before[hit]  # frozen at the control applied when it began
                if t > START:
                    expected[hit] = frozen[0]
            elif kind == "weak":
                expected[hit] = 0.3 * command[hit]
            elif kind == "inverted":
                expected[hit] = -command[hit]
            elif kind == "delay":
                expected[hit] = commands[-3][hit] if t >= 2 else 0.0
            if t == START:
                frozen[0] = expected[hit].copy()
        np.testing.assert_array_equal(env.data.ctrl, expected)
        mask = out[4]["agent_1"]["fault_mask"]
        np.testing.assert_array_equal(mask, [1.0, 1.0] if in_window(episode, t + 1) else [0.0, 0.0])
        for agent in ("agent_0", "agent_2", "agent_3"):
            np.testing.assert_array_equal(out[4][agent]["fault_mask"], [0.0, 0.0])

    frozen = [None]
    run_episodes(env, rng, check=check)


def test_noisy_fault_adds_clipped_gaussian_noise(rng):
    env = make(faults=["noisy(hip_3, magnitude=0.2)"], max_cycles=2000)
    hit = ctrl_index(env, ["hip_3"])[0]
    deviations = []

    def check(episode, t, command, before, out):
        other = np.arange(env.model.nu) != hit
        np.testing.assert_array_equal(env.data.ctrl[other], command[other])
        assert -1.0 <= env.data.ctrl[hit] <= 1.0
        if abs(command[hit]) < 0.2:  # far from the limits, the noise is not clipped
            deviations.append(env.data.ctrl[hit] - command[hit])

    run_episodes(env, rng, episodes=1, check=check)
    deviations = np.array(deviations)
    assert len(deviations) > 150
    assert abs(deviations.mean()) < 0.05
    assert 0.16 < deviations.std() < 0.24


def test_control_cost_is_charged_on_applied_control(rng):
    env = make(faults=["dead(leg_1)"], ctrl_cost_weight=0.5)
    env.reset(seed=3)
    actions = {agent: np.full(2, 0.8) for agent in env.possible_agents}
    _, _, _, _, infos = env.step(actions)
    applied = env.data.ctrl
    assert np.count_nonzero(applied) == 6
    assert infos["agent_0"]["reward_ctrl"] == pytest.approx(-0.5 * np.sum(applied**2))
    assert infos["agent_0"]["reward_ctrl"] != pytest.approx(-0.5 * 8 * 0.64)


def mamujoco_index():
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        reference = mamujoco_v1.parallel_env("Ant", "4x2", agent_obsk=1)
    return reference.observation_factorization


@pytest.mark.parametrize("kind", ["sensor_noise", "sensor_dropout", "sensor_stuck"])
def test_sensor_fault_effect_on_observations(kind, rng):
    """Corrupts the leg's readings in every agent that sees them; state() stays true."""
    fault = Fault("leg_2", kind, 0.3 if kind == "sensor_noise" else None, start_episode=EPISODE,
                  end_episode=EPISODE + 1, start_step=START, end_step=END)
    env = make(faults=[fault])
    twin = make()  # same seed and actions, no fault: sensor faults do not change the physics
    readings = leg_readings(env, 2)
    index = mamujoco_index()
    twin.reset(seed=0)
    frozen = {}
    noise = []

    def check(episode, t, command, before, out):
        if episode and twin.agents == []:
            twin.reset()
        actions = {agent: command[ctrl_index(env, names)] for agent, names in env.agent_actuators.items()}
        twin_obs = twin.step(actions)[0]
        true_state = twin.state()
        np.testing.assert_array_equal(env.state(), true_state)
        seen = true_state.copy()
        if in_window(episode, t + 1):  # the observation returned after step t is at time t + 1
            if kind == "sensor_dropout":
                seen[readings] = 0.0
            elif kind == "sensor_stuck":
                frozen.setdefault(episode, true_state[readings].copy())
                seen[readings] = frozen[episode]
        for agent, obs in out[0].items():
            expected = seen[index[agent]]
            if kind == "sensor_noise" and in_window(episode, t + 1):
                diff = obs - true_state[index[agent]]
                touched = np.isin(index[agent], readings)
                np.testing.assert_array_equal(diff[~touched], 0.0)
                noise.extend(diff[touched])
            else:
                np.testing.assert_array_equal(obs, expected)
            if not in_window(episode, t + 1):
                np.testing.assert_array_equal(obs, twin_obs[agent])
        mask = out[4]["agent_1"]["fault_mask"]
        np.testing.assert_array_equal(mask, [1.0, 1.0] if in_window(episode, t + 1) else [0.0, 0.0])

    run_episodes(env, rng, check=check)
    if kind == "sensor_noise":
        noise = np.array(noise)
        assert len(noise) > 50 and 0.2 < noise.std() < 0.4


def test_sensor_fault_from_the_first_observation():
    env = make(faults=["sensor_dropout(hip_1)"])
    obs, _ = env.reset(seed=0)
    state = env.state()
    hip = mujoco.mj_name2id(env.model, mujoco.mjtObj.mjOBJ_JOINT, "hip_1")
    qpos_entry = env.model.jnt_qposadr[hip] - 2
    assert state[qpos_entry] != 0.0
    position = list(mamujoco_index()["agent_0"]).index(qpos_entry)
    assert obs["agent_0"][position] == 0.0


def drawn_episodes(env, episodes):
    env.reset(seed=42)
    history = []
    for episode in range(episodes):
        if episode:
            env.reset()
        history.append(tuple(str(f) for f in env.episode_faults))
    return history


def test_probability_and_candidates_reproduce_under_the_same_seed():
    faults = ["dead(leg_1, probability=0.5)", "weak(hip_1|hip_2|hip_3, magnitude=0.5)"]
    first = drawn_episodes(make(faults=faults, max_cycles=1), 60)
    second = drawn_episodes(make(faults=faults, max_cycles=1), 60)
    assert first == second
    hits = sum("dead(leg_1, probability=0.5)" in episode for episode in first)
    assert 15 <= hits <= 45
    picked = {f for episode in first for f in episode if f.startswith("weak")}
    assert picked == {f"weak(hip_{i}, magnitude=0.5)" for i in (1, 2, 3)}
    env = make(faults=faults, max_cycles=1)
    env.reset(seed=43)
    other = [tuple(str(f) for f in env.episode_faults)]
    for _ in range(59):
        env.reset()
        other.append(tuple(str(f) for f in env.episode_faults))
    assert other != first


def test_faults_do_not_change_seeded_initial_states():
    plain, faulty = make(), make(faults=["dead(leg_1, probability=0.5)", "noisy(leg_2)"])
    for seed in (0, 1, 2):
        plain.reset(seed=seed)
        faulty.reset(seed=seed)
        np.testing.assert_array_equal(plain.state(), faulty.state())


def test_episode_counting_across_resets():
    env = make(faults=["dead(leg_4, start_episode=2, end_episode=4)"], max_cycles=2)
    env.reset(seed=0)
    active = []
    for _ in range(6):
        active.append(bool(env.active_faults))
        assert env.episode == len(active) - 1
        env.reset()
    assert active == [False, False, True, True, False, False]


def test_set_faults_applies_from_the_next_step(rng):
    env = make(max_cycles=50)
    env.reset(seed=0)
    env.step(random_actions(env, rng))
    assert env.active_faults == []
    env.set_faults(["dead(agent_3)"])
    assert [str(f) for f in env.active_faults] == ["dead(agent_3)"]
    env.step(random_actions(env, rng))
    np.testing.assert_array_equal(env.data.ctrl[ctrl_index(env, ["hip_4", "ankle_4"])], 0.0)
    env.set_faults([])
    env.step({agent: np.ones(2) for agent in env.possible_agents})
    np.testing.assert_array_equal(env.data.ctrl, 1.0)


def test_active_faults_follow_the_step_window(rng):
    env = make(faults=["inverted(leg_3|leg_4, start_step=2, end_step=4)"], max_cycles=6)
    env.reset(seed=5)
    seen = []
    while env.agents:
        seen.append([str(f) for f in env.active_faults])
        env.step(random_actions(env, rng))
    drawn = str(env.episode_faults[0])
    assert drawn in ("inverted(leg_3, start_step=2, end_step=4)", "inverted(leg_4, start_step=2, end_step=4)")
    assert seen == [[], [], [drawn], [drawn], [], []]


def test_fault_observation_appends_health(rng):
    env = make(faults=["weak(hip_2, magnitude=0.25)", "dead(ankle_3)"], fault_observation=True)
    plain = make()
    obs, _ = env.reset(seed=0)
    plain_obs, _ = plain.reset(seed=0)
    for agent in env.possible_agents:
        assert env.observation_space(agent).shape[0] == plain.observation_space(agent).shape[0] + 2
        np.testing.assert_array_equal(obs[agent][:-2], plain_obs[agent])
        assert env.observation_space(agent).contains(obs[agent])
    np.testing.assert_array_equal(obs["agent_0"][-2:], [1.0, 1.0])
    np.testing.assert_array_equal(obs["agent_1"][-2:], [0.25, 1.0])
    np.testing.assert_array_equal(obs["agent_2"][-2:], [1.0, 0.0])


@pytest.mark.parametrize(
    "target",
    ["leg_1", "front_left_leg", "hip_1", "ankle_4", "agent_2", "right_back_leg"],
)
def test_every_target_name_resolves(target):
    env = make(faults=[f"dead({target})"])
    env.reset(seed=0)
    env.step({agent: np.ones(2) for agent in env.possible_agents})
    assert (env.data.ctrl == 0).sum() in (1, 2)


def test_leg_aliases_hit_the_same_motors():
    a, b = make(faults=["dead(leg_2)"]), make(faults=["dead(front_right_leg)"])
    for env in (a, b):
        env.reset(seed=0)
        env.step({agent: np.ones(2) for agent in env.possible_agents})
    np.testing.assert_array_equal(a.data.ctrl, b.data.ctrl)
    np.testing.assert_array_equal(a.data.ctrl[ctrl_index(a, ["hip_2", "ankle_2"])], 0.0)


def test_unknown_target_names_valid_choices():
    with pytest.raises(ValueError, match="valid targets: .*leg_1.*hip_1.*agent_0"):
        make(faults=["dead(leg_9)"])
    env = make()
    with pytest.raises(ValueError, match="agent_3"):
        env.set_faults(["dead(agent_7)"])


def test_pickle_keeps_the_current_schedule():
    env = make(faults=["dead(leg_1)"])
    env.set_faults(["weak(leg_2, magnitude=0.5)"])
    env.max_cycles = 33
    clone = pickle.loads(pickle.dumps(env))
    assert clone.faults == env.faults
    assert clone.max_cycles == 33
