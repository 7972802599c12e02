"""Soccer twos in constructed scenes: ray perception, goals and rewards, kicks, faults, scripts.

Scenes are placed with ``reset(options=...)``; expected values come from the geometry of the
arena (documented sizes), not from the env's own tables.
"""

import math

import numpy as np
import pytest

from pz_faultyrobots import soccer_twos_v0
from pz_faultyrobots.soccer.scripted import GoalkeeperHeuristic, RandomPlayer, StrikerHeuristic, play_game

TAGS = ["ball", "own_goal", "opponent_goal", "wall", "teammate", "opponent"]
CENTRE = 5
PITCH_HALF_LENGTH, PITCH_HALF_WIDTH, BALL_RADIUS, PLAYER_RADIUS = 16.0, 8.0, 0.25, 0.4
# Bodies parked far from the action, in the corners: they see and are seen, but off the rays below.
PARKED = {
    "blue_striker": (-14.0, 6.5, 0.0),
    "blue_goalie": (-14.0, -6.5, 0.0),
    "purple_striker": (14.0, 6.5, math.pi),
    "purple_goalie": (14.0, -6.5, math.pi),
}


def scene(env, ball=(0.0, 7.0), **players):
    poses = {**PARKED, **players}
    obs, _ = env.reset(seed=0, options={"ball": ball, "players": poses})
    return obs


def last_frame(obs, agent):
    return obs[agent][-112:].reshape(14, 8)


def centre_ray(obs, agent):
    ray = last_frame(obs, agent)[CENTRE]
    hit = [TAGS[i] for i in np.flatnonzero(ray[:6])]
    return (hit[0] if hit else None), ray[6], ray[7] * 20.0


@pytest.fixture
def env():
    return soccer_twos_v0.parallel_env(kickoff_jitter=0.0)


def test_ball_straight_ahead_at_known_distance(env):
    obs = scene(env, ball=(5.0, 0.0), blue_striker=(0.0, 0.0, 0.0))
    tag, no_hit, distance = centre_ray(obs, "blue_striker")
    assert tag == "ball" and no_hit == 0.0
    assert abs(distance - 5.0) <= BALL_RADIUS + 1e-6
    # The neighbouring rays (12 degrees off) miss a ball 5 m away.
    frame = last_frame(obs, "blue_striker")
    assert frame[CENTRE - 1, 0] == 0.0 and frame[CENTRE + 1, 0] == 0.0


@pytest.mark.parametrize(
    "observer, pose, players, expected, distance",
    [
        # facing a teammate 3 m ahead
        ("blue_striker", (0.0, 0.0, 0.0), {"blue_goalie": (3.0, 0.0, 0.0)}, "teammate", 3.0 - PLAYER_RADIUS),
        # facing an opponent 4 m ahead
        ("blue_striker", (0.0, 0.0, 0.0), {"purple_goalie": (4.0, 0.0, 0.0)}, "opponent", 4.0 - PLAYER_RADIUS),
        # the same opponent seen from purple's side is a teammate
        ("purple_striker", (0.0, 0.0, 0.0), {"purple_goalie": (4.0, 0.0, 0.0)}, "teammate", 4.0 - PLAYER_RADIUS),
        # blue facing -x through its own goal mouth sees its own goal's back net
        ("blue_striker", (-5.0, 0.0, math.pi), {}, "own_goal", 13.0),
        # blue facing +x sees the opponent goal
        ("blue_striker", (5.0, 0.0, 0.0), {}, "opponent_goal", 13.0),
        # purple facing +x sees its own goal, facing -x the opponent's
        ("purple_striker", (5.0, 0.0, 0.0), {}, "own_goal", 13.0),
        ("purple_striker", (-5.0, 0.0, math.pi), {}, "opponent_goal", 13.0),
        # facing the side wall (+y) from the middle
        ("blue_goalie", (0.0, 0.0, math.pi / 2), {}, "wall", PITCH_HALF_WIDTH),
        # the end wall just beside the goal post (the mouth ends at |y| = 4): a wall, never a net
        ("blue_striker", (5.0, 4.2, 0.0), {}, "wall", 11.0),
        ("blue_striker", (5.0, -4.4, 0.0), {}, "wall", 11.0),
        # inside the opponent goal, facing a side net (goal mouth half width 4 m)
        ("blue_striker", (17.0, 0.0, math.pi / 2), {}, "opponent_goal", 4.0),
    ],
)
def test_ray_tags_are_team_relative(env, observer, pose, players, expected, distance):
    obs = scene(env, ball=(0.0, -7.0), **{observer: pose, **players})
    tag, no_hit, measured = centre_ray(obs, observer)
    assert tag == expected and no_hit == 0.0
    # goal back nets sit goal_depth = 2 m behind the line: 16 + 2 - 5 = 13 m away
    assert measured == pytest.approx(distance, abs=1e-4)


