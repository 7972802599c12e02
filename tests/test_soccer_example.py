"""The soccer match example: plays, writes a video and the score, never overwrites."""

import os
import sys

sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", "examples"))
import soccer_match  # noqa: E402


def test_match_writes_video_and_score(tmp_path, capsys):
    first = soccer_match.main(["--tiny", "--out", str(tmp_path)])  # 12 steps, 96x72
    second = soccer_match.main(["--steps", "12", "--size", "96", "72", "--out", str(tmp_path),
                                "--blue", "random", "--purple", "scripted-dead", "--camera", "top"])
    assert first["video"] != second["video"]
    for result in (first, second):
        assert os.path.getsize(result["video"]) > 1000
        score = open(os.path.join(os.path.dirname(result["video"]), "score.txt")).read()
        assert score.startswith("blue (")
    assert "dead(purple_striker, start_step=6)" in open(
        os.path.join(os.path.dirname(second["video"]), "score.txt")).read()
    assert "wrote" in capsys.readouterr().out
