"""The soccer study's bookkeeping and verdicts against hand-made games, and a tiny run end to end."""

import json
import os
import sys

sys.path.insert(0, os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "benchmarks"))

import soccer_study  # noqa: E402
from baselines.tournament import Game, wilson  # noqa: E402


def test_records_count_both_sides_and_only_the_chosen_opponents():
    games = [Game("a", "random", 0, 2, 0, 10), Game("random", "a", 0, 0, 1, 10),  # two wins
             Game("a", "random", 1, 0, 0, 400), Game("scripted", "a", 1, 1, 0, 30),  # a draw; a loss elsewhere
             Game("random", "a", 2, 1, 0, 20)]  # a loss
    record = soccer_study.record(games, "a", lambda o: o == "random")
    assert (record["won"], record["drawn"], record["lost"]) == (2, 1, 1)
    assert record["win_rate"] == 2 / 3 and record["win_rate_ci"] == list(wilson(2, 3))
    assert soccer_study.record(games, "a", lambda o: o == "scripted")["lost"] == 1
    pooled = soccer_study.pooled([record, {"won": 1, "drawn": 0, "lost": 0}])
    assert (pooled["won"], pooled["lost"], pooled["win_rate"]) == (3, 1, 0.75)


def _learner(name, vs_learners, vs_random=(9, 1), vs_scripted=(0, 5)):
    def rec(won, lost):
        return {"won": won, "drawn": 0, "lost": lost, "win_rate": won / (won + lost),
                "win_rate_ci": list(wilson(won, won + lost))}
    return {"learner": name, "variant": "main", "vs_learners": rec(*vs_learners), "vs_random": rec(*vs_random),
            "vs_scripted": rec(*vs_scripted)}


def test_verdicts_follow_the_intervals():
    learners = {"a2c__main": _learner("a2c", (90, 10)), "maac__main": _learner("maac", (10, 90)),
                "ppo__main": _learner("ppo", (52, 48), vs_random=(95, 5), vs_scripted=(6, 4)),
                "maddpg__main": _learner("maddpg", (48, 52))}
    text = "\n".join(soccer_study.verdict(learners))
    assert "A2C > PPO > MADDPG > MAAC" in text
    assert "A2C > MAAC: supported" in text and "MAAC > PPO: contradicted" in text
    assert "PPO > MADDPG: not decided" in text
    assert "random team, PPO: 0.95" in text and "— met" in text  # 95 of 100 decided
    assert "random team, A2C: 0.90" in text  # 9 of 10: the target is met at 0.90
    assert "scripted team for the best learner (PPO, 0.60): met" in text
    learners["ppo__sparse"] = {**_learner("ppo", (50, 50), vs_random=(5, 5), vs_scripted=(5, 5)), "variant": "sparse"}
    text = "\n".join(soccer_study.verdict(learners))
    assert "PPO with no dense shaping and no curriculum: against random 0.50" in text
    assert "against random 0.50 [0.24, 0.76] vs `main`'s 0.95 [0.89, 0.98]: worse (intervals apart)" in text
    assert "against scripted 0.50 [0.24, 0.76] vs `main`'s 0.60 [0.31, 0.83]: no difference" in text
    lines = soccer_study.verdict(learners)  # the ablations come under a heading of their own, after the targets
    heading = lines.index("### What each variant changes from `main`: per-role policies, shaping, the warm start")
    assert lines[heading + 1].startswith("PPO with no dense shaping") and "Target" not in "".join(lines[heading:])
    assert "### What each variant" not in "\n".join(soccer_study.verdict({"ppo__main": learners["ppo__main"]}))
    assert "With a warm start" not in text  # no variant beats the recipe's best against the scripted team
    learners["ppo__demos"] = {**_learner("ppo", (50, 50), vs_random=(9, 0), vs_scripted=(14, 6)), "variant": "demos"}
    text = "\n".join(soccer_study.verdict(learners))
    assert ("With a warm start from a behaviour clone of the scripted team, PPO wins 0.70 of its decided games "
            "against the scripted team (0.70 [0.48, 0.85]): the 0.50 target is met in that variant.") in text


