"""Report 001's experiments on MuJoCo Warp (``experiment ... --backend warp --device ...``): budgets
in whole rollouts of a device's copies, trial identities that name what trains them, Ray's GPU
reservations, and one experiment end to end through the command line on Warp's CPU kernels (a few
copies), whose continuations start from the healthy run's checkpoint at the fault step."""

import csv
import json
import os
import subprocess
import sys
import tarfile

import numpy as np
import pytest

from baselines import experiment as E

pytest.importorskip("ray", reason="the experiments extra (ray[tune]) is not installed")
pytest.importorskip("rliable", reason="the experiments extra (rliable) is not installed")

pytestmark = pytest.mark.xdist_group("warp")  # Warp's kernels compile once per machine, in one worker

#: a tiny device budget: 2 copies updating every 20 steps (40 env steps a rollout)
TINY = dict(backend="warp", copies=2, rollout_steps=20)


# -- budgets, trials, plans --------------------------------------------------------------------------
def test_a_device_budget_counts_in_rollouts_of_its_copies():
    b = E.Budget.scaled(3 * 819_200, backend="warp", copies=4096)
    assert b.unit == 4096 * E.DEVICE_ROLLOUT == 819_200
    assert (b.steps, b.fault_steps, b.transfer_steps) == (2_457_600, (819_200, 1_638_400), 819_200)
    assert E.Budget.scaled(1000, backend="warp", copies=2, rollout_steps=20).steps == 960  # thirds of 320: 8 rollouts
    with pytest.raises(ValueError, match=r"multiple of 819200 env steps \(one rollout: 200 steps of the 4096 copies\)"):
        E.Budget("p", 4_500_000, (1_500_000, 3_000_000), 1_500_000, backend="warp", copies=4096)
    # 2,500 copies of 200 steps: report 001's paper budget in whole rollouts
    paper = E.BUDGETS["paper"]
    assert E.Budget(**{**paper.__dict__, "backend": "warp", "copies": 2500}).unit == 500_000
    with pytest.raises(ValueError, match="eval_every must be a multiple of 40"):
        E.Budget("t", 400, (200,), 200, eval_every=100, **TINY)
    with pytest.raises(ValueError, match="Unknown backend 'jax'; valid: mujoco, warp"):
        E.Budget("t", 1200, (400,), 400, backend="jax")
    with pytest.raises(ValueError, match="copies and rollout_steps are the warp backend's"):
        E.Budget("t", 1200, (400,), 400, copies=8)
    with pytest.raises(ValueError, match="copies must be at most 65536"):
        E.check_setup("warp", 65537, 0)
    with pytest.raises(ValueError, match="at least 360"):
        E.Budget.scaled(200, backend="warp", copies=3, rollout_steps=40)
    # a plan written before the fields existed reads back as the C budget it was
    old = {k: v for k, v in E.BUDGETS["cpu"].__dict__.items() if k not in ("backend", "copies", "rollout_steps")}
    assert E.Budget(**old) == E.BUDGETS["cpu"] and E.BUDGETS["cpu"].setup == {}


