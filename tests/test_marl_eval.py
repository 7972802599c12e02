"""marl-eval export (``python -m baselines marl-eval``): a real run's evaluations and a
robustness.json, against the run's own CSV and marl-eval's documented structure (the README's
"Data Structure for Raw Experiment data", and what its ``data_process_pipeline`` requires)."""

import csv
import json
import os

import numpy as np
import pytest

pytest.importorskip("stable_baselines3")

from baselines import marl_eval, robustness  # noqa: E402
from baselines.__main__ import main as cli  # noqa: E402


def train(tmp_path, capsys, seed):
    assert cli(["train", "--no-progress", "--algo", "mappo", "--algo-n-steps", "20", "--algo-hidden", "16,16",
                "--preset", "PAPER_R2", "--env-kwargs", '{"partition": "4x2", "max_cycles": 20}', "--n-envs", "2",
                "--total-timesteps", "160", "--eval-every", "80", "--eval-episodes", "3", "--eval-faults",
                "dead(leg_1)", "--seed", str(seed), "--runs-dir", str(tmp_path / "runs")]) == 0
    return capsys.readouterr().out.split("run: ")[1].split("\n")[0]


def test_run_directories_export_each_evaluation_episode(tmp_path, capsys):
    runs = [train(tmp_path, capsys, seed) for seed in (0, 1)]
    out = tmp_path / "marl_eval.json"
    assert cli(["marl-eval", *runs, "--out", str(out)]) == 0
    data = json.loads(out.read_text())
    tasks = data["faulty_ant"]
    assert set(tasks) == {"4x2_PAPER_R2", "4x2_PAPER_R2__dead(leg_1)"}
    for seed, run in zip((0, 1), runs):
        with open(os.path.join(run, "evaluations.csv"), newline="") as f:
            rows = [r for r in csv.DictReader(f) if r["condition"] == "dead(leg_1)"]
        exported = tasks["4x2_PAPER_R2__dead(leg_1)"]["mappo"][f"run_{seed}"]
        assert [k for k in exported if k.startswith("step_")] == [f"step_{i}" for i in range(len(rows))] and len(rows) >= 2
        for i, row in enumerate(rows):
            step = exported[f"step_{i}"]
            assert step["step_count"] == int(row["env_step"]) and len(step["episode_return"]) == 3
            assert np.mean(step["episode_return"]) == pytest.approx(float(row["mean_return"]))
            assert np.std(step["episode_return"]) == pytest.approx(float(row["std_return"]))
        assert exported["absolute_metrics"]["episode_return"] == exported[f"step_{len(rows) - 1}"]["episode_return"]
    marl_eval.check(data)


def test_a_robustness_file_exports_a_task_per_condition(tmp_path):
    import textwrap

    module = tmp_path / "zero.py"
    module.write_text(textwrap.dedent("""
        import numpy as np
        def act(observations):
            return {a: np.zeros((len(o), 2), dtype=np.float32) for a, o in observations.items()}
    """))
    result = robustness.run([f"{module}:act", f"{module}:act"], split="test", episodes=2,
                            env_cfg=robustness.env_config("4x2", "PAPER_R2", 10), out=str(tmp_path / "rob"),
                            log=lambda *_: None, labels=["zero, twice", "zero, twice"])
    data = marl_eval.export([str(tmp_path / "rob" / "robustness.json")], str(tmp_path / "m.json"))
    tasks = data["faulty_ant"]
    assert len(tasks) == 31 and "4x2_PAPER_R2__healthy" in tasks
    runs = tasks["4x2_PAPER_R2__dead(leg_1)"]["zero; twice"]  # commas, which marl-eval refuses, replaced
    assert set(runs) == {"run_0", "run_1"}
    condition = next(c for c in result["policies"][0]["conditions"] if c["name"] == "dead(leg_1)")
    assert runs["run_0"]["absolute_metrics"]["episode_return"] == condition["returns"]


