"""The soccer self-play example at a tiny budget: trains per-role PPO, holds the tournament."""

import os
import sys

sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", "examples"))
import soccer_selfplay  # noqa: E402


def test_trains_then_plays_every_pair(tmp_path, capsys):
    summary = soccer_selfplay.main(["--tiny", "--out", str(tmp_path)])  # 2048 steps, 1 game, no video
    teams = [row["team"] for row in summary["standings"]]
    assert {"random", "scripted"} < set(teams) and len(teams) == 3
    assert all(row["games"] == 4 for row in summary["standings"])  # 1 game per side against each other team
    out = capsys.readouterr().out
    assert "win rate (decided)" in out and "tournament.md" in out
    run_dir = [d for d in os.listdir(tmp_path) if d.startswith("soccer_twos-v0__ppo")][0]
    assert os.path.exists(os.path.join(tmp_path, run_dir, "tournament", "games.csv"))