def test_all_draws_are_compared_by_the_share_of_games_won():
    """A variant that never scores has no decided game, so its win rate over decided games cannot be
    compared; the share of all games won (Wilson: 0 of 20 reaches 3.84 / 23.84 = 0.16; 14 of 20 is
    [0.48, 0.85]) still shows it is behind."""
    main = {"won": 14, "drawn": 6, "lost": 0, "win_rate": 1.0, "win_rate_ci": list(wilson(14, 14))}
    draws = {"won": 0, "drawn": 20, "lost": 0, "win_rate": None, "win_rate_ci": None}
    assert soccer_study._compare(main, draws) == (
        "– vs `main`'s 1.00 [0.78, 1.00] (too few decided games to compare; games won: 0 of 20 [0.00, 0.16] "
        "vs `main`'s 14 of 20 [0.48, 0.85], fewer, intervals apart)")
    assert soccer_study._compare(draws, main, "healthy").endswith(
        "games won: 14 of 20 [0.48, 0.85] vs healthy 0 of 20 [0.00, 0.16], more, intervals apart)")
    close = {"won": 12, "drawn": 8, "lost": 0, "win_rate": 1.0, "win_rate_ci": list(wilson(12, 12))}
    assert soccer_study._compare(main, close).endswith(
        "no difference the intervals can show (games won: 12 of 20 [0.39, 0.78] vs `main`'s 14 of 20 [0.48, 0.85], "
        "no difference the intervals can show)")
    apart = {"won": 0, "drawn": 0, "lost": 20, "win_rate": 0.0, "win_rate_ci": list(wilson(0, 20))}
    assert soccer_study._compare(main, apart).endswith("worse (intervals apart)")  # decided games tell: no share


def test_a_tiny_study_trains_plays_and_renders(tmp_path):
    out, doc = tmp_path / "runs", tmp_path / "docs" / "soccer.md"
    common = ["--learners", "ppo", "--seeds", "0", "--steps", "200", "--games", "1", "--jobs", "1",
              "--out", str(out), "--results-dir", str(tmp_path), "--doc", str(doc),
              "--evals", "0", "--eval-episodes", "1", "--archive", "", "--broken-games", "1"]
    soccer_study.main(common + ["--variants", "main", "sparse", "--tournament-variants", "main"])
    data = json.load(open(tmp_path / "soccer_study.json"))["data"]
    assert set(data["runs"]) == {"ppo__main__s0", "ppo__sparse__s0"}
    main = data["runs"]["ppo__main__s0"]
    # the tournament: ppo, scripted, random; one game per side against each of the other two
    assert sum(main["vs_random"][k] for k in ("won", "drawn", "lost")) == 2
    assert sum(data["runs"]["ppo__sparse__s0"]["vs_scripted"][k] for k in ("won", "drawn", "lost")) == 2
    # the broken-teammate round: the tournament run and the scripted team, one game a side per role
    for role in ("striker", "goalie"):
        assert sum(main["broken"][role]["vs_scripted"][k] for k in ("won", "drawn", "lost")) == 2
        assert sum(data["scripted"]["broken"][role]["vs_random"][k] for k in ("won", "drawn", "lost")) == 2
    assert data["runs"]["ppo__sparse__s0"]["broken"] is None and data["settings"]["tournament_variants"] == ["main"]
    config = json.load(open(os.path.join(main["run_dir"], "config.json")))
    assert config["RunConfig"]["mode"] == "independent"  # per-role
    assert config["SelfPlayConfig"]["curriculum_advance"] == 10.0 and config["SelfPlayConfig"]["random_ratio"] == 0.5
    assert config["EnvConfig"]["env_kwargs"]["shaping"] == ["ball_to_goal", "approach_ball", "behind_ball"]
    sparse = json.load(open(os.path.join(data["runs"]["ppo__sparse__s0"]["run_dir"], "config.json")))
    assert "shaping" not in sparse["EnvConfig"]["env_kwargs"] and sparse["SelfPlayConfig"]["curriculum_advance"] == 0
    text = doc.read_text()
    assert "## Table 1, again" in text and "| PPO | main |" in text and "## Verdict" in text
    assert (tmp_path / "docs" / "soccer_main_win_rates.png").exists() and "## Tournament: `main`" in text
    videos = tmp_path / "docs" / "soccer_videos_main"
    assert sorted(p.name for p in videos.iterdir()) == ["ppo__main__s0_vs_random.mp4", "ppo__main__s0_vs_scripted.mp4",
                                                       "scripted_vs_random.mp4"]
    assert "(soccer_videos_main/scripted_vs_random.mp4)" in text
    assert "## A broken teammate" in text and "| scripted |  |" in text and "with its goalie's drive dead" in text
    # finished runs are reused; a run of another budget is not
    mtime = os.path.getmtime(os.path.join(main["run_dir"], "summary.txt"))
    soccer_study.main(common + ["--variants", "main", "--train-only"])
    assert os.path.getmtime(os.path.join(main["run_dir"], "summary.txt")) == mtime
    soccer_study.main([*common[:5], "300", *common[6:], "--variants", "main", "--train-only"])
    assert os.path.getmtime(os.path.join(main["run_dir"], "summary.txt")) != mtime


