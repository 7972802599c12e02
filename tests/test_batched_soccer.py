"""Batched soccer twos (``pz_faultyrobots.make_batched("soccer_twos-v0")``) against N single envs, bit for bit.

The reference is the single env: copy ``c`` reset with ``seed + c`` and stepped with the same
actions, reset again (unseeded, with its own ``default_reset_options``) whenever its game ends,
must give exactly the batched env's rows: observations, rewards, terminations, truncations, every
info value and the states, across goals, kickoffs, faults and blow-ups. Goals are rare in random
play, so the scenes put balls into goals on purpose: reset options that roll the ball over the
goal line, and a hook that moves balls, mid-game and in both envs alike (through ``data``, as
``env_at(c)`` allows), over a goal line or in front of a striker (a kick when it drives forward).
"""

from __future__ import annotations

import numpy as np
import pytest

import pz_faultyrobots
from pz_faultyrobots.soccer.arena import PLAYERS
from pz_faultyrobots.soccer.soccer_base import SoccerPhysics
from pz_faultyrobots.soccer.soccer_twos import SoccerTwosEnv

EVERY_KIND = [
    "dead(blue_striker, start_step=4, end_step=20)",
    "weak(blue_goalie|purple_striker.rotate, magnitude=0.3, probability=0.7)",
    "stuck(purple_striker, start_step=3, start_episode=1)",
    "noisy(blue, magnitude=0.2, probability=0.5)",
    "delay(blue_striker.forward, magnitude=3, start_episode=1)",
    "inverted(purple_goalie.lateral, start_episode=2)",
    "sensor_noise(purple_goalie, magnitude=0.05, start_step=2)",
    "sensor_dropout(blue_goalie, probability=0.5, start_episode=1)",
    "sensor_stuck(purple, start_step=5, probability=0.5)",
    "mass(blue_goalie, magnitude=4, start_step=5, end_step=14)",
    "friction(purple|blue_striker, magnitude=0.2, probability=0.5)",
    "damping(purple_striker, magnitude=3, start_episode=1)",
]
#: balls rolling over a goal line from a reset: blue scores (+x), purple scores (-x)
INTO_PURPLES_GOAL = {"ball": (15.7, 1.0, 4.0, 0.0)}
INTO_BLUES_GOAL = {"ball": (-15.7, -1.5, -4.0, 0.0)}
#: blue's striker touching the ball with its front: driving forward kicks it
KICK_SCENE = {"ball": (2.0, 0.0), "players": {"blue_striker": (1.3, 0.0, 0.0)}}


def rows(values: dict) -> np.ndarray:
    return np.stack([values[p] for p in PLAYERS])


def random_actions(rng, action_type: str, n: int) -> np.ndarray:
    if action_type == "discrete":
        actions = rng.integers(0, 3, (n, 4, 3))
        actions[..., 0] = np.where(rng.random((n, 4)) < 0.5, 1, actions[..., 0])  # drive forward often: kicks
        return actions
    if action_type == "discrete_flat":
        return rng.integers(0, 27, (n, 4))
    return rng.uniform(-1.5, 1.5, (n, 4, 3)).astype(np.float32)


def assert_infos(batched_infos: dict, c: int, single_infos: dict, where: str) -> None:
    for i, player in enumerate(PLAYERS):
        assert sorted(single_infos[player]) == sorted(k for k in batched_infos
                                                      if k not in ("_final", "final_obs", "final_info", "state"))
        for key, value in single_infos[player].items():
            np.testing.assert_array_equal(batched_infos[key][c, i], value, err_msg=f"{key} {where}")


def put_ball(env, x: float, y: float, vx: float) -> None:
    """Move the ball to ``(x, y)`` rolling at ``vx`` (both envs alike, through ``data``)."""
    physics = env.physics
    physics.data.qpos[physics.ball_qpos:physics.ball_qpos + 2] = (x, y)
    physics.data.qvel[physics.ball_qvel:physics.ball_qvel + 2] = (vx, 0.0)