def test_nothing_within_range_reads_no_hit(env):
    env = soccer_twos_v0.parallel_env(kickoff_jitter=0.0, ray_length=3.0)
    obs = scene(env, ball=(0.0, -7.0), blue_striker=(0.0, 0.0, 0.0))
    tag, no_hit, _ = centre_ray(obs, "blue_striker")
    frame = last_frame(obs, "blue_striker")
    assert tag is None and no_hit == 1.0 and frame[CENTRE, 7] == 1.0


def rotated(pose):
    x, y, yaw = pose[:3]
    return (-x, -y, yaw + math.pi)


MIRROR = {"blue_striker": "purple_striker", "blue_goalie": "purple_goalie",
          "purple_striker": "blue_striker", "purple_goalie": "blue_goalie"}


@pytest.mark.parametrize("obs_type", ["rays", "vector"])
def test_mirrored_scene_gives_the_same_observation_to_the_mirrored_player(obs_type):
    """Half a turn of the pitch with the teams swapped: each player sees what its mirror saw."""
    env = soccer_twos_v0.parallel_env(kickoff_jitter=0.0, obs_type=obs_type, frame_stack=1)
    rng = np.random.default_rng(3)
    for _ in range(5):
        poses = {p: (rng.uniform(-12, 12), rng.uniform(-6, 6), rng.uniform(-math.pi, math.pi)) for p in MIRROR}
        ball = (rng.uniform(-10, 10), rng.uniform(-6, 6))
        first, _ = env.reset(seed=0, options={"ball": ball, "players": poses})
        mirrored = {MIRROR[p]: rotated(pose) for p, pose in poses.items()}
        second, _ = env.reset(seed=0, options={"ball": (-ball[0], -ball[1]), "players": mirrored})
        for player in MIRROR:
            np.testing.assert_allclose(first[player], second[MIRROR[player]], atol=1e-4)


def goal_scene(env, scorer="blue"):
    """The ball rolling into the goal ``scorer`` attacks; players far from it."""
    sign = 1.0 if scorer == "blue" else -1.0
    return env.reset(seed=0, options={"ball": (sign * 15.8, 0.5, sign * 8.0, 0.0), "players": PARKED})


EXPECTED_ROLES = {  # blue scores: goal term + existential term
    "blue_striker": 1.0 - 0.001,
    "blue_goalie": 0.1 + 0.001,
    "purple_striker": -0.1 - 0.001,
    "purple_goalie": -1.0 + 0.001,
}


@pytest.mark.parametrize("scorer", ["blue", "purple"])
def test_goal_rewards_roles(scorer):
    env = soccer_twos_v0.parallel_env(kickoff_jitter=0.0)
    goal_scene(env, scorer)
    _, rewards, terms, truncs, infos = env.step({a: np.zeros(3, dtype=int) for a in env.agents})
    for player, value in EXPECTED_ROLES.items():
        viewed = player if scorer == "blue" else MIRROR[player]
        assert rewards[viewed] == pytest.approx(value, abs=1e-12)
        assert infos[viewed]["goal"] == (1.0 if viewed.startswith(scorer) else -1.0)
        assert infos[viewed]["winner"] == (1.0 if viewed.startswith(scorer) else -1.0)
    assert all(terms.values()) and not any(truncs.values())
    assert env.score == {"blue": int(scorer == "blue"), "purple": int(scorer == "purple")}
    assert env.end_reason == "goal" and env.agents == []


