"""The batched faulty ant (``pz_faultyrobots.make_batched``) against N single envs, bit for bit.

The reference is the single env (itself tested against Gymnasium's Ant-v5 and MaMuJoCo): copy
``c`` reset with ``seed + c`` and stepped with the same actions, reset again (unseeded) whenever
its episode ends, must give exactly the batched env's rows, faults, resets and blow-ups included.
"""

from __future__ import annotations

import numpy as np
import pytest

import pz_faultyrobots
from pz_faultyrobots.ant.faulty_ant import FaultyAntEnv

EVERY_KIND = [
    "dead(leg_1, start_step=4, end_step=20)",
    "weak(hip_2|ankle_3, magnitude=0.3, probability=0.7)",
    "stuck(ankle_4, start_step=3, start_episode=1)",
    "noisy(agent_1, magnitude=0.2, probability=0.5)",
    "delay(hip_3, magnitude=3, start_episode=1)",
    "inverted(hip_4, start_episode=2)",
    "sensor_noise(leg_2, magnitude=0.05, start_step=2)",
    "sensor_dropout(leg_3, probability=0.5, start_episode=1)",
    "sensor_stuck(ankle_1, start_step=5, probability=0.5)",
    "mass(leg_4, magnitude=3, start_step=6, end_step=15)",
    "friction(agent_1|leg_2, magnitude=0.3, probability=0.5)",
    "damping(ankle_1, magnitude=8, start_episode=1)",
]


def rows(observations: dict, env) -> np.ndarray:
    return np.stack([observations[a] for a in env.possible_agents])


def padded_actions(env, actions: np.ndarray) -> dict:
    """The single env's action dict of one copy's padded ``(agents, width)`` action rows."""
    return {a: actions[i, :env.action_space(a).shape[0]] for i, a in enumerate(env.possible_agents)}


def step_side_by_side(kwargs, n=4, steps=120, threads=2, seed=7, hook=None, action_scale=1.5):
    """Step a batched env and ``n`` single envs with the same random actions; assert every row."""
    batched = pz_faultyrobots.make_batched("faulty_ant-v0", num_envs=n, threads=threads, **kwargs)
    singles = [FaultyAntEnv(**batched.env_kwargs) for _ in range(n)]
    observations, infos = batched.reset(seed=seed)
    for c, env in enumerate(singles):
        single_obs, single_infos = env.reset(seed=seed + c)
        np.testing.assert_array_equal(observations[c], rows(single_obs, env))
        for key, value in single_infos["agent_0"].items():
            np.testing.assert_array_equal(infos[key][c, 0], value, err_msg=key)
    rng = np.random.default_rng(seed)
    ended = 0
    for t in range(steps):
        if hook is not None:
            hook(t, batched, singles)
        actions = rng.uniform(-action_scale, action_scale, (n, len(batched.possible_agents), batched.act_size))
        actions = actions.astype(np.float32)
        observations, rewards, terminations, truncations, infos = batched.step(actions)
        assert observations.dtype == batched.observation_dtype
        for c, env in enumerate(singles):
            single_obs, single_rewards, single_terms, single_truncs, single_infos = env.step(
                padded_actions(env, actions[c]))
            over = env.agents == []
            assert bool(infos["_final"][c]) == over
            seen = infos["final_obs"][c] if over else observations[c]
            seen_infos = infos["final_info"] if over else infos
            np.testing.assert_array_equal(seen, rows(single_obs, env), err_msg=f"step {t} copy {c}")
            for i, agent in enumerate(env.possible_agents):
                assert rewards[c, i] == single_rewards[agent]
                assert terminations[c, i] == single_terms[agent] and truncations[c, i] == single_truncs[agent]
                for key, value in single_infos[agent].items():
                    np.testing.assert_array_equal(seen_infos[key][c, i, :len(value)] if key == "fault_mask"
                                                  else seen_infos[key][c, i], value, err_msg=f"{key} step {t}")
            if over:
                ended += 1
                assert batched.end_reasons[c] is None  # its next episode is running
                np.testing.assert_array_equal(infos["final_info"]["state"][c], env.state())
                single_obs, single_infos = env.reset()
                np.testing.assert_array_equal(observations[c], rows(single_obs, env))
                for key, value in single_infos["agent_0"].items():
                    np.testing.assert_array_equal(infos[key][c, 0, :len(np.atleast_1d(value))]
                                                  if key == "fault_mask" else infos[key][c, 0], value)
            np.testing.assert_array_equal(batched.state()[c], env.state())
    batched.close()
    return ended