def test_trial_ids_name_the_backend_copies_and_rollout_and_c_ids_stay_as_committed():
    # C trials keep the ids they were run under: a committed archive's, and two of the cpu archive's
    with tarfile.open(os.path.join(os.path.dirname(__file__), "..", "benchmarks", "archives",
                                   "experiments_maddpg_600k.tar.gz")) as archive:
        plan = json.load(archive.extractfile("malfunction/plan.json"))
    assert len(plan["trials"]) == 5 and all(E.Trial.from_dict(t).id == tid for tid, t in plan["trials"].items())
    healthy = E.Trial("happo", 0, 60_000, checkpoint_every=20_000)
    assert healthy.id == "happo_4x2_PAPER_R2_healthy_s0_e613f421"
    assert E.Trial("happo", 0, 40_000, faults=("step=20000:dead(leg_1)",), parent=healthy.id,
                   parent_checkpoint="step_20000", checkpoint_every=20_000).id == "happo_4x2_PAPER_R2_cont-dead-leg_1_s0_80d58d6b"
    c = E.Trial("happo", 0, 1200)
    on = E.Trial("happo", 0, 1200, **TINY)
    assert "_warp_" in on.id and "_warp_" not in c.id
    ids = {c.id, on.id, E.Trial("happo", 0, 1200, backend="warp", copies=4, rollout_steps=20).id,
           E.Trial("happo", 0, 1200, backend="warp", copies=2, rollout_steps=0).id}
    assert len(ids) == 4
    assert on.learner_config().n_steps == 20 and c.learner_config().n_steps == E.DEVICE_ROLLOUT
    assert E.Trial("mappo", 0, 1200, backend="warp", copies=2).learner_config() == E.learner_config("mappo")
    assert on.label.endswith("seed 0 on warp (2 copies)")
    with pytest.raises(ValueError, match="--backend warp trains mappo, happo, hatrpo, not maddpg"):
        E.Trial("maddpg", 0, 1200, backend="warp", copies=2)
    with pytest.raises(ValueError, match="copies must be an integer >= 1"):
        E.Trial.from_dict({"algo": "happo", "seed": 0, "steps": 1200, "backend": "warp", "copies": 0})


def test_a_device_plan_puts_every_trial_on_the_device_at_its_rollouts():
    b = E.Budget("t", 600, (400,), 200, 2, eval_every=200, **TINY)
    trials, plans = E.experiment_plan(list(E.EXPERIMENTS), b, ["happo"], [0])
    assert all((t.backend, t.copies, t.rollout_steps) == ("warp", 2, 20) for t in trials.values())
    assert all(t.checkpoint_every % b.unit == 0 and t.eval_every == 200 for t in trials.values())
    healthy = plans["malfunction"]["parts"][0]["trial"]
    assert all(healthy in p["trials"] for p in plans.values())  # shared between the experiments, as on C
    with pytest.raises(ValueError, match="not maac"):
        E.plan("rewards", b, ["maac"], [0])


def test_device_trials_reserve_a_gpu_on_cuda_only():
    on, c = E.Trial("happo", 0, 1200, **TINY), E.Trial("happo", 0, 1200)
    assert E.trial_resources(on, "cuda", 0.25) == {"cpu": 1, "gpu": 0.25}
    assert E.trial_resources(on, "cuda:1", 1.0) == {"cpu": 1, "gpu": 1.0}
    assert E.trial_resources(on, "cpu", 1.0) == {"cpu": 1}
    assert E.trial_resources(c, "cuda", 1.0) == {"cpu": 1}


def test_the_device_learners_are_the_device_runners():
    from baselines.common.device_runner import DEVICE_LEARNERS

    assert E.DEVICE_ALGOS == DEVICE_LEARNERS
    from baselines.common.config import MAX_DEVICE_COPIES
    from pz_faultyrobots.batched import MAX_COPIES

    assert MAX_DEVICE_COPIES == MAX_COPIES


SMALL = ["--copies", "2", "--rollout-steps", "20", "--steps", "600"]