def test_goal_rewards_team_mode():
    env = soccer_twos_v0.parallel_env(kickoff_jitter=0.0, reward_mode="team", max_cycles=50)
    goal_scene(env, "purple")
    _, rewards, _, _, infos = env.step({a: np.zeros(3, dtype=int) for a in env.agents})
    assert rewards["purple_striker"] == rewards["purple_goalie"] == pytest.approx(1.0 - 1 / 50)
    assert rewards["blue_striker"] == rewards["blue_goalie"] == -1.0
    assert infos["blue_goalie"]["reward_existential"] == 0.0


def test_goal_without_termination_kicks_off_again():
    env = soccer_twos_v0.parallel_env(kickoff_jitter=0.0, terminate_on_goal=False, max_cycles=5)
    goal_scene(env, "blue")
    _, _, terms, truncs, infos = env.step({a: np.zeros(3, dtype=int) for a in env.agents})
    assert not any(terms.values()) and env.score == {"blue": 1, "purple": 0}
    np.testing.assert_allclose(env.physics.ball()[:2], [0.0, 0.0], atol=1e-6)  # back at the centre
    assert infos["blue_striker"]["score_own"] == 1.0 and infos["purple_goalie"]["score_opponent"] == 1.0
    assert infos["blue_striker"]["winner"] == 0.0  # the game is not over yet
    while env.agents:
        _, rewards, terms, truncs, infos = env.step({a: np.zeros(3, dtype=int) for a in env.agents})
    assert all(truncs.values()) and env.end_reason == "max_cycles"
    assert infos["blue_striker"]["winner"] == 1.0 and infos["purple_striker"]["winner"] == -1.0
    assert rewards["blue_striker"] == pytest.approx(-0.001)


def test_no_goal_when_the_ball_hits_the_wall_beside_the_goal():
    env = soccer_twos_v0.parallel_env(kickoff_jitter=0.0)
    env.reset(seed=0, options={"ball": (15.0, 5.5, 8.0, 0.0), "players": PARKED})
    for _ in range(10):
        _, _, terms, _, _ = env.step({a: np.zeros(3, dtype=int) for a in env.agents})
        assert not any(terms.values())
    assert env.physics.ball()[0] < PITCH_HALF_LENGTH


def test_existential_and_shaping_terms():
    env = soccer_twos_v0.parallel_env(kickoff_jitter=0.0, shaping=("ball_seen", "face_ball"))
    still = {a: np.zeros(3, dtype=int) for a in env.possible_agents}
    # blue striker faces the ball; purple striker has it at 90 degrees to its left (no ray there)
    scene(env, ball=(0.0, 0.0), blue_striker=(-3.0, 0.0, 0.0), purple_striker=(0.0, -3.0, math.pi))
    _, rewards, _, _, infos = env.step(still)
    assert infos["blue_striker"]["reward_ball_seen"] == pytest.approx(0.0002)
    assert infos["blue_striker"]["reward_face_ball"] == pytest.approx(0.0002)
    assert infos["purple_striker"]["reward_ball_seen"] == pytest.approx(-0.0002)
    assert infos["purple_striker"]["reward_face_ball"] == pytest.approx(-0.0002)
    assert rewards["blue_striker"] == pytest.approx(-0.001 + 0.0004)
    assert rewards["purple_striker"] == pytest.approx(-0.001 - 0.0004)
    # goalies are not shaped by default
    assert infos["blue_goalie"]["reward_ball_seen"] == 0.0 and rewards["blue_goalie"] == pytest.approx(0.001)