def step_side_by_side(kwargs, n=4, steps=100, threads=2, seed=7, hook=None, defaults=None, options=None):
    """Step a batched env and ``n`` single envs with the same random actions; assert every row.

    ``defaults``: each copy's ``default_reset_options``; ``options``: the first reset's (one per
    copy). Returns counts of what happened (episode ends by reason, goals, kickoffs)."""
    batched = pz_faultyrobots.make_batched("soccer_twos-v0", num_envs=n, threads=threads, **kwargs)
    singles = [SoccerTwosEnv(**batched.env_kwargs) for _ in range(n)]
    for c in range(n if defaults is not None else 0):
        batched.env_at(c).default_reset_options = defaults[c]
        singles[c].default_reset_options = defaults[c]
    observations, infos = batched.reset(seed=seed, options=options)
    assert observations.shape == (n, 4, batched.obs_size) and observations.dtype == batched.observation_dtype
    for c, env in enumerate(singles):
        single_obs, single_infos = env.reset(seed=seed + c, options=None if options is None else options[c])
        np.testing.assert_array_equal(observations[c], rows(single_obs))
        assert_infos(infos, c, single_infos, "at reset")
    np.testing.assert_array_equal(batched.state(), np.stack([env.state() for env in singles]))
    rng = np.random.default_rng(seed)
    counts = {"goal": 0, "physics_unstable": 0, "max_cycles": 0, "goals": 0, "kickoffs": 0}
    for t in range(steps):
        if hook is not None:
            hook(t, batched, singles)
        actions = random_actions(rng, batched.action_type, n)
        observations, rewards, terminations, truncations, infos = batched.step(actions)
        assert observations.dtype == batched.observation_dtype
        for c, env in enumerate(singles):
            single = env.step({p: actions[c, i] for i, p in enumerate(PLAYERS)})
            single_obs, single_rewards, single_terms, single_truncs, single_infos = single
            over = env.agents == []
            assert bool(infos["_final"][c]) == over, f"step {t} copy {c}"
            seen = infos["final_obs"][c] if over else observations[c]
            seen_infos = infos["final_info"] if over else infos
            np.testing.assert_array_equal(seen, rows(single_obs), err_msg=f"step {t} copy {c}")
            np.testing.assert_array_equal(rewards[c], rows(single_rewards), err_msg=f"rewards step {t} copy {c}")
            np.testing.assert_array_equal(terminations[c], rows(single_terms))
            np.testing.assert_array_equal(truncations[c], rows(single_truncs))
            assert_infos(seen_infos, c, single_infos, f"step {t} copy {c}")
            goal = single_infos["blue_striker"]["goal"]
            counts["goals"] += goal != 0
            counts["kickoffs"] += goal != 0 and not over
            if over:
                counts[env.end_reason] += 1
                assert batched.end_reasons[c] is None  # its next game is running
                np.testing.assert_array_equal(infos["final_info"]["state"][c], env.state())
                single_obs, single_infos = env.reset()
                np.testing.assert_array_equal(observations[c], rows(single_obs), err_msg=f"reset step {t} copy {c}")
                assert_infos(infos, c, single_infos, f"reset step {t} copy {c}")
        np.testing.assert_array_equal(batched.state(), np.stack([env.state() for env in singles]))
        assert batched.step_counts.tolist() == [env.step_count for env in singles]
    assert batched.episodes.tolist() == [env.episode for env in singles]
    batched.close()
    return counts