@pytest.mark.parametrize("bad, match", [
    ({"e": {"t": {"a,b": {"run_0": {"absolute_metrics": {"r": [1.0]}}}}}}, "comma"),
    ({"e": {"t": {"a": {"run_0": {"step_0": {"step_count": 1, "r": [1.0]}}}}}}, "absolute_metrics"),
    ({"e": {"t": {"a": {"run_0": {"step_0": {"r": [1.0]}, "absolute_metrics": {"r": [1.0]}}}}}}, "step_count"),
    ({"e": {"t": {"a": {"run_0": {"absolute_metrics": {"r": []}}}}}}, "non-empty list"),
    ({"e": {"t": {"a": {"run_0": {"step_0": {"step_count": 0, "r": [1.0]}, "absolute_metrics": {"r": [1.0]}},
                        "run_1": {"absolute_metrics": {"r": [1.0]}}}}}}, "same steps"),
])
def test_the_structure_check_refuses_what_marl_eval_would(bad, match):
    with pytest.raises(ValueError, match=match):
        marl_eval.check(bad)


ARCHIVE = os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "benchmarks", "archives",
                       "experiments_maddpg_600k.tar.gz")


def _archived_evaluations(trial: str, condition: str) -> list[dict]:
    import io
    import tarfile

    with tarfile.open(ARCHIVE, "r:gz") as archive:
        data = archive.extractfile(f"trials/{trial}/evaluations.csv").read().decode()
    return [r for r in csv.DictReader(io.StringIO(data)) if r["condition"] == condition]


def test_an_experiment_archive_exports_an_arm_per_task_and_its_root_the_same(tmp_path, capsys):
    """The committed MADDPG malfunction archive (seed 0: healthy, both legs dead from the start, both
    dying at 400k from the healthy checkpoint), read back from the archive's own CSVs."""
    out = tmp_path / "experiment.json"
    assert cli(["marl-eval", ARCHIVE, "--out", str(out)]) == 0
    assert "1 environment(s), 9 task(s)" in capsys.readouterr().out
    tasks = json.loads(out.read_text())["faulty_ant"]
    arms = {  # task -> (trial directory, evaluation condition)
        "4x2_PAPER_R2__healthy": ("maddpg_4x2_PAPER_R2_healthy_s0_d8830dad", "current"),
        "4x2_PAPER_R2__healthy__dead(leg_1)": ("maddpg_4x2_PAPER_R2_healthy_s0_d8830dad", "dead(leg_1)"),
        "4x2_PAPER_R2__step=0:dead(leg_2)": ("maddpg_4x2_PAPER_R2_dead-leg_2_s0_6e646dc7", "current"),
        "4x2_PAPER_R2__step=400000:dead(leg_1) from healthy step_400000":
            ("maddpg_4x2_PAPER_R2_cont-dead-leg_1_s0_87aae52f", "current"),
    }
    for task, (trial, condition) in arms.items():
        rows = _archived_evaluations(trial, condition)
        run = tasks[task]["maddpg"]["run_0"]
        assert len(rows) >= 5 and [k for k in run if k.startswith("step_")] == [f"step_{i}" for i in range(len(rows))]
        for i, row in enumerate(rows):
            assert run[f"step_{i}"]["step_count"] == int(row["env_step"])
            # written before evaluations.csv had its per-episode column: each step's mean as one value
            assert "returns" not in row and run[f"step_{i}"]["episode_return"] == [float(row["mean_return"])]
    continued = tasks["4x2_PAPER_R2__step=400000:dead(leg_1) from healthy step_400000"]["maddpg"]["run_0"]
    assert continued["step_0"]["step_count"] > 400_000  # evaluated on the healthy run's grid after the fault
    marl_eval.check({"faulty_ant": tasks})

    import tarfile

    with tarfile.open(ARCHIVE, "r:gz") as archive:
        archive.extractall(tmp_path / "root", filter="data")
    assert marl_eval.export([str(tmp_path / "root")], str(tmp_path / "root.json")) == {"faulty_ant": tasks}


def test_a_trials_arm_names_its_faults_parent_and_repair():
    assert marl_eval.trial_arm({"faults": []}) == "healthy"
    assert marl_eval.trial_arm({"faults": ["step=0:dead(leg_1)", "step=0:weak(leg_2)"]}) == \
        "step=0:dead(leg_1)+step=0:weak(leg_2)"
    assert marl_eval.trial_arm({"faults": ["step=0:dead(leg_3)"], "parent": "p", "parent_checkpoint": "final",
                                "parent_faults": ["dead(leg_2)"], "repair": True}) == \
        "step=0:dead(leg_3) from dead(leg_2) final repaired"