def test_forward_contact_kicks_the_ball():
    speeds = {}
    for kick in (6.0, 0.0):
        env = soccer_twos_v0.parallel_env(kickoff_jitter=0.0, kick_speed=kick)
        env.reset(seed=0, options={"ball": (0.7, 0.0), "players": {**PARKED, "blue_striker": (0.0, 0.0, 0.0)}})
        actions = {a: np.zeros(3, dtype=int) for a in env.possible_agents}
        actions["blue_striker"] = np.array([1, 0, 0])
        env.step(actions)
        speeds[kick] = np.hypot(*env.physics.ball()[2:])
    assert 5.5 < speeds[6.0] <= 6.0 and speeds[6.0] > 2 * speeds[0.0]


def test_dead_drive_applies_no_force():
    env = soccer_twos_v0.parallel_env(kickoff_jitter=0.0, action_type="continuous",
                                      faults=["dead(blue_striker)", "weak(purple_striker.forward, magnitude=0.5)"])
    env.reset(seed=0, options={"players": {**PARKED, "blue_striker": (0.0, 3.0, 0.0), "purple_striker": (0.0, -3.0, 0.0)}})
    full = {a: np.ones(3, dtype=np.float32) for a in env.possible_agents}
    for _ in range(5):
        _, _, _, _, infos = env.step(full)
    np.testing.assert_array_equal(env.data.ctrl[0:3], 0.0)
    np.testing.assert_array_equal(env.data.ctrl[6:9], [0.5, 1.0, 1.0])
    np.testing.assert_array_equal(env.data.actuator_force[0:3], 0.0)
    pose = env.physics.players()
    np.testing.assert_allclose(pose[0], [0.0, 3.0, 0.0], atol=1e-9)  # never moved
    assert np.hypot(*(pose[2, :2] - [0.0, -3.0])) > 0.5  # the weakened striker did
    np.testing.assert_array_equal(infos["blue_striker"]["fault_mask"], [1.0, 1.0, 1.0])
    np.testing.assert_array_equal(infos["purple_striker"]["fault_mask"], [1.0, 0.0, 0.0])


def test_sensor_fault_blinds_the_player_but_not_state():
    clean = soccer_twos_v0.parallel_env(kickoff_jitter=0.0)
    blind = soccer_twos_v0.parallel_env(kickoff_jitter=0.0, faults=["sensor_dropout(blue_goalie)"])
    a = scene(clean, ball=(5.0, 0.0), blue_goalie=(0.0, 0.0, 0.0))
    b = scene(blind, ball=(5.0, 0.0), blue_goalie=(0.0, 0.0, 0.0))
    assert (b["blue_goalie"] == 0).all() and (a["blue_goalie"] != 0).any()
    for player in ("blue_striker", "purple_striker", "purple_goalie"):
        np.testing.assert_array_equal(a[player], b[player])
    np.testing.assert_array_equal(clean.state(), blind.state())


def test_seeded_games_reproduce():
    def run(seed):
        env = soccer_twos_v0.parallel_env(faults=["noisy(blue, magnitude=0.5)"], max_cycles=60)
        players = {a: RandomPlayer(env, a, seed=i) for i, a in enumerate(env.possible_agents)}
        play_game(env, players, seed=seed)
        return env.state()

    np.testing.assert_array_equal(run(5), run(5))
    assert not np.array_equal(run(5), run(6))


@pytest.mark.parametrize("action_type", ["discrete", "continuous"])
def test_scripted_team_beats_random_team(action_type):
    env = soccer_twos_v0.parallel_env(action_type=action_type, max_cycles=400)
    decided, won = 0, 0
    for game in range(50):
        scripted = "blue" if game % 2 == 0 else "purple"
        players = {}
        for agent in env.possible_agents:
            if agent.startswith(scripted):
                players[agent] = (StrikerHeuristic if "striker" in agent else GoalkeeperHeuristic)(env, agent)
            else:
                players[agent] = RandomPlayer(env, agent, seed=game)
        result = play_game(env, players, seed=game)
        if result["winner"] is not None:
            decided += 1
            won += result["winner"] == scripted
    assert decided >= 25
    assert won >= 0.8 * decided