def goal_scenes(every: int = 9):
    """A hook that rolls copy ``(t // every) % n``'s ball over a goal line now and then, and puts
    the next copy's ball in front of blue's striker (a kick if it drives forward now), in both envs
    alike."""
    def hook(t, batched, singles):
        if t % every == every - 1:
            c = (t // every) % len(singles)
            x, vx = (15.7, 4.0) if (t // every) % 2 else (-15.7, -4.0)
            put_ball(batched.env_at(c), x, 0.5, vx)
            put_ball(singles[c], x, 0.5, vx)
            c = (c + 1) % len(singles)
            for env in (batched.env_at(c), singles[c]):
                striker = env.physics.player_qpos[0]
                x, y, yaw = env.data.qpos[striker]
                put_ball(env, x + 0.7 * np.cos(yaw), y + 0.7 * np.sin(yaw), 0.0)
    return hook


@pytest.mark.parametrize("kwargs", [
    dict(),  # rays, discrete, 3 frames
    dict(action_type="continuous", frame_stack=1, observation_dtype="float64", ray_length=5.0),
    dict(action_type="discrete_flat", obs_type="vector", frame_stack=4),
    dict(obs_type="vector", vector_scale=True, action_type="continuous"),
])
def test_equals_single_envs_across_observations_and_actions(kwargs, monkeypatch):
    kicks = []
    kick = SoccerPhysics._kick

    def counted(physics, forward):
        before = physics.data.qvel.copy()
        kick(physics, forward)
        kicks.append(not np.array_equal(before, physics.data.qvel))

    monkeypatch.setattr(SoccerPhysics, "_kick", counted)
    counts = step_side_by_side({**kwargs, "max_cycles": 20}, n=3, steps=70, hook=goal_scenes(),
                               defaults=[None, KICK_SCENE, None], options=[INTO_PURPLES_GOAL, KICK_SCENE, INTO_BLUES_GOAL])
    assert counts["max_cycles"] >= 3 and counts["goal"] >= 4
    assert sum(kicks) >= 4  # half of them the batched env's


@pytest.mark.parametrize("kwargs, threads", [
    (dict(), 2),
    (dict(obs_type="vector", vector_scale=True, observation_dtype="float64"), 1),
])
def test_equals_single_envs_with_every_fault_kind(kwargs, threads):
    kwargs = dict(kwargs, max_cycles=20, faults=EVERY_KIND, fault_observation=True)
    counts = step_side_by_side(kwargs, n=4, steps=90, threads=threads)
    assert counts["max_cycles"] >= 16  # several games per copy: the schedules' later episodes


@pytest.mark.parametrize("kwargs", [
    dict(reward_mode="roles", shaping=("ball_seen", "face_ball"), terminate_on_goal=False, fault_observation=True,
         faults=["sensor_noise(blue_striker, magnitude=0.05)", "noisy(purple_goalie)", "dead(blue_goalie.rotate)"]),
    dict(reward_mode="team", shaping=("ball_to_goal", "approach_ball", "behind_ball", "guard_goal"),
         shaping_roles=("striker", "goalie"), shaping_weights={"guard_goal": {"goalie": 0.05}}, terminate_on_goal=False),
    dict(reward_mode="team", shaping=("ball_seen", "ball_to_goal"), kick_speed=0.0, kickoff_jitter=2.0,
         obs_type="vector", faults=["sensor_stuck(purple_striker, start_step=3)"]),
])
def test_goals_kickoffs_and_shaping_equal_single_envs(kwargs):
    defaults = [{"ball_advance": 12.0, "striker_advance": 11.0}, INTO_BLUES_GOAL, None, INTO_PURPLES_GOAL]
    counts = step_side_by_side({**kwargs, "max_cycles": 40}, n=4, steps=90, hook=goal_scenes(7), defaults=defaults,
                               options=[INTO_PURPLES_GOAL, None, INTO_BLUES_GOAL, None])
    assert counts["goals"] >= 8
    if kwargs.get("terminate_on_goal", True):
        assert counts["goal"] >= 8  # INTO_..._GOAL defaults: a goal right after each automatic reset
    else:
        assert counts["kickoffs"] >= 8 and counts["goal"] == 0


def test_a_blown_up_copy_ends_alone_and_restarts():
    def blow_up(t, batched, singles):
        for env in (batched.env_at(t % 3), singles[t % 3]):
            physics = env.physics
            if t in (5, 17):  # a MuJoCo divergence warning (it resets the data)
                env.data.qvel[:] = 1e30
            if t == 9:  # implausibly fast, with the ball past the goal line: no goal
                env.data.qpos[physics.ball_qpos:physics.ball_qpos + 2] = (16.6, 0.0)
                env.data.qvel[physics.player_qvel[1, 0]] = 5e3
            if t == 13:  # the ball far outside the arena
                env.data.qpos[physics.ball_qpos] = 1e6

    counts = step_side_by_side(dict(max_cycles=50, shaping=("ball_seen", "approach_ball")), n=3, steps=25,
                               hook=blow_up)
    assert counts["physics_unstable"] == 4 and counts["goals"] == 0
    batched = pz_faultyrobots.make_batched("soccer_twos-v0", num_envs=3)
    batched.reset(seed=0)
    for _ in range(5):
        batched.step(np.zeros((3, 4, 3), dtype=np.int64))
    batched.env_at(1).data.qvel[:] = 1e30
    observations, rewards, terminations, _, infos = batched.step(np.zeros((3, 4, 3), dtype=np.int64))
    assert terminations[:, 0].tolist() == [False, True, False]
    assert infos["final_info"]["physics_unstable"][1, 0] == 1.0 and infos["physics_unstable"][1, 0] == 0.0
    assert np.isfinite(infos["final_obs"]).all() and infos["final_info"]["goal"][1, 0] == 0.0
    assert batched.step_counts.tolist() == [6, 0, 6]


def test_faults_set_on_some_copies_mid_game():
    def change(t, batched, singles):
        if t == 10:
            batched.set_faults(["stuck(blue_striker)", "delay(purple, magnitude=2)"], copies=[0, 2])
            for c in (0, 2):
                singles[c].set_faults(["stuck(blue_striker)", "delay(purple, magnitude=2)"])
        if t == 20:  # a curriculum's next stage, for copy 1's automatic resets
            batched.env_at(1).default_reset_options = {"ball_advance": 9.0, "striker_advance": 8.0}
            singles[1].default_reset_options = {"ball_advance": 9.0, "striker_advance": 8.0}
        if t == 30:
            batched.set_faults(["sensor_noise(blue_goalie)"], copies=0)
            singles[0].set_faults(["sensor_noise(blue_goalie)"])

    step_side_by_side(dict(max_cycles=40, fault_observation=True), n=3, steps=60, hook=change)


def test_default_reset_options_are_each_copys_own():
    batched = pz_faultyrobots.make_batched("soccer_twos-v0", num_envs=3, max_cycles=2, kickoff_jitter=0.0)
    batched.default_reset_options = {"ball_advance": -5.0}
    batched.env_at(2).default_reset_options = {"ball_advance": 7.0}
    assert batched.default_reset_options == {"ball_advance": -5.0}
    batched.reset(seed=0)
    ball = batched.envs[0].physics.ball_qpos
    assert batched.state()[:, ball].tolist() == [-5.0, -5.0, 7.0]
    batched.step(np.zeros((3, 4, 3), dtype=np.int64))
    _, _, _, truncations, infos = batched.step(np.zeros((3, 4, 3), dtype=np.int64))
    assert truncations.all() and infos["_final"].all()
    assert batched.state()[:, ball].tolist() == [-5.0, -5.0, 7.0]  # the automatic resets used them
    batched.reset(seed=0, options={"ball": (1.0, 2.0)})
    assert batched.state()[:, ball].tolist() == [1.0, 1.0, 1.0]
    batched.reset(seed=0, options=[None, {"ball_advance": 3.0}, None])
    assert batched.state()[:, ball].tolist() == [-5.0, 3.0, 7.0]
    with pytest.raises(ValueError, match="ball_advance"):
        batched.default_reset_options = {"ball_advance": 99.0}
    with pytest.raises(TypeError, match="one per copy"):
        batched.reset(options=[None])
    batched.env_at(1).max_cycles = 5  # read again at the next step (or _attributes_changed)
    batched.reset(seed=0)
    for _ in range(2):
        _, _, _, truncations, _ = batched.step(np.zeros((3, 4, 3), dtype=np.int64))
    assert truncations[:, 0].tolist() == [True, False, True]


def test_seeds_and_resume_state():
    a = pz_faultyrobots.make_batched("soccer_twos-v0", num_envs=3)
    b = pz_faultyrobots.make_batched("soccer_twos-v0", num_envs=3)
    first, _ = a.reset(seed=[5, 6, 7])
    second, _ = b.reset(seed=5)
    np.testing.assert_array_equal(first, second)
    assert not np.array_equal(first[0], first[1])
    a.step(np.ones((3, 4, 3), dtype=np.int64))
    env = a.env_at(1)
    assert env.step_count == 1 and len(env._frames) == 3
    np.testing.assert_array_equal(env.state(), a.state()[1])
    state = b.get_resume_state(2)  # at the start of a game: replays it
    b.set_resume_state(state, 2)
    with pytest.raises(RuntimeError, match="before reset"):
        b.step(np.zeros((3, 4, 3), dtype=np.int64))
    again, _ = b.reset()
    np.testing.assert_array_equal(again[2], second[2])


@pytest.mark.parametrize("kwargs, actions, error, match", [
    ({}, np.zeros((2, 4, 3), dtype=np.int64), ValueError, r"shape \(3, 4, 3\)"),
    ({}, np.zeros((3, 4, 3)), TypeError, "integers"),
    ({}, np.full((3, 4, 3), 3), ValueError, r"copies \[0, 1, 2\]"),
    ({}, np.full((3, 4, 3), True), TypeError, "integers"),
    ({}, "left", TypeError, "integers"),
    ({"action_type": "discrete_flat"}, np.full((3, 4), 27), ValueError, r"\[0, 27\)"),
    ({"action_type": "discrete_flat"}, np.zeros((3, 4, 3), dtype=np.int64), ValueError, r"shape \(3, 4\)"),
    ({"action_type": "continuous"}, np.zeros((3, 4, 2)), ValueError, r"shape \(3, 4, 3\)"),
    ({"action_type": "continuous"}, np.full((3, 4, 3), "a"), TypeError, "real numbers"),
])
def test_bad_actions_raise_before_anything_moves(kwargs, actions, error, match):
    batched = pz_faultyrobots.make_batched("soccer_twos-v0", num_envs=3, **kwargs)
    batched.reset(seed=0)
    before = batched.state()
    with pytest.raises(error, match=match):
        batched.step(actions)
    if kwargs.get("action_type") == "continuous":
        nan = np.zeros((3, 4, 3))
        nan[1, 2, 0] = np.nan
        with pytest.raises(ValueError, match=r"copies \[1\] contain NaN"):
            batched.step(nan)
    assert batched.step_counts.tolist() == [0, 0, 0]
    np.testing.assert_array_equal(batched.state(), before)
    assert batched.env_at(1).data.time == 0.0


def test_flat_actions_take_a_trailing_axis_of_one():
    a = pz_faultyrobots.make_batched("soccer_twos-v0", num_envs=2, action_type="discrete_flat")
    b = pz_faultyrobots.make_batched("soccer_twos-v0", num_envs=2, action_type="discrete_flat")
    a.reset(seed=1)
    b.reset(seed=1)
    choices = np.random.default_rng(0).integers(0, 27, (2, 4))
    np.testing.assert_array_equal(a.step(choices)[0], b.step(choices[..., None])[0])


@pytest.mark.parametrize("call, error, match", [
    (lambda: pz_faultyrobots.make_batched("soccer_twos-v0", num_envs=0), ValueError, "num_envs"),
    (lambda: pz_faultyrobots.make_batched("soccer_twos-v0", threads=0), ValueError, "threads"),
    (lambda: pz_faultyrobots.make_batched("soccer_twos-v0", render_mode="rgb_array"), ValueError, "does not render"),
    (lambda: pz_faultyrobots.make_batched("soccer_twos-v0", obs_type="pixels"), ValueError, "obs_type"),
    (lambda: pz_faultyrobots.make_batched("soccer_twos-v0", faults=["dead(leg_1)"]), ValueError, "valid targets"),
    (lambda: pz_faultyrobots.make_batched("soccer_twos-v0", num_envs=2).reset(seed=-1), ValueError, "seed"),
    (lambda: pz_faultyrobots.make_batched("soccer_twos-v0", num_envs=2).reset(options={"ball": (1.0,)}), ValueError,
     "options"),
    (lambda: pz_faultyrobots.make_batched("soccer_twos-v0", num_envs=2).step(np.zeros((2, 4, 3), dtype=int)),
     RuntimeError, "before reset"),
])
def test_bad_arguments_name_the_valid_choices(call, error, match):
    with pytest.raises(error, match=match):
        call()


def test_spaces_and_sizes():
    batched = pz_faultyrobots.make_batched("soccer_twos-v0", num_envs=2, fault_observation=True)
    single = SoccerTwosEnv(fault_observation=True)
    assert batched.possible_agents == list(PLAYERS) and batched.agent_groups == single.agent_groups
    assert batched.obs_size == 339 and batched.obs_sizes == [339] * 4 and batched.act_size == 3
    assert batched.observation_space("blue_goalie") == single.observation_space("blue_goalie")
    assert batched.action_space("blue_goalie") == single.action_space("blue_goalie")
    assert batched.state_space == single.state_space and batched.max_cycles == 1000
    observations, infos = batched.reset(seed=0)
    assert observations.shape == (2, 4, 339) and infos["fault_mask"].shape == (2, 4, 3)
    assert batched.state().shape == (2, single.state_space.shape[0])
    flat = pz_faultyrobots.make_batched("soccer_twos-v0", num_envs=2, action_type="discrete_flat", obs_type="vector")
    assert flat.act_size == 1 and flat.obs_size == 81
    batched.close()
    batched.close()  # idempotent
    with pytest.raises(RuntimeError, match="closed"):
        batched.reset()


def test_vec_env_face_equals_the_slot_vec_env_of_single_copies():
    """SB3's face: the same slots, rewards, dones and infos as PettingZooVecEnv over single envs."""
    pytest.importorskip("stable_baselines3")  # not in the lowest-versions venv (make test-min)
    from pz_faultyrobots.wrappers.sb3 import BatchedVecEnv, PettingZooVecEnv

    n, kwargs = 2, dict(max_cycles=15, faults=["noisy(blue_striker, probability=0.5)"], fault_observation=True)
    batched = BatchedVecEnv(pz_faultyrobots.make_batched("soccer_twos-v0", num_envs=n, threads=2, **kwargs),
                            agent_indicator=True, state=True)
    reference = PettingZooVecEnv([lambda: pz_faultyrobots.make("soccer_twos-v0", **kwargs)] * n,
                                 agent_indicator=True, state=True)
    assert batched.observation_space == reference.observation_space
    assert batched.action_space == reference.action_space and batched.num_envs == reference.num_envs
    batched.seed(11)
    reference.seed(11)
    np.testing.assert_array_equal(batched.reset(), reference.reset())
    rng = np.random.default_rng(0)
    ends = 0
    for _ in range(35):
        actions = rng.integers(0, 3, (batched.num_envs, 3))
        batched.step_async(actions)
        reference.step_async(actions)
        got, want = batched.step_wait(), reference.step_wait()
        for a, b in zip(got[:3], want[:3]):
            assert a.dtype == b.dtype
            np.testing.assert_array_equal(a, b)
        for a, b in zip(got[3], want[3]):
            assert sorted(a) == sorted(b)
            for key in ("reward_existential", "fault_mask", "terminal_observation", "state"):
                if key in b:
                    np.testing.assert_array_equal(a[key], b[key], err_msg=key)
        ends += int(got[2].sum())
    assert ends > 0
    batched.close()
    reference.close()


def test_a_ball_past_the_goal_line_beside_the_mouth_is_no_goal():
    """Past the line but beside the posts (where the end wall stands) is no goal, as in one env."""
    def beside_the_posts(t, batched, singles):
        if t % 7 == 6:
            c = (t // 7) % len(singles)
            for env in (batched.env_at(c), singles[c]):
                put_ball(env, 16.6 if c % 2 else -16.6, 6.0 if t % 2 else -6.0, 0.0)

    counts = step_side_by_side(dict(obs_type="vector", max_cycles=60), n=3, steps=40, hook=beside_the_posts)
    assert counts["goals"] == 0
