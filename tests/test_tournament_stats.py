"""The tournament's statistics on hand-made results tables: Wilson intervals as the roots of their
defining quadratic, win rates over decided games, the standings' order, and OpenSkill ratings
replayed by hand in the games' order. No games are played."""

import math

import numpy as np
import pytest

from baselines import tournament as T

pytest.importorskip("openskill", reason="openskill (the ratings) is not installed")

Z95 = 1.959963984540054  # the 97.5% normal quantile


def _wilson_by_hand(k, n, z=Z95):
    """The p with (k/n - p)^2 = z^2 p (1 - p) / n: the two roots of
    (1 + z^2/n) p^2 - (2 k/n + z^2/n) p + (k/n)^2 = 0."""
    phat = k / n
    low, high = sorted(np.roots([1 + z * z / n, -(2 * phat + z * z / n), phat * phat]).real)
    return max(0.0, low), min(1.0, high)


def test_the_wilson_interval_solves_its_quadratic():
    for k, n in ((8, 10), (1, 3), (3, 4), (0, 5), (5, 5), (17, 40)):
        assert T.wilson(k, n) == pytest.approx(_wilson_by_hand(k, n), abs=1e-9)
    low, high = T.wilson(8, 10)
    assert low < 0.8 < high and T.wilson(8, 10, z=1.6448536269514722)[0] > low  # 95% is the default


def _games():
    """ace beats everyone (once 2:0, once 1:0, on both sides); dud loses to everyone; mid and dud
    draw twice and mid beats dud once; ace and mid also draw once."""
    return [T.Game("ace", "mid", 0, 2, 0), T.Game("mid", "ace", 1, 0, 1), T.Game("ace", "dud", 2, 3, 1),
            T.Game("dud", "ace", 3, 0, 2), T.Game("mid", "dud", 4, 1, 0), T.Game("dud", "mid", 5, 0, 0),
            T.Game("mid", "dud", 6, 0, 0), T.Game("ace", "mid", 7, 1, 1)]


def test_a_record_s_rate_and_interval_are_over_decided_games_and_its_shares_over_all():
    r = T.tally(_games())[("mid", "dud")]
    assert (r.wins, r.draws, r.losses, r.goals_for, r.goals_against) == (1, 2, 0, 1, 0)
    assert r.win_rate == 1.0 and r.win_rate_ci == pytest.approx(_wilson_by_hand(1, 1))
    assert r.share_ci("draws") == pytest.approx(_wilson_by_hand(2, 3))
    assert r.share_ci("wins") == pytest.approx(_wilson_by_hand(1, 3))
    d = T.tally(_games())[("dud", "mid")]
    assert (d.wins, d.draws, d.losses) == (0, 2, 1) and d.win_rate == 0.0


def test_standings_count_every_game_and_rate_the_decided_ones():
    table = {r["team"]: r for r in T.standings(_games(), ["dud", "mid", "ace"])}
    ace, mid, dud = table["ace"], table["mid"], table["dud"]
    assert (ace["games"], ace["wins"], ace["draws"], ace["losses"]) == (5, 4, 1, 0)
    assert (mid["games"], mid["wins"], mid["draws"], mid["losses"]) == (6, 1, 3, 2)
    assert (dud["games"], dud["wins"], dud["draws"], dud["losses"]) == (5, 0, 2, 3)
    assert ace["win_rate"] == 1.0 and mid["win_rate"] == pytest.approx(1 / 3) and dud["win_rate"] == 0.0
    assert mid["win_rate_ci"] == pytest.approx(_wilson_by_hand(1, 3))
    assert ace["win_rate_ci"] == pytest.approx(_wilson_by_hand(4, 4))
    assert [r["team"] for r in T.standings(_games(), ["dud", "mid", "ace"])] == ["ace", "mid", "dud"]


def test_equal_win_rates_rank_the_team_with_more_wins_first():
    games = [T.Game("few", "x", 0, 1, 0), T.Game("many", "x", 1, 1, 0), T.Game("x", "many", 2, 0, 1),
             T.Game("x", "few", 3, 0, 0)]  # both unbeaten: few 1 win, many 2
    assert [r["team"] for r in T.standings(games, ["few", "many", "x"])] == ["many", "few", "x"]


def test_the_win_matrix_reads_row_against_column():
    m = T.win_matrix(_games(), ["ace", "mid", "dud"])
    assert m[0, 1] == 1.0 and m[1, 0] == 0.0 and m[1, 2] == 1.0 and m[2, 1] == 0.0 and m[0, 0] == -1


def test_ratings_replay_the_games_in_order_and_rank_the_winner_first():
    """A team that wins every game rates above one that loses every game; each rating is the
    Plackett-Luce update of the games one after another (replayed here), its ordinal mu - 3 sigma."""
    from openskill.models import PlackettLuce

    games = [T.Game("a", "b", 0, 1, 0), T.Game("b", "c", 1, 0, 0), T.Game("c", "a", 2, 2, 1),
             T.Game("a", "c", 3, 3, 0), T.Game("b", "a", 4, 0, 1)]
    rated = T.ratings(games, ["a", "b", "c"])
    model = PlackettLuce()
    ref = {n: model.rating(name=n) for n in "abc"}
    for blue, purple, ranks in (("a", "b", [0, 1]), ("b", "c", [0, 0]), ("c", "a", [0, 1]), ("a", "c", [0, 1]),
                                ("b", "a", [1, 0])):
        [[ref[blue]], [ref[purple]]] = model.rate([[ref[blue]], [ref[purple]]], ranks=ranks)
    for n in "abc":
        assert rated[n]["mu"] == pytest.approx(ref[n].mu) and rated[n]["sigma"] == pytest.approx(ref[n].sigma)
        assert rated[n]["ordinal"] == pytest.approx(ref[n].mu - 3 * ref[n].sigma)
    # the same games in the other order rate otherwise: the order is part of the answer
    backwards = T.ratings(games[::-1], ["a", "b", "c"])
    assert not math.isclose(backwards["c"]["mu"], rated["c"]["mu"], rel_tol=1e-6)
    sweep = T.ratings([T.Game("w", "l", k, 1, 0) if k % 2 else T.Game("l", "w", k, 0, 2) for k in range(4)], ["w", "l"])
    assert sweep["w"]["ordinal"] > sweep["l"]["ordinal"] and sweep["w"]["mu"] > sweep["l"]["mu"]
