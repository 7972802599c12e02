"""Tournament bookkeeping (against games tallied by hand and statsmodels' Wilson interval), the
schedule, ratings, and games between the built-in teams."""

import os

import numpy as np
import pytest

from baselines import tournament as T

pytest.importorskip("openskill", reason="openskill (the ratings) is not installed")


def test_wilson_interval_matches_statsmodels():
    proportion = pytest.importorskip("statsmodels.stats.proportion")
    for k, n in ((0, 10), (5, 10), (10, 10), (3, 7), (37, 40)):
        low, high = proportion.proportion_confint(k, n, alpha=0.05, method="wilson")
        assert T.wilson(k, n) == pytest.approx((low, high), abs=1e-9)
    assert T.wilson(0, 0) == (0.0, 1.0)
    with pytest.raises(ValueError):
        T.wilson(3, 2)


def test_a_pairings_record_counts_its_games_on_both_sides():
    games = [T.Game("a", "b", 0, 2, 1), T.Game("b", "a", 1, 0, 0), T.Game("b", "a", 2, 1, 0),
             T.Game("a", "c", 3, 0, 3)]
    records = T.tally(games)
    ab, ba = records[("a", "b")], records[("b", "a")]
    assert (ab.wins, ab.draws, ab.losses, ab.goals_for, ab.goals_against) == (1, 1, 1, 2, 2)
    assert (ba.wins, ba.draws, ba.losses) == (ab.losses, ab.draws, ab.wins)
    assert ab.games == 3 and ab.decided == 2 and ab.win_rate == 0.5
    assert records[("c", "a")].win_rate == 1.0 and records[("a", "c")].win_rate == 0.0
    table = {r["team"]: r for r in T.standings(games, ["a", "b", "c"])}
    assert (table["a"]["wins"], table["a"]["draws"], table["a"]["losses"]) == (1, 1, 2)
    assert T.standings(games, ["a", "b", "c"])[0]["team"] == "c"
    m = T.win_matrix(games, ["a", "b", "c"])
    assert m[0, 1] == 0.5 and m[2, 0] == 1.0 and m[1, 2] == -1 and m[0, 0] == -1


def test_schedule_plays_every_pair_on_both_sides_with_fixed_seeds():
    matches = T.schedule(["x", "y", "z"], games=2, seed=7)
    assert len(matches) == 3 * 2 * 2
    sides = [(b, p) for b, p, _ in matches]
    for a, b in (("x", "y"), ("x", "z"), ("y", "z")):
        assert sides.count((a, b)) == 2 and sides.count((b, a)) == 2
    assert len({s for _, _, s in matches}) == len(matches)
    assert matches == T.schedule(["x", "y", "z"], games=2, seed=7) != T.schedule(["x", "y", "z"], games=2, seed=8)
    with pytest.raises(ValueError, match="two distinct"):
        T.schedule(["x", "x"], 1)


def test_ratings_move_towards_the_winner():
    names = ["a", "b"]
    start = T.ratings([], names)
    assert start["a"]["mu"] == start["b"]["mu"]
    after = T.ratings([T.Game("a", "b", 0, 1, 0), T.Game("b", "a", 1, 0, 2)], names)
    assert after["a"]["mu"] > start["a"]["mu"] > after["b"]["mu"]
    drawn = T.ratings([T.Game("a", "b", 0, 0, 0)], names)
    assert drawn["a"]["mu"] == pytest.approx(drawn["b"]["mu"]) and drawn["a"]["sigma"] < start["a"]["sigma"]


def test_the_scripted_team_dominates_the_random_team_reproducibly():
    matches = T.schedule(["scripted", "random"], games=4, seed=0)
    games = T.play_games(matches, {"max_cycles": 400})
    record = T.tally(games)[("scripted", "random")]
    assert record.games == 8 and record.wins >= 5 and record.losses == 0
    assert games == T.play_games(matches, {"max_cycles": 400})  # seeded: the same games again


class _Fixed:
    """A policy stub that records what it was shown and answers fixed slot actions."""

    def __init__(self, actions):
        self.actions, self.seen = np.asarray(actions), []

    def predict(self, rows, deterministic=True):
        self.seen.append(np.asarray(rows))
        return self.actions, None


