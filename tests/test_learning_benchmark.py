"""The learning benchmark's driver, at a tiny budget: parallel runs, and reusing finished runs."""

import json
import os
import sys

sys.path.insert(0, os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "benchmarks"))

import learning  # noqa: E402


def run_dirs(out):
    return [name for name in os.listdir(out) if name.startswith("faulty_ant-v0__")]


def test_runs_in_parallel_then_reuses_only_runs_of_the_same_configuration(tmp_path, capsys):
    out = str(tmp_path / "runs")
    common = ["--algos", "maddpg", "--env-steps", "1200", "--eval-episodes", "1", "--out", out,
              "--results-dir", str(tmp_path)]
    first = learning.main(common + ["--seeds", "0", "1", "--jobs", "2"])
    assert len(run_dirs(out)) == 2
    capsys.readouterr()
    # seed 1 is reused, seed 2 is new; a run of another budget is never taken for this one
    second = learning.main(common + ["--seeds", "1", "2", "--reuse"])
    printed = capsys.readouterr().out
    assert "maddpg seed 1: reusing" in printed and "maddpg seed 2: reusing" not in printed
    assert second["maddpg"]["last10"][0] == first["maddpg"]["last10"][1]
    assert len(run_dirs(out)) == 3
    record = json.load(open(tmp_path / "learning.json"))["data"]
    assert record["settings"]["reused_runs"] == [second["maddpg"]["runs"][0]]
    learning.main(common[:3] + ["1000"] + common[4:] + ["--seeds", "1", "--reuse"])
    assert "reusing" not in capsys.readouterr().out
    assert len(run_dirs(out)) == 4


def test_a_run_saved_before_a_config_field_existed_counts_as_its_default(tmp_path, capsys):
    out = str(tmp_path / "runs")
    common = ["--algos", "maddpg", "--env-steps", "400", "--eval-episodes", "1", "--out", out, "--results-dir", "",
              "--seeds", "0"]
    learning.main(common)
    run_dir = os.path.join(out, run_dirs(out)[0])
    path = os.path.join(run_dir, "config.json")
    config = json.load(open(path))
    del config["RunConfig"]["torch_threads"]  # as runs of an earlier version were saved
    json.dump(config, open(path, "w"))
    capsys.readouterr()
    learning.main(common + ["--reuse"])
    assert f"maddpg seed 0: reusing {run_dir}" in capsys.readouterr().out
    config["MADDPGConfig"]["tau"] = 0.5  # a different value is another configuration
    json.dump(config, open(path, "w"))
    learning.main(common + ["--reuse"])
    assert "reusing" not in capsys.readouterr().out


def test_an_archive_carries_finished_runs_to_a_fresh_machine(tmp_path, capsys):
    import shutil
    import tarfile

    out, archive = str(tmp_path / "runs"), str(tmp_path / "runs.tar.gz")
    common = ["--algos", "maddpg", "--env-steps", "400", "--eval-episodes", "1", "--out", out, "--results-dir", "",
              "--seeds", "0", "--archive", archive]
    first = learning.main(common)
    with tarfile.open(archive) as tar:
        names = tar.getnames()
    assert sorted(os.path.basename(n) for n in names) == sorted(
        f for f in learning.RUN_FILES if os.path.exists(os.path.join(first["maddpg"]["runs"][0], f)))
    assert not any("checkpoints" in n or "tfevents" in n for n in names)
    shutil.rmtree(out)  # a fresh clone: only the committed archive is left
    capsys.readouterr()
    second = learning.main(common + ["--reuse"])
    printed = capsys.readouterr().out
    assert "1 runs unpacked" in printed and "maddpg seed 0: reusing" in printed
    assert second["maddpg"]["eval"] == first["maddpg"]["eval"]
    assert second["maddpg"]["last10"] == first["maddpg"]["last10"]
