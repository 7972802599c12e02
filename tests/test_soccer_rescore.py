"""The soccer rescoring's pure parts against hand-worked values: the selection on training-time
evaluations, the verdict rule, the fresh seeds, the records, and the page's MuJoCo version line.
No game is played."""

import os
import sys

import pytest
from scipy.stats import binomtest

sys.path.insert(0, os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "benchmarks"))

import soccer_rescore as sr  # noqa: E402
from baselines.tournament import Game  # noqa: E402

HEADER = "env_step,episode,condition,mean_return,std_return,episodes,win_rate,goals_for,goals_against\n"


def write_evaluations(path, rows):
    with open(path, "w") as f:
        f.write(HEADER + "".join(f"{step},0,{cond},0.0,0.0,{n},{rate},0,0\n" for step, cond, n, rate in rows))
    return str(path)


def scipy_wilson(k, n):
    ci = binomtest(k, n).proportion_ci(confidence_level=0.95, method="wilson")
    return ci.low, ci.high


# -- selection --------------------------------------------------------------------------------------
def test_selection_pools_the_last_evaluations_one_per_env_step(tmp_path):
    path = write_evaluations(tmp_path / "evaluations.csv", [
        (100, "current", 10, 0.2), (200, "current", 10, 0.5), (300, "current", 10, 0.4),
        (300, "dead(blue_striker)", 10, 1.0),  # another condition: not read
        (400, "current", 10, 0.7), (400, "current", 10, 0.9)])  # the final evaluation at the last step
    rows = sr.read_evaluations(path)
    assert [r["env_step"] for r in rows] == [100, 200, 300, 400, 400]
    score = sr.selection_score(rows, last=3)
    # by hand: steps 200, 300, 400 (the later row, 9 wins): 5 + 4 + 9 = 18 of 30; all: 2 + 5 + 4 + 9 = 20 of 40
    assert score["env_steps"] == [200, 300, 400]
    assert (score["wins"], score["games"], score["all_wins"], score["all_games"]) == (18, 30, 20, 40)
    assert score["score"] == pytest.approx(0.6) and score["all_score"] == pytest.approx(0.5)
    assert sr.selection_score(rows, last=1)["wins"] == 9


def test_selection_refuses_too_few_rows_and_a_rate_that_is_not_a_count(tmp_path):
    rows = [{"env_step": 1, "episodes": 10, "wins": 3}, {"env_step": 1, "episodes": 10, "wins": 4}]
    with pytest.raises(ValueError, match="needs 2, the run has 1"):
        sr.selection_score(rows, last=2)
    with pytest.raises(ValueError, match="last must be"):
        sr.selection_score(rows, last=0)
    with pytest.raises(ValueError, match="not a count of wins"):
        sr.read_evaluations(write_evaluations(tmp_path / "e.csv", [(1, "current", 10, 0.25)]))


def test_select_breaks_ties_on_all_evaluations_then_order():
    def s(w, g, aw, ag):
        return {"wins": w, "games": g, "all_wins": aw, "all_games": ag}
    scores = {"a": s(18, 30, 20, 40), "b": s(18, 30, 30, 50), "c": s(6, 10, 3, 5)}
    # a, b, c all win 0.6 of their last evaluations; b and c 0.6 of all, a 0.5: b (first of b, c)
    assert sr.select(scores) == "b"
    assert sr.select({"c": scores["c"], "b": scores["b"], "a": scores["a"]}) == "c"
    # a higher last score wins whatever all evaluations say: 19/30 > 18/30
    assert sr.select({**scores, "d": s(19, 30, 19, 100)}) == "d"
    # exact: 23/30 from rows 0.8, 0.7, 0.8 and from 0.7, 0.8, 0.8 tie; the tie-break decides
    assert sr.select({"ppo": s(23, 30, 64, 90), "a2c": s(23, 30, 75, 100)}) == "a2c"
    with pytest.raises(ValueError):
        sr.select({})


# -- the verdict ------------------------------------------------------------------------------------
@pytest.mark.parametrize("wins, decided, expected", [
    (60, 100, "met"),        # Wilson low end 0.502 (worked by hand: centre 0.5963, half-width 0.0943)
    (59, 100, "undecided"),  # low end 0.492
    (41, 100, "undecided"),  # high end 0.508
    (40, 100, "not met"),    # high end 0.498
    (0, 0, "undecided"),     # no decided game
    (12, 12, "met"),         # low end 0.757
])
def test_verdict_rule(wins, decided, expected):
    v = sr.verdict(wins, decided)
    assert v["verdict"] == expected
    if decided:
        assert v["win_rate_ci"] == pytest.approx(scipy_wilson(wins, decided), abs=1e-9)
        assert v["win_rate"] == wins / decided
    else:
        assert v["win_rate"] is None and v["win_rate_ci"] == [0.0, 1.0]