@pytest.mark.parametrize("partition", ["4x2", "2x4", "8x1"])
def test_equals_single_envs_with_every_fault_kind(partition):
    kwargs = dict(partition=partition, max_cycles=25, faults=EVERY_KIND, fault_observation=True)
    assert step_side_by_side(kwargs) >= 16  # several episodes per copy: the schedules' later episodes


@pytest.mark.parametrize("kwargs", [
    dict(observation_dtype="float32", include_cfrc_ext_in_observation=False, obsk=2, max_cycles=30),
    dict(healthy_z_range=(0.45, 1.0), max_cycles=1000),  # unhealthy terminations at different steps
    dict(healthy_z_range=(0.45, 1.0), terminate_when_unhealthy=False, max_cycles=60),  # unhealthy, going on
    dict(partition="2x4d", faults=["sensor_noise(agent_0, start_step=1)"], ctrl_cost_weight=0.1, frame_skip=3,
         max_cycles=40),
])
def test_equals_single_envs_across_settings(kwargs):
    step_side_by_side(kwargs, n=3, steps=80, threads=1)


def test_terminations_come_at_different_steps():
    ended = step_side_by_side(dict(healthy_z_range=(0.45, 1.0)), n=4, steps=60)
    assert ended > 4


def test_a_blown_up_copy_ends_alone_and_restarts():
    def blow_up(t, batched, singles):
        if t == 5:
            batched.env_at(2).data.qvel[:] = 1e30
            singles[2].data.qvel[:] = 1e30

    kwargs = dict(terminate_when_unhealthy=False, max_cycles=50)
    batched = pz_faultyrobots.make_batched("faulty_ant-v0", num_envs=3, **kwargs)
    batched.reset(seed=0)
    step_side_by_side(kwargs, n=3, steps=12, hook=blow_up)
    for _ in range(5):
        batched.step(np.zeros((3, 4, 2)))
    batched.env_at(1).data.qvel[:] = 1e30
    observations, rewards, terminations, _, infos = batched.step(np.zeros((3, 4, 2)))
    assert terminations[:, 0].tolist() == [False, True, False]
    assert infos["final_info"]["physics_unstable"][1, 0] == 1.0 and infos["physics_unstable"][1, 0] == 0.0
    assert rewards[1, 0] == 0.0 and np.isfinite(infos["final_obs"]).all()
    assert batched.step_counts.tolist() == [6, 0, 6]


def test_faults_set_on_some_copies_mid_episode():
    def change(t, batched, singles):
        def both(faults, copies):
            batched.set_faults(faults, copies=copies)
            for c in copies:
                singles[c].set_faults(faults)

        if t == 0:  # a delay that starts later: its copy keeps the command history from the first step
            both(["delay(hip_3, magnitude=4, start_episode=9)"], [1])
        if t == 10:
            both(["stuck(leg_1)", "delay(leg_2, magnitude=2)"], [0, 2])
            both(["delay(hip_3, magnitude=4)"], [1])
        if t == 30:
            both([], [0])
        if t == 40:  # copies have just reset: a stuck motor freezes the first step's zero control
            assert batched.step_counts.tolist() == [0, 0, 0]
            both(["stuck(leg_3)"], [0, 1])

    kwargs = dict(max_cycles=40, terminate_when_unhealthy=False)
    step_side_by_side(kwargs, n=3, steps=70, hook=change)


def test_health_range_boundary_is_healthy():
    """A torso exactly at the low end of ``healthy_z_range`` is healthy (Ant-v5's closed range)."""
    probe = FaultyAntEnv()
    probe.reset(seed=3)
    probe.step({a: np.zeros(2) for a in probe.possible_agents})
    z = float(probe.data.qpos[2])
    kwargs = dict(healthy_z_range=(z, 1.0))
    batched = pz_faultyrobots.make_batched("faulty_ant-v0", num_envs=1, **kwargs)
    batched.reset(seed=3)
    _, _, terminations, _, infos = batched.step(np.zeros((1, 4, 2)))
    assert not terminations[0, 0] and infos["reward_survive"][0, 0] == 1.0