def test_vector_observation_by_hand():
    env = soccer_twos_v0.parallel_env(kickoff_jitter=0.0, obs_type="vector", frame_stack=1)
    obs, _ = env.reset(seed=0, options={
        "ball": (0.0, 5.0, 1.0, 0.0),
        "players": {**PARKED, "blue_striker": (0.0, 0.0, math.pi / 2), "purple_striker": (2.0, -3.0, math.pi)},
    })
    me = obs["blue_striker"]
    np.testing.assert_allclose(me[0:2], [5.0, 0.0], atol=1e-5)  # ball 5 m straight ahead
    np.testing.assert_allclose(me[2:4], [0.0, -1.0], atol=1e-5)  # rolling +x = to my right
    np.testing.assert_allclose(me[4:6], [-6.5, 14.0], atol=1e-5)  # teammate (goalie) at (-14, -6.5): behind, left
    np.testing.assert_allclose(me[8:10], [-3.0, -2.0], atol=1e-5)  # purple striker at (2, -3)
    np.testing.assert_allclose(me[16:18], [0.0, 16.0], atol=1e-5)  # own goal (-16, 0): to my left
    np.testing.assert_allclose(me[18:20], [0.0, -16.0], atol=1e-5)  # opponent goal: to my right
    np.testing.assert_allclose(me[23:27], [0.0, 0.0, 0.0, 1.0], atol=1e-5)
    theirs = obs["purple_striker"]  # at (2, -3) facing -x, i.e. facing its attack direction
    np.testing.assert_allclose(theirs[0:2], [2.0, -8.0], atol=1e-5)  # ball: 2 m ahead, 8 m to the right
    np.testing.assert_allclose(theirs[23:27], [-2.0, 3.0, 1.0, 0.0], atol=1e-5)


def test_no_ray_sees_a_wall_and_a_goal_at_the_same_distance():
    """Ray tags must not depend on tie-breaking: no goal face lies in a wall face (or vice versa).

    Rays from across the pitch are aimed at the end walls near the goal posts; each ray's distance
    to every ray-visible static geom is computed on its own (``mju_rayGeom``), and the nearest
    must be unique.
    """
    import mujoco

    env = soccer_twos_v0.parallel_env()
    model, data = env.unwrapped.model, env.unwrapped.data
    env.reset(seed=0)
    static = [g for g in range(model.ngeom) if model.geom_group[g] == 0 and model.geom_bodyid[g] == 0]
    ties = 0
    for end in (-1.0, 1.0):
        for oy in np.linspace(-7.0, 7.0, 8):
            origin = np.array([-end * 5.0, oy, BALL_RADIUS])
            for ty in np.linspace(-6.0, 6.0, 121):  # targets along the end line, posts at |y| = 4
                direction = np.array([end * PITCH_HALF_LENGTH, ty, BALL_RADIUS]) - origin
                direction[2] = 0.0
                hits = [
                    mujoco.mju_rayGeom(data.geom_xpos[g], data.geom_xmat[g], model.geom_size[g], origin, direction,
                                       model.geom_type[g])
                    for g in static
                ]
                hits = np.array([h for h in hits if h >= 0])
                nearest = hits.min()
                ties += int((np.abs(hits - nearest) < 1e-9).sum() > 1)
    assert ties == 0


def _distances(env):
    """Each player's distance to the ball, and the ball's to blue's and purple's opponent goals,
    from the simulator's qpos in float64 (ball free joint first, then x, y, yaw per player)."""
    q = env.physics.data.qpos
    ball = q[:2]
    players = q[7:19].reshape(4, 3)[:, :2]
    to_ball = np.linalg.norm(players - ball, axis=1)
    to_goal = {"blue": np.hypot(PITCH_HALF_LENGTH - ball[0], ball[1]),
               "purple": np.hypot(-PITCH_HALF_LENGTH - ball[0], ball[1])}
    return to_ball, to_goal