def test_verdict_hand_worked_interval_and_threshold():
    assert sr.verdict(60, 100)["win_rate_ci"] == pytest.approx([0.5020, 0.6906], abs=5e-4)
    assert sr.verdict(60, 100, threshold=0.6)["verdict"] == "undecided"
    assert sr.verdict(60, 100, threshold=0.7)["verdict"] == "not met"
    for bad in (0.0, 1.0, 1.5):
        with pytest.raises(ValueError, match="threshold"):
            sr.verdict(1, 2, threshold=bad)


# -- records ----------------------------------------------------------------------------------------
def test_records_count_both_sides_with_rates_over_decided_and_all_games():
    games = [Game("r", "scripted", 1, 1, 0), Game("scripted", "r", 2, 0, 1),  # two wins, one a side
             Game("r", "scripted", 3, 0, 0), Game("scripted", "r", 4, 0, 0),  # two draws
             Game("scripted", "r", 5, 1, 0),                                  # a loss
             Game("r", "random", 6, 0, 1)]                                    # another opponent
    rec = sr.record_of(games, "r", "scripted")
    assert (rec["wins"], rec["draws"], rec["losses"], rec["games"]) == (2, 2, 1, 5)
    assert rec["win_rate"] == 2 / 3 and rec["win_share"] == 2 / 5
    assert rec["win_rate_ci"] == pytest.approx(scipy_wilson(2, 3)) and rec["win_share_ci"] == pytest.approx(scipy_wilson(2, 5))
    assert (rec["goals_for"], rec["goals_against"]) == (2, 1)
    none = sr.record_of(games, "r", "nobody")
    assert none["games"] == 0 and none["win_rate"] is None and none["win_share"] is None
    pooled = sr.pooled([rec, sr.record_of(games, "r", "random")])
    assert (pooled["wins"], pooled["draws"], pooled["losses"]) == (2, 2, 2)
    assert pooled["win_rate"] == 0.5 and pooled["win_share"] == 2 / 6


def test_spread_over_seeds_leaves_out_runs_without_a_decided_game():
    assert sr.spread([0.6, None, 0.2]) == {"min": 0.2, "median": pytest.approx(0.4), "max": 0.6, "n": 2, "missing": 1}
    assert sr.spread([0.1, 0.9, 0.2])["median"] == 0.2  # the mean would be 0.4
    assert sr.spread([None, None]) is None


def test_best_on_fresh_keeps_ties():
    runs = {n: {"vs_scripted": {"win_rate": r}} for n, r in (("a", 0.4), ("b", 0.6), ("c", 0.6), ("d", None))}
    assert sr.best_on_fresh(runs, ["a", "b", "c", "d"]) == ["b", "c"]
    assert sr.best_on_fresh(runs, ["d"]) == []


# -- fresh seeds ------------------------------------------------------------------------------------
def test_fresh_seeds_are_shared_by_every_run_and_distinct():
    seeds = sr.fresh_seeds(3, base=100, stride=4)
    assert seeds == {("scripted", "blue"): [100, 104, 108], ("scripted", "purple"): [112, 116, 120],
                     ("random", "blue"): [124, 128, 132], ("random", "purple"): [136, 140, 144]}
    matches, names = sr.fresh_matches({"x": "runs/x", "y": "runs/y"}, seeds)
    assert len(matches) == 2 * 2 * 2 * 3
    assert matches[0] == ("runs/x", "scripted", 100) and names[0] == ("x", "scripted")
    assert matches[3] == ("scripted", "runs/x", 112) and names[3] == ("scripted", "x")
    for run in ("x", "y"):  # every run plays each seed once, on the same seeds
        assert sorted(m[2] for m, n in zip(matches, names) if run in n) == sorted(s for v in seeds.values() for s in v)
    with pytest.raises(ValueError):
        sr.fresh_seeds(0)
    with pytest.raises(ValueError):
        sr.fresh_seeds(2, stride=2)