def test_a_folder_that_is_neither_a_run_nor_an_experiment_is_refused(tmp_path):
    with pytest.raises(ValueError, match="neither a run directory .* nor an experiment root"):
        marl_eval.export([str(tmp_path)], str(tmp_path / "x.json"))
    (tmp_path / "trials").mkdir()
    with pytest.raises(ValueError, match="no finished trial"):
        marl_eval.export([str(tmp_path)], str(tmp_path / "x.json"))


def test_a_learning_benchmark_file_exports_each_seeds_final_evaluation():
    result = {"benchmark": "learning", "data": {
        "settings": {"env": "faulty_ant-v0", "partition": "8x1", "preset": "PAPER_R2", "env_steps": 200000,
                     "seeds": [3, 4]},
        "algos": {"happo": {"eval": [12.5, -1.0], "eval_mean": 5.75}}, "random": {"mean": 0.25, "episodes": 100}}}
    out = {}
    marl_eval.from_benchmark(result, out)
    assert out == {"faulty_ant": {"8x1_PAPER_R2": {
        "happo": {"run_3": {"step_0": {"step_count": 200000, "episode_return": [12.5]},
                            "absolute_metrics": {"episode_return": [12.5]}},
                  "run_4": {"step_0": {"step_count": 200000, "episode_return": [-1.0]},
                            "absolute_metrics": {"episode_return": [-1.0]}}},
        "random": {"run_0": {"step_0": {"step_count": 0, "episode_return": [0.25]},
                             "absolute_metrics": {"episode_return": [0.25]}}}}}}


def test_a_curves_file_exports_every_evaluation_and_names_shorter_runs():
    def run(seed, total, steps, returns):
        return {"algo": "maddpg", "seed": seed, "grid": {"total_steps": total}, "steps": steps, "returns": returns}

    result = {"benchmark": "healthy_curves", "data": {"settings": {"task": "mamujoco"}, "learners": {}, "runs": [
        run(0, 20, [10, 20], [1.0, 2.0]), run(1, 20, [10, 20], [3.0, 4.0]), run(0, 10, [5, 10], [7.0, 8.0])]}}
    out = {}
    marl_eval.from_benchmark(result, out)
    algos = out["faulty_ant"]["4x2_mamujoco"]
    assert set(algos) == {"maddpg", "maddpg@10"} and set(algos["maddpg"]) == {"run_0", "run_1"}
    assert algos["maddpg"]["run_1"] == {"step_0": {"step_count": 10, "episode_return": [3.0]},
                                        "step_1": {"step_count": 20, "episode_return": [4.0]},
                                        "absolute_metrics": {"episode_return": [4.0]}}
    assert algos["maddpg@10"]["run_0"]["step_1"] == {"step_count": 10, "episode_return": [8.0]}
    marl_eval.check(out)
    with pytest.raises(ValueError, match="holds no learning result"):
        marl_eval.from_benchmark({"benchmark": "soccer_study", "data": {"runs": {"a": 1}, "learners": {}}}, {})


def test_the_committed_exports_are_what_the_committed_results_give(tmp_path):
    """``benchmarks/marl_eval_exports.py`` run again gives the committed files: a result that changed
    without its export fails here."""
    import importlib.util

    repo = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    spec = importlib.util.spec_from_file_location("marl_eval_exports",
                                                  os.path.join(repo, "benchmarks", "marl_eval_exports.py"))
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    written = module.export_all(str(tmp_path))
    assert set(written) == set(module.SOURCES)
    for name, path in written.items():
        with open(os.path.join(module.OUT_DIR, f"{name}.json")) as f:
            committed = json.load(f)
        with open(path) as f:
            assert json.load(f) == committed, f"benchmarks/results/marl_eval/{name}.json is stale: " \
                                              "run python benchmarks/marl_eval_exports.py"
        marl_eval.check(committed)