def test_dense_shaping_pays_the_change_of_distance():
    weights = {"ball_to_goal": 0.05, "approach_ball": 0.02}
    env = soccer_twos_v0.parallel_env(kickoff_jitter=0.0, shaping=("ball_to_goal", "approach_ball"),
                                      shaping_roles=("striker", "goalie"), shaping_weights=weights)
    # the ball rolls towards purple's goal; the blue striker drives at it, the others stand still
    scene(env, ball=(2.0, 1.0, 1.5, 0.0), blue_striker=(-3.0, 1.0, 0.0))
    players = env.possible_agents
    before_ball, before_goal = _distances(env)
    forward = {a: np.array([1 if a == "blue_striker" else 0, 0, 0]) for a in players}
    for _ in range(8):
        _, rewards, _, _, infos = env.step(forward)
        after_ball, after_goal = _distances(env)
        for i, agent in enumerate(players):
            team = agent.split("_")[0]
            assert infos[agent]["reward_ball_to_goal"] == pytest.approx(
                0.05 * (before_goal[team] - after_goal[team]), abs=1e-12)
            assert infos[agent]["reward_approach_ball"] == pytest.approx(
                0.02 * (before_ball[i] - after_ball[i]), abs=1e-12)
        before_ball, before_goal = after_ball, after_goal
    info = infos["blue_striker"]
    assert info["reward_ball_to_goal"] > 0 > infos["purple_goalie"]["reward_ball_to_goal"]
    assert info["reward_approach_ball"] > 0  # it gains on the ball


def test_behind_ball_pays_the_approach_to_the_point_behind_the_ball():
    """The point lies on the ball's line to the player's opponent goal, player and ball radii
    plus 0.3 m behind the ball's centre (computed here from qpos and the arena's sizes)."""
    env = soccer_twos_v0.parallel_env(kickoff_jitter=0.0, shaping=("behind_ball",), shaping_roles=("striker", "goalie"),
                                      shaping_weights={"behind_ball": 0.1})
    scene(env, ball=(2.0, 1.5, 0.0, 0.0), blue_striker=(-3.0, 1.0, 0.0))
    spec = env.physics.spec
    back = spec.player_radius + spec.ball_radius + 0.3

    def behind_distances():
        q = env.physics.data.qpos
        ball = q[:2]
        players = q[7:19].reshape(4, 3)[:, :2]
        out = []
        for i, player in enumerate(players):
            goal = np.array([PITCH_HALF_LENGTH if i < 2 else -PITCH_HALF_LENGTH, 0.0])
            aim = (goal - ball) / np.linalg.norm(goal - ball)
            out.append(np.linalg.norm(player - (ball - back * aim)))
        return np.array(out)

    before = behind_distances()
    forward = {a: np.array([1 if a == "blue_striker" else 0, 0, 0]) for a in env.possible_agents}
    for _ in range(6):
        _, rewards, _, _, infos = env.step(forward)
        after = behind_distances()
        for i, agent in enumerate(env.possible_agents):
            assert infos[agent]["reward_behind_ball"] == pytest.approx(0.1 * (before[i] - after[i]), abs=1e-12)
            assert rewards[agent] == pytest.approx(sum(v for k, v in infos[agent].items() if k.startswith("reward_")))
        before = after
    assert infos["blue_striker"]["reward_behind_ball"] > 0  # it drives towards the point behind the ball