def test_set_faults_is_all_or_nothing_and_per_copy():
    batched = pz_faultyrobots.make_batched("faulty_ant-v0", num_envs=3, faults=["dead(leg_1)"])
    batched.reset(seed=0)
    with pytest.raises(ValueError, match="valid targets"):
        batched.set_faults(["dead(leg_9)"], copies=[1])
    with pytest.raises(ValueError, match=r"copies must be ints in \[0, 3\)"):
        batched.set_faults([], copies=[0, 3])
    assert [str(f) for f in batched.faults(1)] == ["dead(leg_1)"]
    batched.set_faults(["weak(leg_2)"], copies=[1])
    assert [str(f) for f in batched.faults(0)] == ["dead(leg_1)"]
    assert [str(f) for f in batched.faults(1)] == ["weak(leg_2, magnitude=0.5)"]
    assert [f.target for f in batched.active_faults(1)] == ["leg_2"]
    _, _, _, _, infos = batched.step(np.zeros((3, 4, 2)))
    assert infos["fault_mask"][0, 0].tolist() == [1.0, 1.0] and infos["fault_mask"][1, 0].tolist() == [0.0, 0.0]
    assert infos["fault_mask"][1, 1].tolist() == [1.0, 1.0]


def test_seeds_and_resume_state():
    a = pz_faultyrobots.make_batched("faulty_ant-v0", num_envs=3)
    b = pz_faultyrobots.make_batched("faulty_ant-v0", num_envs=3)
    first, _ = a.reset(seed=[5, 6, 7])
    second, _ = b.reset(seed=5)
    np.testing.assert_array_equal(first, second)
    assert not np.array_equal(first[0], first[1])
    a.step(np.zeros((3, 4, 2)))
    assert a.env_at(1).step_count == 1
    np.testing.assert_array_equal(a.env_at(1).state(), a.state()[1])
    state = b.get_resume_state(2)  # at the start of an episode: replays it
    b.set_resume_state(state, 2)
    with pytest.raises(RuntimeError, match="before reset"):
        b.step(np.zeros((3, 4, 2)))
    again, _ = b.reset()
    np.testing.assert_array_equal(again[2], second[2])


@pytest.mark.parametrize("actions, error, match", [
    (np.zeros((2, 4, 2)), ValueError, r"shape \(3, 4, 2\)"),
    (np.zeros((3, 4, 3)), ValueError, r"shape \(3, 4, 2\)"),
    (np.full((3, 4, 2), "a"), TypeError, "real numbers"),
    ("left", TypeError, "real numbers"),
])
def test_bad_actions_raise_before_anything_moves(actions, error, match):
    batched = pz_faultyrobots.make_batched("faulty_ant-v0", num_envs=3)
    batched.reset(seed=0)
    before = batched.state()
    with pytest.raises(error, match=match):
        batched.step(actions)
    nan = np.zeros((3, 4, 2))
    nan[1, 2, 0] = np.nan
    with pytest.raises(ValueError, match=r"copies \[1\] contain NaN"):
        batched.step(nan)
    assert batched.step_counts.tolist() == [0, 0, 0]
    np.testing.assert_array_equal(batched.state(), before)
    assert batched.env_at(1).data.time == 0.0


@pytest.mark.parametrize("call, error, match", [
    (lambda: pz_faultyrobots.make_batched("faulty_ant-v0", num_envs=0), ValueError, "num_envs"),
    (lambda: pz_faultyrobots.make_batched("faulty_ant-v0", num_envs=2.5), TypeError, "num_envs"),
    (lambda: pz_faultyrobots.make_batched("faulty_ant-v0", threads=0), ValueError, "threads"),
    (lambda: pz_faultyrobots.make_batched("faulty_ant-v0", render_mode="rgb_array"), ValueError, "does not render"),
    (lambda: pz_faultyrobots.make_batched("faulty_ant-v0", partition="3x3"), ValueError, "partition"),
    (lambda: pz_faultyrobots.make_batched("nothing-v0"), ValueError, "Unknown env id"),
    (lambda: pz_faultyrobots.make_batched("faulty_ant-v0", num_envs=2).reset(seed=-1), ValueError, "seed"),
    (lambda: pz_faultyrobots.make_batched("faulty_ant-v0", num_envs=2).reset(seed=[1]), TypeError, "one per copy"),
    (lambda: pz_faultyrobots.make_batched("faulty_ant-v0", num_envs=2).step(np.zeros((2, 4, 2))), RuntimeError,
     "before reset"),
])
def test_bad_arguments_name_the_valid_choices(call, error, match):
    with pytest.raises(error, match=match):
        call()


def test_spaces_sizes_and_padding():
    batched = pz_faultyrobots.make_batched("faulty_ant-v0", num_envs=2, partition="8x1")
    assert batched.obs_sizes == [29, 32] * 4 and batched.obs_size == 32 and batched.act_size == 1
    observations, infos = batched.reset(seed=0)
    assert observations.shape == (2, 8, 32) and infos["fault_mask"].shape == (2, 8, 1)
    assert (observations[:, 0::2, 29:] == 0).all()
    batched.close()
    batched.close()  # idempotent
    with pytest.raises(RuntimeError, match="closed"):
        batched.reset()