def test_the_guard_and_scripted_variants_change_only_their_lever():
    """The on-request variants: ``guard`` gives the goalie the guard point and the striker the
    attacking terms (per-role weights); ``scripted`` adds scripted draws; all else is the recipe's."""
    import argparse
    import dataclasses

    args = argparse.Namespace(steps=1000, out="unused", evals=0, eval_episodes=1)
    main = [dataclasses.asdict(c) for c in soccer_study.configs("ppo", "main", 0, args)]
    guard = [dataclasses.asdict(c) for c in soccer_study.configs("ppo", "guard", 0, args)]
    scripted = [dataclasses.asdict(c) for c in soccer_study.configs("ppo", "scripted", 0, args)]
    kwargs = guard[1]["env_kwargs"]
    assert kwargs["shaping"] == ["ball_to_goal", "approach_ball", "behind_ball", "guard_goal"]
    assert kwargs["shaping_weights"]["guard_goal"] == {"goalie": 0.05}
    assert kwargs["shaping_weights"]["behind_ball"] == {"striker": 0.05}
    assert {k: v for k, v in kwargs.items() if not k.startswith("shaping")} == \
        {k: v for k, v in main[1]["env_kwargs"].items() if not k.startswith("shaping")}
    assert guard[3] == main[3] and guard[0] == main[0]
    assert scripted[3]["scripted_ratio"] == 0.25 and main[3]["scripted_ratio"] == 0.0
    assert {**scripted[3], "scripted_ratio": 0.0} == main[3] and scripted[1] == main[1]
    demos = [dataclasses.asdict(c) for c in soccer_study.configs("ppo", "demos", 0, args)]
    assert demos[3]["demo_games"] == 120 and main[3]["demo_games"] == 0 and demos[3]["demo_value"]
    assert {**demos[3], "demo_games": 0, "demo_value": False} == main[3] and demos[1] == main[1] and demos[0] == main[0]
    off_policy = [dataclasses.asdict(c) for c in soccer_study.configs("maac", "demos", 0, args)]
    assert off_policy[3]["demo_games"] == 120 and not off_policy[3]["demo_value"]  # MAAC's critic is not fitted
    assert soccer_study.applies("maac", "demos") and not soccer_study.applies("maddpg", "shared")
    import pz_faultyrobots

    env = pz_faultyrobots.make("soccer_twos-v0", **kwargs)  # the env takes the per-role weights
    _, infos = env.reset(seed=0)
    assert "reward_guard_goal" in infos["blue_goalie"]