def test_guard_goal_pays_the_goalies_approach_to_the_guard_point_and_roles_get_their_own_weights():
    """``guard_goal`` pays ``w`` times the decrease of the player's distance to its own goal's guard
    point: 1.2 m in front of the goal line, across at 0.8 of the ball's y, kept 4 m − 0.4 m inside
    the mouth (computed here from qpos and the arena's sizes). Per-role weights: the goalies get 0.1
    per metre, the strikers (left out of the dict) nothing, though both roles are shaped."""
    env = soccer_twos_v0.parallel_env(kickoff_jitter=0.0, shaping=("guard_goal",), shaping_roles=("striker", "goalie"),
                                      shaping_weights={"guard_goal": {"goalie": 0.1}})
    scene(env, ball=(-5.0, 6.0, 1.0, -3.0), blue_goalie=(-10.0, 4.0, 0.0), purple_goalie=(12.0, -2.0, 0.0),
          blue_striker=(-3.0, 1.0, 0.0))

    def guard_distances():
        q = env.physics.data.qpos
        ball_y = q[1]
        players = q[7:19].reshape(4, 3)[:, :2]
        across = np.clip(0.8 * ball_y, -(4.0 - PLAYER_RADIUS), 4.0 - PLAYER_RADIUS)
        out = []
        for i, player in enumerate(players):
            own_line = -PITCH_HALF_LENGTH if i < 2 else PITCH_HALF_LENGTH
            out.append(np.hypot(*(player - [own_line + np.sign(-own_line) * 1.2, across])))
        return np.array(out)

    before = guard_distances()
    # both goalies face +x and back up: blue's towards its goal, purple's away from its own
    back = {a: np.array([2 if a.endswith("goalie") else 0, 0, 0]) for a in env.possible_agents}
    for _ in range(6):
        _, rewards, _, _, infos = env.step(back)
        after = guard_distances()
        for i, agent in enumerate(env.possible_agents):
            weight = 0.1 if agent.endswith("goalie") else 0.0
            assert infos[agent]["reward_guard_goal"] == pytest.approx(weight * (before[i] - after[i]), abs=1e-12)
            assert rewards[agent] == pytest.approx(sum(v for k, v in infos[agent].items() if k.startswith("reward_")))
        before = after
    assert infos["blue_goalie"]["reward_guard_goal"] > 0 > infos["purple_goalie"]["reward_guard_goal"]
    assert infos["blue_striker"]["reward_guard_goal"] == 0.0
    with pytest.raises(ValueError, match="Unknown role 'keeper'"):
        soccer_twos_v0.parallel_env(shaping_weights={"guard_goal": {"keeper": 0.1}})
    with pytest.raises(TypeError, match="dict of role"):  # a wrong type: TypeError naming the forms
        soccer_twos_v0.parallel_env(shaping_weights={"guard_goal": {"goalie": "high"}})


def test_dense_shaping_sums_to_the_change_of_potential():
    """Potential-based: over an episode, the terms add up to w * (first distance - last)."""
    env = soccer_twos_v0.parallel_env(shaping=("ball_to_goal", "approach_ball"), max_cycles=150)
    env.reset(seed=3)
    first_ball, first_goal = _distances(env)
    rng = np.random.default_rng(0)
    total = {a: np.zeros(2) for a in env.possible_agents}
    while env.agents:
        _, _, _, _, infos = env.step({a: rng.integers(0, 3, 3) for a in env.agents})
        for a in infos:
            total[a] += (infos[a]["reward_ball_to_goal"], infos[a]["reward_approach_ball"])
    last_ball, last_goal = _distances(env)
    striker = total["blue_striker"]
    assert striker[0] == pytest.approx(0.01 * (first_goal["blue"] - last_goal["blue"]), abs=1e-9)
    assert striker[1] == pytest.approx(0.01 * (first_ball[0] - last_ball[0]), abs=1e-9)
    assert total["purple_striker"][0] == pytest.approx(0.01 * (first_goal["purple"] - last_goal["purple"]), abs=1e-9)
    assert not total["blue_goalie"].any()  # strikers only, by default


def test_ball_advance_moves_the_kickoff_ball():
    env = soccer_twos_v0.parallel_env()
    xs = []
    for seed in range(20):
        env.reset(seed=seed, options={"ball_advance": 8.0})
        xs.append(env.physics.ball()[0])
    assert 8.0 - 2.5 <= min(xs) and max(xs) <= 8.0 + 2.5 and np.std(xs) > 0.3  # the jitter stays
    env.reset(seed=0, options={"ball_advance": -13.0})
    assert env.physics.ball()[0] >= -(PITCH_HALF_LENGTH - 1.0) - 1e-9  # kept inside the goal line
    env.default_reset_options = {"ball_advance": 6.0}
    env.reset(seed=1)
    assert env.physics.ball()[0] >= 3.5
    for bad in (14.0, float("nan"), "far", True):
        with pytest.raises(ValueError, match="ball_advance"):
            env.reset(seed=0, options={"ball_advance": bad})


