"""The watch command: one video per fault condition of a checkpoint's policy, ant and soccer."""

import os

from baselines.__main__ import main as cli


def _train(tmp_path, capsys, *args):
    assert cli(["train", *args, "--no-progress", "--eval-episodes", "1", "--runs-dir", str(tmp_path / "runs")]) == 0
    out = capsys.readouterr().out
    return out.split("checkpoint: ")[1].split("\n")[0]


def test_watch_writes_a_video_per_condition(tmp_path, capsys):
    checkpoint = _train(tmp_path, capsys, "--algo", "ppo", "--env-kwargs", '{"partition": "4x2", "max_cycles": 30}',
                        "--n-envs", "1", "--total-timesteps", "64", "--algo-n-steps", "32", "--algo-batch-size", "32")
    out_dir = tmp_path / "videos"
    assert cli(["watch", checkpoint, "--faults", "none", "--faults", "dead(leg_1)", "--steps", "12",
                "--size", "64", "48", "--out", str(out_dir)]) == 0
    lines = capsys.readouterr().out.strip().splitlines()
    assert lines[0].startswith("[none] 13 frames") and lines[1].startswith("[dead(leg_1)] 13 frames")
    files = sorted(os.listdir(out_dir))
    assert len(files) == 2 and all(os.path.getsize(out_dir / f) > 500 for f in files)
    assert cli(["watch", checkpoint, "--steps", "0"]) == 2  # one line, not a traceback
    assert "--steps must be at least 1" in capsys.readouterr().err


def test_a_self_play_team_is_watched_against_the_random_team(tmp_path, capsys):
    checkpoint = _train(tmp_path, capsys, "--algo", "ppo", "--env-id", "soccer_twos-v0", "--env-kwargs",
                        '{"obs_type": "vector", "max_cycles": 20}', "--n-envs", "1", "--self-play",
                        "--total-timesteps", "40", "--algo-n-steps", "20", "--algo-batch-size", "20")
    assert cli(["watch", checkpoint, "--steps", "30", "--size", "64", "48", "--out", str(tmp_path / "v")]) == 0
    line = capsys.readouterr().out.strip()
    assert line.startswith("[none] ") and int(line.split()[1]) <= 21  # the game ends at max_cycles