def test_study_seeds_and_the_overlap_with_the_random_teams_streams():
    settings = {"learners": ["ppo", "a2c", "maddpg", "maac"], "seeds": [0, 1, 2], "tournament_variants": ["demos"],
                "games_per_side": 10, "broken_games_per_side": 5}
    used = sr.study_seeds(settings)
    # 14 teams: 91 pairs x 2 sides x 10 games = 1820 seeds, 0-1819
    assert used["tournament"] == [0, 1819]
    assert used["other variants"] == [10_000, 10_009] and used["broken teammate"] == [20_000, 20_004]
    assert sr.overlap(sr.fresh_seeds(50), used) == []
    # a fresh game from seed 1821 draws the random streams 1821-1823; the study's last, 1819-1821
    assert sr.overlap({("scripted", "blue"): [1821]}, used) == [1821]
    assert sr.overlap({("scripted", "blue"): [1822]}, used) == []
    assert sr.overlap({("scripted", "blue"): [9_998]}, used) == [10_000]


# -- the page ---------------------------------------------------------------------------------------
def _result(played="4.1.0"):
    rec = {"wins": 7, "draws": 2, "losses": 1, "games": 10, "win_rate": 0.875, "win_rate_ci": [0.53, 0.98],
           "win_share": 0.7, "win_share_ci": [0.40, 0.89], "goals_for": 7, "goals_against": 1}
    sel = {"env_steps": [1, 2, 3], "wins": 20, "games": 30, "score": 2 / 3, "all_wins": 40, "all_games": 60,
           "all_score": 2 / 3}
    spread = {"min": 0.875, "median": 0.875, "max": 0.875, "n": 1, "missing": 0}
    learner = {"pooled": rec, "win_rate_spread": spread, "win_share_spread": spread}
    return {"date": "2026-12-21T00:00:00+00:00", "command": "python benchmarks/soccer_rescore.py",
            "machine": {"cpu": "a CPU", "mujoco": played},
            "data": {"settings": {"archive": "a", "variant": "demos", "learners": ["ppo"], "seeds": [0],
                                  "opponents": ["scripted", "random"], "games_per_side": 5, "seed_base": 100,
                                  "seed_stride": 4, "seed_range": [100, 176], "study_seeds": {"tournament": [0, 9]},
                                  "last": 3, "evaluation_opponent": "random", "max_cycles": 400, "threshold": 0.5,
                                  "processes": 1},
                     "versions": {"mujoco": played, "torch": "2.13.0", "numpy": "2.4.6", "pz_faultyrobots": "0.1.0"},
                     "games": 20, "games_wall_s": 60.0,
                     "runs": {"ppo__demos__s0": {"learner": "ppo", "seed": 0, "selection": sel,
                                                 "vs_scripted": rec, "vs_random": rec}},
                     "learners": {"ppo": {"runs": ["ppo__demos__s0"], "selected": "ppo__demos__s0",
                                          "best_on_fresh": ["ppo__demos__s0"], "vs_scripted": learner,
                                          "vs_random": learner}},
                     "selection": {"per_learner": {"ppo": "ppo__demos__s0"}, "overall": "ppo__demos__s0"},
                     "verdict": {"run": "ppo__demos__s0", **sr.verdict(7, 8), "best_on_fresh": ["ppo__demos__s0"],
                                 "learner_pooled": {"learner": "ppo", **sr.verdict(7, 8)}},
                     "study": None}}


def test_page_states_the_mujoco_version_and_a_different_one_installed():
    same = sr.render_text(_result("4.1.0"), "4.1.0")
    assert "played under MuJoCo 4.1.0 (torch 2.13.0, numpy 2.4.6, pz_faultyrobots 0.1.0)" in same
    assert "another version" not in same
    other = sr.render_text(_result("4.1.0"), "4.2.0")
    assert "Rendered with MuJoCo 4.2.0 installed: these records were played under another version (MuJoCo 4.1.0)" in other
    assert "another version" in sr.render_text(_result("4.1.0"), None) and "no MuJoCo installed" in sr.render_text(
        _result("4.1.0"), None)


def test_page_numbers_come_from_the_result():
    page = sr.render_text(_result(), "4.1.0")
    # 7 of 8 decided: Wilson [0.5291, 0.9776] (scipy), low end >= 0.5: met
    lo, hi = scipy_wilson(7, 8)
    assert f"wins 7 of 8 decided fresh games: 0.88 [{lo:.2f}, {hi:.2f}] — **met**" in page
    assert "| ppo__demos__s0 | 7–2–1 | 0.88 [0.53, 0.98] | 0.70 [0.40, 0.89] |" in page
    assert "20 games in 1.0 min" in page and "100–176 in steps of 4" in page
    assert "| ppo__demos__s0 | 1, 2, 3 | 20 / 30 (0.67) | 40 / 60 (0.67) | best PPO, best overall |" in page