def test_striker_advance_moves_blues_striker_only():
    """``striker_advance`` moves blue's jittered striker along +x by exactly that much (the same
    seed's kickoff otherwise), kept 1 m inside the goal line; nothing else moves."""
    env = soccer_twos_v0.parallel_env()
    compared = 0
    for seed in range(5):
        env.reset(seed=seed, options={"ball_advance": 9.0})
        base_players, base_ball = env.physics.players().copy(), env.physics.ball().copy()
        env.reset(seed=seed, options={"ball_advance": 9.0, "striker_advance": 9.0})
        moved = env.physics.players()
        if np.allclose(moved[1:], base_players[1:]):  # not redrawn for an overlap
            np.testing.assert_allclose(moved[0], base_players[0] + [9.0, 0.0, 0.0], atol=1e-9)
            np.testing.assert_allclose(env.physics.ball(), base_ball, atol=1e-9)
            compared += 1
    assert compared >= 3
    env.reset(seed=0, options={"striker_advance": 13.0})
    assert env.physics.players()[0, 0] <= PITCH_HALF_LENGTH - 1.0 + 1e-9
    env.default_reset_options = {"striker_advance": -5.0}
    env.reset(seed=2)
    assert env.physics.players()[0, 0] < -8.0  # the kickoff's -4 m, moved back towards blue's goal
    for bad in (14.0, float("nan"), "far", True):
        with pytest.raises(ValueError, match="striker_advance"):
            env.reset(seed=0, options={"striker_advance": bad})


def test_shaping_weights_are_checked():
    with pytest.raises(ValueError, match="valid: ball_to_goal, approach_ball, behind_ball, guard_goal"):
        soccer_twos_v0.parallel_env(shaping_weights={"ball_seen": 1.0})  # valid: ..., behind_ball
    with pytest.raises(ValueError, match="finite"):
        soccer_twos_v0.parallel_env(shaping_weights={"ball_to_goal": float("inf")})
    with pytest.raises(ValueError, match="valid: ball_seen, face_ball, ball_to_goal, approach_ball, behind_ball"):
        soccer_twos_v0.parallel_env(shaping=("goals",))


def test_vector_scale_gives_the_vector_observation_in_pitch_units():
    """``vector_scale=True``: the same state's vector frame with positions / 16 m, velocities /
    3 m/s, the yaw rate / 3 rad/s (columns as the env docs list them), cos/sin unchanged."""
    placement = {"ball": (8.0, 2.0, 3.0, -1.0), "players": {"blue_striker": (5.0, -1.0, 0.3, 1.0, 0.5, 0.8)}}
    raw_env = soccer_twos_v0.parallel_env(obs_type="vector", kickoff_jitter=0.0)
    scaled_env = soccer_twos_v0.parallel_env(obs_type="vector", kickoff_jitter=0.0, vector_scale=True)
    raw, _ = raw_env.reset(seed=0, options=placement)
    scaled, _ = scaled_env.reset(seed=0, options=placement)
    scale = np.ones(27)
    scale[[0, 1, 4, 5, 8, 9, 12, 13, 16, 17, 18, 19, 23, 24]] = 1 / 16
    scale[[2, 3, 6, 7, 10, 11, 14, 15, 20, 21]] = 1 / 3
    scale[22] = 1 / 3
    for agent in raw_env.possible_agents:
        np.testing.assert_allclose(scaled[agent], raw[agent] * np.tile(scale, 3), rtol=1e-6)
    assert np.abs(scaled["blue_striker"]).max() < 2.1 < np.abs(raw["blue_striker"]).max()
    with pytest.raises(ValueError, match="obs_type='vector'"):
        soccer_twos_v0.parallel_env(vector_scale=True)
    with pytest.raises(TypeError, match="vector_scale"):
        soccer_twos_v0.parallel_env(obs_type="vector", vector_scale="yes")