def test_a_device_trial_trains_its_copies_and_rollout_on_the_device_it_is_given(tmp_path, monkeypatch):
    """What ``train_trial`` hands the device runner (stopped there): the warp backend, the
    trial's copies, its rollout as the learner's ``n_steps``, the device; and what a Ray trial
    hands ``train_trial``: the device of the command."""
    from baselines.common import device_runner

    seen = {}

    def train_on_device(algo, module, config, env, run):
        seen.update(algo=algo, config=config, env=env, run=run)
        raise KeyboardInterrupt  # stop before any training

    monkeypatch.setattr(device_runner, "train_on_device", train_on_device)
    trial = E.Trial("hatrpo", 3, 1200, checkpoint_every=400, backend="warp", copies=3, rollout_steps=40)
    with pytest.raises(KeyboardInterrupt):
        E.train_trial(trial, str(tmp_path), device="auto")  # (a device this machine has: RunConfig checks it)
    assert seen["algo"] == "hatrpo" and seen["config"].n_steps == 40
    assert (seen["env"].backend, seen["env"].n_envs, seen["env"].preset) == ("warp", 3, "PAPER_R2")
    assert (seen["run"].device, seen["run"].seed, seen["run"].total_timesteps, seen["run"].checkpoint_every) == \
        ("auto", 3, 1200, 400)
    with pytest.raises(KeyboardInterrupt):
        E.train_trial(E.Trial("happo", 0, 1200, backend="warp", copies=2), str(tmp_path), device="cpu")
    assert seen["run"].device == "cpu" and seen["env"].n_envs == 2 and seen["config"].n_steps == E.DEVICE_ROLLOUT
    from baselines.common import off_runner

    monkeypatch.setattr(off_runner, "train_off_policy",
                        lambda base, module, config, env, run: train_on_device(base, module, config, env, run))
    with pytest.raises(KeyboardInterrupt):  # a C trial trains on the CPU whatever the command's device
        E.train_trial(E.Trial("happo", 1, 1200), str(tmp_path), device="auto")
    assert (seen["run"].device, seen["env"].backend, seen["env"].n_envs) == ("cpu", "mujoco", E.N_ENVS)

    import ray.tune

    given = []
    monkeypatch.setattr(E, "train_trial", lambda trial, root, faults, device="cpu": given.append(device) or
                        {"evaluation": {"end": {"returns": [1.0]}}, "wall_s": 1.0, "train_wall_s": 1.0})
    monkeypatch.setattr(ray.tune, "report", lambda metrics: None)
    E._tune_trial({"trial": trial.to_dict(), "root": str(tmp_path), "device": "cuda:1"})
    assert given == ["cuda:1"]


def test_ray_reserves_gpus_for_device_trials_and_hands_them_the_device(tmp_path, monkeypatch):
    """``run_trials`` on ``cuda``: one Tuner whose trials each reserve their resources (a GPU share
    for a device trial, one CPU for a C trial) and get the command's device (Tuner stubbed)."""
    import ray
    from ray import tune

    tuners = []

    class Tuner:
        def __init__(self, trainable, tune_config=None, **kwargs):
            tuners.append((trainable, tune_config))

        def fit(self):
            pass

    monkeypatch.setattr(tune, "Tuner", Tuner)
    monkeypatch.setattr(ray, "is_initialized", lambda: True)
    on, c = E.Trial("happo", 0, 1200, backend="warp", copies=2), E.Trial("mqf", 0, 1200)
    E.run_trials({on.id: on, c.id: c}, str(tmp_path), jobs=1, device="cuda", gpus_per_trial=0.5)
    (trainable, config), = tuners
    assert config.num_samples == 2 and config.max_concurrent_trials == 1
    given = [config.search_alg.suggest(k) for k in "ab"]
    assert [g["device"] for g in given] == ["cuda", "cuda"] and {g["trial"]["algo"] for g in given} == {"happo", "mqf"}
    bundles = {g["trial"]["algo"]: trainable._resources(g).bundles for g in given}
    assert bundles == {"happo": [{"CPU": 1, "GPU": 0.5}], "mqf": [{"CPU": 1}]}
    assert config.search_alg.suggest("c") == "FINISHED"