def opponent_policy(rows: np.ndarray) -> np.ndarray:
    """A fixed function of the opponents' rows (both faces must show them the same rows)."""
    return np.tanh(rows[:, :2] * 0.5 + rows[:, 2:4])


@pytest.mark.parametrize("kwargs, indicator, teams", [
    (dict(partition="4x2", max_cycles=30, faults=EVERY_KIND, fault_observation=True), False, {}),
    (dict(partition="8x1", max_cycles=20, healthy_z_range=(0.4, 1.0)), True, {}),
    (dict(partition="4x2", max_cycles=30), True, dict(agents=["agent_2", "agent_0"], opponents=["agent_1", "agent_3"],
                                                      opponent_policy=opponent_policy)),
])
def test_vec_env_face_equals_the_slot_vec_env_of_single_copies(kwargs, indicator, teams):
    """SB3's face: the same slots, rewards, dones and infos as PettingZooVecEnv over single envs
    (with some agents as opponents played by one batched policy: self-play's layout)."""
    pytest.importorskip("stable_baselines3")  # not in the lowest-versions venv (make test-min)
    from pz_faultyrobots.wrappers.sb3 import BatchedVecEnv, PettingZooVecEnv

    n = 3
    batched = BatchedVecEnv(pz_faultyrobots.make_batched("faulty_ant-v0", num_envs=n, threads=2, **kwargs),
                            agent_indicator=indicator, state=True, **teams)
    reference = PettingZooVecEnv([lambda: pz_faultyrobots.make("faulty_ant-v0", **kwargs)] * n,
                                 agent_indicator=indicator, state=True, **teams)
    assert batched.observation_space == reference.observation_space
    assert batched.action_space == reference.action_space and batched.num_envs == reference.num_envs
    batched.seed(11)
    reference.seed(11)
    np.testing.assert_array_equal(batched.reset(), reference.reset())
    assert_same_infos(batched.reset_infos, reference.reset_infos)
    rng = np.random.default_rng(0)
    ends = 0
    for t in range(70):
        if t == kwargs["max_cycles"] - 1:  # terminated on the step it is truncated: not a time limit
            batched.batched.env_at(1).data.qvel[:] = 1e30
            reference.runners[1].env.data.qvel[:] = 1e30
        actions = rng.uniform(-1, 1, (batched.num_envs, *batched.action_space.shape)).astype(np.float32)
        batched.step_async(actions)
        reference.step_async(actions)
        got, want = batched.step_wait(), reference.step_wait()
        for a, b in zip(got[:3], want[:3]):
            assert a.dtype == b.dtype
            np.testing.assert_array_equal(a, b)
        # one slot at a time (as the loop reads them) on even steps, all at once (VecMonitor) on odd ones
        slots = [got[3][i] for i in range(len(got[3]))] if t % 2 == 0 else list(got[3])
        assert_same_infos(slots, want[3])
        for key in ("reward_forward", "x_position", "physics_unstable"):  # the arrays the run driver reads
            expected = np.array([info[key] for info in want[3]]).reshape(n, batched.n_agents)
            np.testing.assert_array_equal(got[3].values(key), expected, err_msg=key)
        np.testing.assert_array_equal(batched.opponent_observations, reference.opponent_observations)
        ends += int(got[2].sum())
    assert ends > 0
    assert batched.env_method("get_resume_state", indices=[0])[0]["episode"] == \
        reference.env_method("get_resume_state", indices=[0])[0]["episode"]
    batched.env_method("set_faults", ["dead(leg_1)"], indices=[batched.n_agents])  # copy 1 only
    assert [str(f) for f in batched.batched.faults(1)] == ["dead(leg_1)"] and batched.batched.faults(0) == \
        batched.batched.envs[0].faults
    assert batched.get_attr("max_cycles", [0]) == [kwargs["max_cycles"]]
    batched.close()
    reference.close()


def assert_same_infos(got: list, want: list) -> None:
    assert len(got) == len(want)
    for a, b in zip(got, want):
        assert sorted(a) == sorted(b)
        for key in b:
            if isinstance(b[key], dict):
                assert_same_infos([a[key]], [b[key]])
            else:
                np.testing.assert_array_equal(a[key], b[key], err_msg=key)


