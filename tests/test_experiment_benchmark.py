"""The experiment throughput benchmark runs end to end at a tiny budget and writes its result."""

import json
import os
import sys

import pytest

sys.path.insert(0, os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "benchmarks"))

pytest.importorskip("ray", reason="the experiments extra (ray[tune]) is not installed")

import experiment_throughput  # noqa: E402


def test_one_and_two_trials_at_once_are_timed(tmp_path, capsys):
    experiment_throughput.main(["--trials", "2", "--steps", "400", "--results-dir", str(tmp_path)])
    data = json.loads((tmp_path / "experiment_throughput.json").read_text())["data"]
    assert set(data["rows"]) == {"1", "2"}
    for row in data["rows"].values():
        assert len(row["trial_wall_s"]) == 2 and row["wall_s"] > 0
    assert data["ratio"] == pytest.approx(data["rows"]["2"]["trials_per_hour"] / data["rows"]["1"]["trials_per_hour"])
    assert "two at once / one at a time" in capsys.readouterr().out