def test_a_plan_written_before_the_backend_fields_keeps_its_seeds(tmp_path, monkeypatch):
    """An earlier ``plan.json`` without ``backend``, ``copies``, ``rollout_steps`` is the same
    budget: its learners and seeds stay in the plan."""
    monkeypatch.setattr(E, "run_trials", lambda trials, *a, **k: {})
    budget = E.Budget.scaled(1200)
    E.run_experiments(["rewards"], budget, ["happo"], [0], str(tmp_path))
    path = tmp_path / "rewards" / "plan.json"
    plan = json.loads(path.read_text())
    for key in ("backend", "copies", "rollout_steps"):
        del plan["budget"][key]
    path.write_text(json.dumps(plan))
    E.run_experiments(["rewards"], budget, ["happo"], [1], str(tmp_path))
    assert json.loads(path.read_text())["seeds"] == [0, 1]
    device = E.Budget.scaled(1200, backend="warp", copies=2, rollout_steps=20)
    E.run_experiments(["rewards"], device, ["happo"], [2], str(tmp_path))  # another budget: a plan of its own
    assert json.loads(path.read_text())["seeds"] == [2]


@pytest.mark.parametrize("options, says", [
    (["--algos", "maddpg", *SMALL], "--backend warp trains mappo, happo, hatrpo; leave out maddpg"),
    (["--copies", "0"], "--backend warp: copies must be an integer >= 1"),
    (["--gpus-per-trial", "0", *SMALL], "--gpus-per-trial must be above 0"),
    (["--device", "tpu", *SMALL], "Unknown --device 'tpu'; valid: cpu, cuda, cuda:N, auto"),
    (["--budget", "paper"], "budget paper on --backend warp: steps must be a positive multiple of 819200"),
    (["--steps", "1200"], "budget: steps must be at least 2457600"),
    (["--eval-every", "100", *SMALL], "--eval-every: eval_every must be a multiple of 40 env steps (one rollout"),
])
def test_device_experiment_mistakes_are_one_line(options, says, tmp_path, capsys):
    from baselines.__main__ import main

    assert main(["experiment", "malfunction", "--backend", "warp", "--device", "cpu", "--algos", "happo",
                 "--root", str(tmp_path), "--no-report", *options]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and says in err[0], err


def test_device_options_without_the_warp_backend_are_refused(tmp_path, capsys):
    from baselines.__main__ import main

    assert main(["experiment", "malfunction", "--copies", "8", "--root", str(tmp_path)]) == 2
    assert "--copies: --backend warp's options" in capsys.readouterr().err
    assert main(["experiment", "malfunction", "--device", "cuda", "--gpus-per-trial", "0.5", "--root", str(tmp_path)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--device, --gpus-per-trial: --backend warp's options" in err[0]


# -- end to end: the command line, Ray, Warp's CPU kernels ------------------------------------------------
@pytest.fixture(scope="module")
def device_run(tmp_path_factory):
    """``experiment sensors --backend warp --device cpu``: HAPPO, 3 copies, a rollout of 10
    steps, T = 450 (an episode of 100 steps per copy), the sensor faults from env step 300,
    evaluations every 150 (the cpu budget's 10 episodes)."""
    root = tmp_path_factory.mktemp("device_experiments")
    command = [sys.executable, "-m", "baselines", "experiment", "sensors", "--algos", "happo", "--seeds", "0",
               "--backend", "warp", "--device", "cpu", "--copies", "3", "--rollout-steps", "10", "--steps", "450",
               "--fault-steps", "300", "--transfer-steps", "150", "--eval-every", "150",
               "--root", str(root), "--jobs", "1", "--archive", str(root / "archive.tar.gz")]
    done = subprocess.run(command, cwd=root, env={**os.environ, "OMP_NUM_THREADS": "1"}, text=True,
                          capture_output=True, timeout=600)
    assert done.returncode == 0, done.stdout + done.stderr
    plan = json.load(open(root / "sensors" / "plan.json"))
    trials = {tid: E.Trial.from_dict(t) for tid, t in plan["trials"].items()}
    healthy = next(t for t in trials.values() if not t.parent)
    return root, plan, trials, healthy, done.stdout


def _evaluations(root, trial):
    with open(os.path.join(E.trial_dir(str(root), trial.id), "evaluations.csv")) as f:
        return {(int(r["env_step"]), r["condition"]): float(r["mean_return"]) for r in csv.DictReader(f)}


def test_a_device_experiment_trains_every_trial_on_the_device(device_run):
    root, plan, trials, healthy, out = device_run
    assert "3 trials" in out and len(trials) == 3
    assert plan["budget"]["backend"] == "warp" and (plan["budget"]["copies"], plan["budget"]["rollout_steps"]) == (3, 10)
    for trial in trials.values():
        run = E.trial_dir(str(root), trial.id)
        assert trial.id.split("_")[-2] == "warp" and E.is_done(str(root), trial.id)
        assert "backend: MuJoCo Warp on cpu (3 copies; evaluations on C MuJoCo)" in open(os.path.join(run, "summary.txt")).read()
        config = json.load(open(os.path.join(run, "config.json")))
        assert config["HAPPOConfig"]["n_steps"] == 10 and config["n_copies"] == 3
        assert config["EnvConfig"]["backend"] == "warp" and config["RunConfig"]["device"] == "cpu"
    # the healthy run: 450 env steps of 3 copies, 15 updates of 30; evaluated at 150, 300, 450 under each condition
    summary = open(os.path.join(E.trial_dir(str(root), healthy.id), "summary.txt")).read()
    assert "env steps: 450" in summary and "gradient updates: 15" in summary
    h = _evaluations(root, healthy)
    assert {s for s, _ in h} == {150, 300, 450} and len(h) == 3 * (1 + len(E.HEALTHY_EVAL_FAULTS))


def test_a_device_continuation_starts_from_the_healthy_checkpoint_at_the_fault(device_run):
    root, plan, trials, healthy, out = device_run
    for part in plan["parts"]:
        trial = trials[part["trial"]]
        if not trial.parent:
            continue
        run = E.trial_dir(str(root), trial.id)
        config = json.load(open(os.path.join(run, "config.json")))
        assert config["resumed_from"].endswith(f"{healthy.id}/checkpoints/step_300.zip")
        assert config["resumed_counters"]["env_step"] == 300
        with open(os.path.join(run, "trainer_faults.csv")) as f:
            fired = list(csv.DictReader(f))
        assert len(fired) == 1 and fired[0]["env_step"] == "300"
        assert fired[0]["fault"].startswith(f"step=300:{part['arm']}(leg_1")
        summary = open(os.path.join(run, "summary.txt")).read()
        assert f"trainer faults fired: step=300:{part['arm']}(leg_1" in summary and "(env step 300, " in summary
        assert "gradient updates: 15" in summary  # 10 before the checkpoint, 5 after
        assert {s for s, _ in _evaluations(root, trial)} == {450}  # matched: the healthy run's last step
    # the healthy run's evaluation at 300 with the sensors dark is the continuation's "after":
    # the same policy (the checkpoint at 300) under the same fault, by another code path
    dark = next(trials[p["trial"]] for p in plan["parts"] if p["arm"] == "sensor_dropout")
    record = json.load(open(os.path.join(E.trial_dir(str(root), dark.id), "trial.json")))
    assert record["evaluation"]["after"]["faults"] == ["sensor_dropout(leg_1)"]
    h = _evaluations(root, healthy)
    assert h[(300, "sensor_dropout(leg_1)")] == pytest.approx(np.mean(record["evaluation"]["after"]["returns"]),
                                                               rel=1e-6)
    assert h[(300, "current")] == pytest.approx(np.mean(record["evaluation"]["before"]["returns"]), rel=1e-6)
    assert h[(300, "sensor_dropout(leg_1)")] != h[(300, "current")]


def test_a_device_experiment_reports_and_archives_what_trained_it(device_run):
    root, plan, trials, healthy, out = device_run
    report = open(root / "sensors" / "report.md").read()
    assert ("Trained on MuJoCo Warp: 3 copies per trial, the learner updating every 10 steps of the copies (30 env "
            "steps); evaluations on C MuJoCo.") in report
    with tarfile.open(root / "archive.tar.gz") as archive:
        names = archive.getnames()
    assert all(f"trials/{tid}/trial.json" in names for tid in trials)