@pytest.mark.parametrize("kwargs", [
    dict(max_cycles=25, faults=EVERY_KIND[:2] + ["sensor_dropout(leg_1, start_step=3)", "sensor_noise(hip_4)"],
         fault_observation=True),
    dict(max_cycles=1000, healthy_z_range=(0.45, 1.0), include_cfrc_ext_in_observation=False,
         observation_dtype="float32"),
])
def test_gymnasium_make_vec_equals_sync_vector_env_of_single_envs(kwargs):
    """Gymnasium's face: what ``SyncVectorEnv`` (same-step autoreset) over ``FaultyAnt-v0`` gives."""
    import gymnasium

    if not hasattr(gymnasium.vector, "AutoresetMode"):
        pytest.skip("Gymnasium 1.0 has no same-step SyncVectorEnv to compare with")
    n = 3
    vector = gymnasium.make_vec("faultyrobots/FaultyAnt-v0", num_envs=n, vectorization_mode="vector_entry_point",
                                threads=2, **kwargs)
    reference = gymnasium.vector.SyncVectorEnv([lambda: gymnasium.make("faultyrobots/FaultyAnt-v0", **kwargs)] * n,
                                               autoreset_mode=gymnasium.vector.AutoresetMode.SAME_STEP)
    assert vector.metadata["autoreset_mode"] == gymnasium.vector.AutoresetMode.SAME_STEP
    assert vector.observation_space == reference.observation_space
    assert vector.single_action_space == reference.single_action_space
    got, want = vector.reset(seed=4), reference.reset(seed=4)
    np.testing.assert_array_equal(got[0], want[0])
    assert_same_vector_infos(got[1], want[1])
    rng = np.random.default_rng(1)
    finals = 0
    for _ in range(60):
        actions = rng.uniform(-1, 1, (n, 8)).astype(np.float32)
        got, want = vector.step(actions), reference.step(actions)
        for a, b in zip(got[:4], want[:4]):
            np.testing.assert_array_equal(a, b)
            assert a.dtype == b.dtype
        assert_same_vector_infos(got[4], want[4])
        finals += int(got[4].get("_final_obs", np.zeros(n)).sum())
    assert finals > 0
    vector.close()


def test_gymnasium_make_vec_steps_as_single_envs_on_every_version():
    """On every Gymnasium the package supports (1.0 included, run by ``make test-min``): the
    vector entry point's copies follow single ``FaultyAnt-v0`` envs, faults included."""
    import gymnasium

    n, kwargs = 2, dict(max_cycles=1000, faults=["weak(hip_1, magnitude=0.3)", "sensor_noise(ankle_2)"])
    vector = gymnasium.make_vec("faultyrobots/FaultyAnt-v0", num_envs=n, vectorization_mode="vector_entry_point",
                                **kwargs)
    singles = [gymnasium.make("faultyrobots/FaultyAnt-v0", **kwargs) for _ in range(n)]
    observations, _ = vector.reset(seed=9)
    np.testing.assert_array_equal(observations, [env.reset(seed=9 + i)[0] for i, env in enumerate(singles)])
    rng = np.random.default_rng(2)
    for _ in range(15):
        actions = rng.uniform(-1, 1, (n, 8))
        observations, rewards, _, _, _ = vector.step(actions)
        steps = [env.step(a) for env, a in zip(singles, actions)]
        np.testing.assert_array_equal(observations, [s[0] for s in steps])
        np.testing.assert_array_equal(rewards, [s[1] for s in steps])


def assert_same_vector_infos(got: dict, want: dict) -> None:
    assert sorted(got) == sorted(want)
    for key, value in want.items():
        if isinstance(value, dict):
            assert_same_vector_infos(got[key], value)
        elif np.asarray(value).dtype == object:  # final_obs: rows where copies ended, None elsewhere
            assert len(got[key]) == len(value)
            for a, b in zip(got[key], value):
                assert (a is None) == (b is None)
                if b is not None:
                    np.testing.assert_array_equal(a, b, err_msg=key)
                    assert a.dtype == b.dtype
        else:
            np.testing.assert_array_equal(got[key], value, err_msg=key)
            assert np.asarray(got[key]).dtype == np.asarray(value).dtype, key


def test_one_agent_gymnasium_ant_sees_its_sensor_faults():
    import gymnasium

    env = gymnasium.make("faultyrobots/FaultyAnt-v0", faults=["sensor_dropout(leg_1)"])
    healthy = gymnasium.make("faultyrobots/FaultyAnt-v0")
    observation, _ = env.reset(seed=0)
    reference, _ = healthy.reset(seed=0)
    readings = env.unwrapped.ant.injector.targets["leg_1"].readings
    assert (observation[readings] == 0).all() and (reference[readings] != 0).any()
    others = np.setdiff1d(np.arange(len(observation)), readings)
    np.testing.assert_array_equal(observation[others], reference[others])