def test_a_killed_run_continues_and_archived_runs_come_back(tmp_path):
    """A run killed after a checkpoint continues from it (the attempt kept as ``.part1``, the
    wall time summed); a finished run's archive copy is a run directory that a fresh ``--out``
    reuses instead of training again, and plays from its policy-only checkpoint."""
    import glob

    from baselines.common.checkpoint import read_checkpoint

    out, archive = tmp_path / "runs", tmp_path / "archive"
    common = ["--learners", "ppo", "--seeds", "0", "--steps", "3000", "--jobs", "1", "--results-dir", str(tmp_path),
              "--evals", "0", "--eval-episodes", "1", "--variants", "main", "--train-only"]
    soccer_study.main(common + ["--out", str(out), "--archive", ""])
    run_dir = out / "ppo__main__s0"
    steps = sorted(int(os.path.basename(c)[5:-4]) for c in glob.glob(str(run_dir / "checkpoints" / "step_*.zip")))
    assert len(steps) >= 9 and steps[-1] >= 3000  # every 300 env steps
    killed_at = steps[len(steps) // 2]
    for name in ("study.json", "summary.txt", "checkpoints/final.zip"):  # as a kill leaves it
        os.remove(run_dir / name)
    for step in steps:
        if step > killed_at:
            os.remove(run_dir / "checkpoints" / f"step_{step}.zip")
    soccer_study.main(common + ["--out", str(out), "--archive", str(archive)])
    record = json.load(open(run_dir / "study.json"))
    assert record["attempts"] == ["ppo__main__s0.part1"] and (out / "ppo__main__s0.part1").is_dir()
    assert record["continued_from"].endswith(f"ppo__main__s0.part1/checkpoints/step_{killed_at}.zip")
    summary = open(run_dir / "summary.txt").read()
    this_run = int(summary.split("(this run: ")[1].split(";")[0])
    total = int(summary.split("env steps: ")[1].split(" ")[0])
    assert total == killed_at + this_run and killed_at + this_run >= 3000 and this_run < 3000
    attempt = float(summary.split("wall time: ")[1].split(" s")[0])
    assert record["wall_s"] > attempt  # the killed attempt's kept time is added
    # the archive: small files and a policy-only final checkpoint, reused by a fresh --out
    kept = archive / "ppo__main__s0"
    assert read_checkpoint(str(kept / "checkpoints" / "final.zip"))["policy_only"]
    fresh = tmp_path / "fresh"
    soccer_study.main(common + ["--out", str(fresh), "--archive", str(archive)])
    assert json.load(open(fresh / "ppo__main__s0" / "study.json")) == record
    assert open(fresh / "ppo__main__s0" / "summary.txt").read() == summary  # not trained again
    assert soccer_study.summary_of(str(fresh / "ppo__main__s0"))["wall_s"] == record["wall_s"]
    games = soccer_study.matches_against({"ppo": str(fresh / "ppo__main__s0")}, ["random"], 1, 0, 1)
    assert len(games) == 2


def test_a_run_from_before_an_option_existed_is_still_the_same_run(tmp_path):
    """An option added after a run trained takes its default (the earlier behaviour) when the run's
    record is compared; an option the run set differently makes it another run (removed)."""
    import argparse

    args = argparse.Namespace(steps=1000, out=str(tmp_path), evals=0, eval_episodes=1)
    expected = soccer_study.expected_configs("ppo", "main", 0, args)
    run_dir = tmp_path / "ppo__main__s0"

    def write(configs):
        (run_dir / "checkpoints").mkdir(parents=True, exist_ok=True)
        (run_dir / "checkpoints" / "final.zip").write_bytes(b"")
        (run_dir / "study.json").write_text(json.dumps({"configs": configs, "wall_s": 1.0}))

    older = json.loads(json.dumps(expected))
    del older["SelfPlayConfig"]["demo_value"]  # recorded before demo_value existed
    write(older)
    assert soccer_study.finished("ppo", "main", 0, args) == str(run_dir)
    older["SelfPlayConfig"]["demo_games"] = 60  # set, unlike the recipe
    write(older)
    assert soccer_study.finished("ppo", "main", 0, args) is None and not run_dir.exists()


def test_the_broken_round_kills_the_named_teams_own_player_on_either_side(monkeypatch):
    from baselines import tournament

    calls = []
    real = tournament.play_games

    def spy(matches, env_kwargs=None, faults=None):
        calls.append((list(matches), faults))
        return real(matches, env_kwargs, faults)

    monkeypatch.setattr(tournament, "play_games", spy)
    monkeypatch.setattr(soccer_study, "MAX_CYCLES", 40)
    games = soccer_study.matches_against({"mine": "scripted"}, ["random"], 2, 5, 1, broken="goalie")
    assert [(g.blue, g.purple, g.seed) for g in games] == [("mine", "random", 5), ("random", "mine", 5),
                                                           ("mine", "random", 6), ("random", "mine", 6)]
    by_fault = {tuple(f): m for m, f in calls}
    assert by_fault[("dead(blue_goalie)",)] == [("scripted", "random", 5), ("scripted", "random", 6)]
    assert by_fault[("dead(purple_goalie)",)] == [("random", "scripted", 5), ("random", "scripted", 6)]
    # the same games as played by hand with the fault named
    by_hand = real([("random", "scripted", 6)], {"max_cycles": 40}, ["dead(purple_goalie)"])[0]
    assert (games[3].goals_blue, games[3].goals_purple, games[3].steps) == (by_hand.goals_blue, by_hand.goals_purple,
                                                                            by_hand.steps)
    healthy = soccer_study.matches_against({"mine": "scripted"}, ["random"], 1, 5, 1)
    assert calls[-1][1] is None and len(healthy) == 2


def test_the_study_renders_headless_without_mujoco_gl_set():
    """The study's imports leave MuJoCo unloaded until pz_faultyrobots has picked the headless GL
    backend (benchmarks/results.py once imported MuJoCo first: the match videos failed at the end
    of a real study with "an OpenGL platform library has not been loaded")."""
    import subprocess

    env = {k: v for k, v in os.environ.items() if k not in ("MUJOCO_GL", "DISPLAY", "WAYLAND_DISPLAY")}
    code = ("import os, sys; sys.path.insert(0, 'benchmarks'); import soccer_study, results; "
            "from baselines.tournament import run_tournament; import pz_faultyrobots; "
            "print(os.environ.get('MUJOCO_GL'))")
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True,
                         cwd=os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
    assert out.stdout.strip() == "egl"


def test_the_page_names_the_mujoco_its_games_were_played_under():
    """Records of seeded games change with MuJoCo's version: a page rendered under another version
    than its games were played under says so (issue 33)."""
    import mujoco

    same = soccer_study._version_line({"machine": {"mujoco": mujoco.__version__}})
    assert same == f"The games were played under MuJoCo {mujoco.__version__}."
    other = soccer_study._version_line({"machine": {"mujoco": "4.1.0-not-this"}})
    assert other.startswith("The games were played under MuJoCo 4.1.0-not-this.")
    assert f"rendered under MuJoCo {mujoco.__version__}" in other and "give other records" in other