def test_a_policy_team_acts_for_its_side_in_one_call():
    import pz_faultyrobots

    env = pz_faultyrobots.make("soccer_twos-v0", max_cycles=5)
    obs, _ = env.reset(seed=0)
    stub = _Fixed([[1, 2, 0], [0, 1, 2]])
    team = T.PolicyTeam(stub, env, "purple")
    actions = team.act(obs)
    assert list(actions) == ["purple_striker", "purple_goalie"]
    np.testing.assert_array_equal(actions["purple_goalie"], [0, 1, 2])
    assert len(stub.seen) == 1 and stub.seen[0].shape[0] == 2
    np.testing.assert_allclose(stub.seen[0][0, :obs["purple_striker"].size], obs["purple_striker"].ravel())
    with pytest.raises(ValueError, match="unknown team"):
        T.resolve("no-such-team")


def test_the_tournament_command_writes_its_table_heatmap_ratings_and_videos(tmp_path):
    import json

    from baselines.__main__ import main

    out = tmp_path / "t"
    assert main(["tournament", "scripted", "random", "--games", "1", "--max-cycles", "60", "--jobs", "1",
                 "--out", str(out), "--faults", "dead(blue_goalie)"]) == 0
    summary = json.loads((out / "tournament.json").read_text())
    assert summary["faults"] == ["dead(blue_goalie)"] and summary["env"]["max_cycles"] == 60
    assert sum(r["games"] for r in summary["standings"]) == 2 * 2
    text = (out / "tournament.md").read_text()
    assert "| scripted | random |" in text and "OpenSkill" in text
    assert (out / "win_rates.png").stat().st_size > 5_000
    assert list((out / "videos").iterdir())[0].stat().st_size > 1_000
    assert len((out / "games.csv").read_text().splitlines()) == 1 + 2
    assert main(["tournament", "scripted", "--out", str(tmp_path / "u")]) == 2  # one team is no tournament
    assert main(["tournament", "scripted", "nowhere.zip", "--out", str(tmp_path / "v")]) == 2
    assert main(["tournament", "scripted", "random", "--out", str(out)]) == 2  # never overwritten


def test_teams_meet_only_on_the_observations_they_trained_on(monkeypatch):
    """``env_options`` takes the contestants' observation and action options; a team trained in
    pitch units (``vector_scale``) cannot meet one trained in metres, while an option spelled out
    at its default (``frame_stack=3``) is the same as left out."""
    import baselines.common.checkpoint as checkpoint
    from baselines import tournament

    kwargs = {"a": {"obs_type": "vector", "frame_stack": 3, "reward_mode": "team"},
              "b": {"obs_type": "vector"},
              "c": {"obs_type": "vector", "vector_scale": True}}
    monkeypatch.setattr(tournament, "resolve", lambda spec: spec)
    monkeypatch.setattr(checkpoint, "read_checkpoint",
                        lambda path: {"configs": {"EnvConfig": {"env_id": "soccer_twos-v0", "env_kwargs": kwargs[path]}}})
    assert tournament.env_options(["a", "b", "scripted"], 400) == {"obs_type": "vector", "max_cycles": 400}
    assert tournament.env_options(["c", "random"], 300) == {"obs_type": "vector", "vector_scale": True,
                                                           "max_cycles": 300}
    with pytest.raises(ValueError, match="different soccer observations"):
        tournament.env_options(["a", "c"], 400)


def test_videos_only_of_the_pairings_among_video_teams(tmp_path):
    summary = T.run_tournament(["scripted", "random", "random"], 1, str(tmp_path), max_cycles=20,
                               video_teams=["scripted", "random (2)"])
    assert list(summary["videos"]) == ["scripted vs random (2)"]
    assert [p.name for p in (tmp_path / "videos").iterdir()] == [os.path.basename(summary["videos"]["scripted vs random (2)"])]
    assert sum(r["games"] for r in summary["standings"]) == 3 * 2 * 2  # every pairing still plays
    with pytest.raises(ValueError, match="not among the teams"):
        T.run_tournament(["scripted", "random"], 1, str(tmp_path / "x"), video_teams=["ppo"])
