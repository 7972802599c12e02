"""Report 001's experiments: the grids, the metrics, the rollouts, and a run end to end on local
Ray (interrupted and resumed), with its report."""

import json
import os
import shutil
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

from baselines import experiment as E
from baselines import report as R

ray = pytest.importorskip("ray", reason="the experiments extra (ray[tune]) is not installed")
pytest.importorskip("rliable", reason="the experiments extra (rliable) is not installed")

CPU = E.BUDGETS["cpu"]


# -- grids -------------------------------------------------------------------------------------
def test_malfunction_grid_expands_to_its_trials():
    plan = E.plan("malfunction", CPU, ["happo", "maddpg"], [0, 1])
    # per (algo, seed): healthy, 2 legs x 2 fault times, 2 legs from the start
    assert len(plan["trials"]) == 2 * 2 * 7 == len(plan["parts"])
    healthy = {(p["algo"], p["seed"]): p["trial"] for p in plan["parts"] if p["arm"] == "healthy"}
    broken = [p for p in plan["parts"] if p["arm"] == "malfunction"]
    assert len(broken) == 2 * 2 * 2 * 2
    for part in broken:
        t = plan["trials"][part["trial"]]
        n = part["fault_step"]
        assert n in (20_000, 40_000) and part["leg"] in ("leg_1", "leg_2")
        assert t.parent == healthy[(part["algo"], part["seed"])] and t.parent_checkpoint == f"step_{n}"
        assert t.steps == 60_000 - n and t.faults == (f"step={n}:dead({part['leg']})",)
    start = [plan["trials"][p["trial"]] for p in plan["parts"] if p["arm"] == "from_start"]
    assert all(t.steps == 60_000 and not t.parent and t.faults[0].startswith("step=0:dead(") for t in start)
    # the healthy run checkpoints where the faulty runs start
    assert all(plan["trials"][h].checkpoint_every == 20_000 for h in healthy.values())


def test_experiments_share_their_common_trials():
    trials, plans = E.experiment_plan(list(E.EXPERIMENTS), CPU, ["mqf"], [3])
    healthy = plans["malfunction"]["parts"][0]["trial"]
    for name in E.EXPERIMENTS:  # the healthy 4x2 R2 run is in every experiment
        assert healthy in plans[name]["trials"], name
    # transfer continues the malfunction runs with the fault at the last N
    last = [p["trial"] for p in plans["malfunction"]["parts"] if p.get("fault_step") == 40_000]
    parents = {trials[p["trial"]].parent for p in plans["transfer"]["parts"] if p["arm"] == "from_malfunction"}
    assert parents == set(last)
    # healthy 1, malfunction 4, from the start 2, R1 1, 2x4 and 8x1 2, sensors 2, transfer 3 arms x 2 legs
    assert len(trials) == 1 + 4 + 2 + 1 + 2 + 2 + 6
    order = E.waves(trials)
    assert [len(w) for w in order] == [1 + 2 + 1 + 2 + 2, 4 + 2 + 2, 2]
    assert all(trials[t.parent].id in {u.id for w in order[:k] for u in w}
               for k, w in enumerate(order) for t in w if t.parent)


def test_transfer_arms_repair_the_first_leg_and_kill_the_adjacent_one():
    plan = E.plan("transfer", CPU, ["ppo"], [0])
    arms = {(p["arm"], p["leg"]): plan["trials"][p["trial"]] for p in plan["parts"]}
    assert set(arms) == {(a, leg) for a in ("from_malfunction", "from_healthy", "scratch") for leg in ("leg_4", "leg_3")}
    first = arms[("from_malfunction", "leg_4")]
    assert first.repair and plan["trials"][first.parent].faults == ("step=40000:dead(leg_1)",)
    assert arms[("from_malfunction", "leg_3")].faults == ("step=0:dead(leg_3)",)
    assert all(t.steps == CPU.transfer_steps for t in arms.values())
    assert not arms[("scratch", "leg_4")].parent and arms[("from_healthy", "leg_4")].parent_checkpoint == "final"


def test_trial_ids_change_with_what_is_trained():
    a = E.Trial("happo", 0, 1200)
    assert a.id == E.Trial("happo", 0, 1200).id
    assert len({a.id, E.Trial("happo", 1, 1200).id, E.Trial("happo", 0, 1600).id,
                E.Trial("happo", 0, 1200, faults=("step=0:dead(leg_1)",)).id}) == 4


def test_budgets_validate_and_scale():
    assert E.Budget.scaled(60_000) == E.Budget("custom", 60_000, (20_000, 40_000), 20_000)
    assert E.Budget.scaled(50_000).steps == 50_400  # whole episodes of the copies
    with pytest.raises(ValueError, match="at least 1200"):
        E.Budget.scaled(1000)
    with pytest.raises(ValueError, match="multiple of 400"):
        E.Budget("x", 1000, (400,), 400)
    with pytest.raises(ValueError, match="below steps"):
        E.Budget("x", 800, (800,), 400)
    with pytest.raises(ValueError, match="Unknown experiment"):
        E.plan("malfuction", CPU, ["ppo"], [0])
    with pytest.raises(ValueError, match="Unknown algo"):
        E.plan("rewards", CPU, ["dqn"], [0])
    paper = E.BUDGETS["paper"]
    assert max(paper.fault_steps) == 3_000_000  # 30,000 episodes of 100 steps, as report 001


# -- metrics against hand-made curves --------------------------------------------------------------
def test_fault_metrics_on_a_hand_made_curve():
    before = [0.0] * 10 + [10.0] * 8
    after = [2.0] * 6 + [8.0, 9.0, 10.0, 10.0, 10.0, 10.0]
    m = R.fault_metrics(before, after, window=4, fraction=0.9)
    assert m["pre"] == 10.0 and m["first"] == 2.0 and m["drop"] == 8.0 and m["final"] == 10.0
    # rolling means of 4 after the fault: 2, 2, 2.0+... the first >= 9: [9, 10, 10, 10] ends at episode 10
    assert m["recovery"] == 10
    assert m["final_ratio"] == 1.0
    never = R.fault_metrics(before, [1.0] * 12, window=4)
    assert never["recovery"] is None and never["final_ratio"] == 0.1
    bad = R.fault_metrics([-1.0] * 4, [0.0] * 4, window=4)
    assert bad["recovery"] is None and not bad["recovery_defined"] and bad["final_ratio"] is None
    with pytest.raises(ValueError, match="at least 4 episodes"):
        R.fault_metrics([1.0] * 3, [1.0] * 4, window=4)


def test_the_claim_summary_counts_each_claims_verdicts_over_learners():
    statement, question = "report 001's statement", "report 001's open question"
    rows = [["malfunction", "front-left worse than hind leg (happo)", statement, "0.002", "supported"],
            ["malfunction", "front-left worse than hind leg (mqf)", statement, "0.4", "undecided at this budget"],
            ["malfunction", "front-left worse than hind leg (hatrpo)", statement, "0.004", "supported"],
            ["malfunction", "later fault adapts better (happo, leg_1)", question, "0.01", "contradicted"],
            ["malfunction", "later fault adapts better (mqf, leg_1)", question, "n/a", "too few seeds to decide (n = 5)"],
            ["rewards", "R2 moves farther than R1 (maddpg)", statement, "0.01", "supported"]]
    lines = R.claim_summary(rows).splitlines()
    assert lines == [
        "- malfunction, **front-left worse than hind leg** (report 001's statement): supported in 2 of 3 "
        "(happo; hatrpo), undecided at this budget in 1 of 3 (mqf).",
        "- malfunction, **later fault adapts better** (report 001's open question): contradicted in 1 of 2 "
        "(happo, leg_1), too few seeds in 1 of 2 (mqf, leg_1).",
        "- rewards, **R2 moves farther than R1** (report 001's statement): supported in 1 of 1 (maddpg)."]


def test_fault_metrics_can_stop_a_span_after_the_fault():
    # episodes of 10 env steps; the fault at step 50; returns 10 before, 2 right after, then 8, then 20
    class Exp:
        @staticmethod
        def history(tid):
            steps = np.arange(10, 160, 10)
            return steps, np.array([10.0] * 5 + [2.0] * 2 + [8.0] * 4 + [20.0] * 4)

    whole = R._fault_metrics_by_seed(Exp, {0: "t"}, 50, window=2)[0]
    assert whole["pre"] == 10.0 and whole["final"] == 20.0 and whole["final_ratio"] == 2.0
    # 60 env steps after the fault: episodes ending at 60..110, the last two of them returned 8
    part = R._fault_metrics_by_seed(Exp, {0: "t"}, 50, window=2, span=60)[0]
    assert part["final"] == 8.0 and part["final_ratio"] == 0.8 and part["episodes_after"] == 6
    assert R._fault_metrics_by_seed(Exp, {0: "t"}, 50, window=2, span=10) == {}  # 1 episode < window


def test_threshold_and_jumpstart_on_hand_made_curves():
    curve = [0, 0, 0, 4, 4, 4, 4, 8]
    assert R.episodes_to_threshold(curve, 3.0, window=2) == 5  # mean(4, 4) at episodes 4-5
    assert R.episodes_to_threshold(curve, 4.0, window=3) == 6
    assert R.episodes_to_threshold(curve, 9.0, window=2) is None
    assert R.jumpstart([5, 7, 100], [1, 3, -100], window=2) == 4.0


def test_statistics_are_rliables():
    from rliable import metrics

    rng = np.random.default_rng(0)
    for n in (4, 5, 7, 10):
        x = rng.normal(size=n)
        assert R.iqm(x) == pytest.approx(metrics.aggregate_iqm(x.reshape(-1, 1)))
    point, low, high = R.iqm_ci([1.0, 2.0, 3.0, 4.0, 100.0], reps=500)
    assert point == pytest.approx(3.0) and low <= point <= high < 100


def test_intervals_are_reproducible_and_leave_the_global_generator_alone():
    # rliable resamples with NumPy's global generator: the seeded statistics must not depend on it
    x, y = [3.0, 5.0, 4.0, 6.0, 7.0], [2.0, 4.0, 5.0, 1.0, 3.0]
    np.random.seed(1)
    first = (R.iqm_ci(x, reps=300), R.curve_band(np.array([x, y]).T, reps=300))
    after = np.random.random()
    np.random.seed(2)
    second = (R.iqm_ci(x, reps=300), R.curve_band(np.array([x, y]).T, reps=300))
    assert first[0] == second[0]
    assert all(np.array_equal(a, b) for a, b in zip(first[1], second[1]))
    np.random.seed(1)
    assert np.random.random() == after  # the caller's stream goes on as if no bootstrap ran
    assert R.iqm_ci(x, reps=300, seed=1) != first[0]  # and the seed does choose the draws


# -- end to end on local Ray -----------------------------------------------------------------------
def _cli(*args, cwd):
    env = {**os.environ, "OMP_NUM_THREADS": "1", "RAY_DEDUP_LOGS": "0"}
    return subprocess.Popen([sys.executable, "-m", "baselines", *args], cwd=cwd, env=env, text=True,
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, start_new_session=True)


@pytest.fixture(scope="module")
def sensors_run(tmp_path_factory):
    """``experiment sensors`` for MAPPO, one seed, T = 1200: the healthy run, then two runs that
    continue its checkpoint at 800 with a sensor fault — killed once, then run again."""
    root = tmp_path_factory.mktemp("experiments")
    args = ("experiment", "sensors", "--algos", "mappo", "--seeds", "0", "--steps", "1200", "--root", str(root),
            "--jobs", "1", "--no-report")
    first = _cli(*args, cwd=root)
    healthy = None
    deadline = time.time() + 240
    while time.time() < deadline and first.poll() is None:  # kill it once the healthy trial is done
        done = [d for d in os.listdir(root / "trials")] if (root / "trials").exists() else []
        healthy = next((d for d in done if "healthy" in d and (root / "trials" / d / "trial.json").exists()), None)
        if healthy:
            os.killpg(first.pid, signal.SIGKILL)
            break
        time.sleep(0.2)
    first.wait()
    assert healthy, first.stdout.read()
    stamp = os.stat(root / "trials" / healthy / "trial.json").st_mtime_ns
    second = _cli(*args[:-1], "--archive", str(root / "archive.tar.gz"), cwd=root)  # now with the report
    out, _ = second.communicate(timeout=400)
    assert second.returncode == 0, out
    return root, healthy, stamp, out


def test_an_interrupted_experiment_resumes_without_redoing_finished_trials(sensors_run):
    root, healthy, stamp, out = sensors_run
    assert "3 trials" in out and "1 done, 2 to run" in out
    assert os.stat(root / "trials" / healthy / "trial.json").st_mtime_ns == stamp
    results = {}
    for name in os.listdir(root / "trials"):
        if (root / "trials" / name / "trial.json").exists():
            results[name] = json.loads((root / "trials" / name / "trial.json").read_text())
    assert len(results) == 3
    for name, result in results.items():
        if name == healthy:
            continue
        assert result["end_faults"][0].startswith(("sensor_noise(leg_1", "sensor_dropout(leg_1"))
        # continued from the healthy run at env step 800: its history is the healthy run's first 800
        # env steps (8 episodes: 2 of each of the 4 copies), then its own 400 (4 episodes)
        steps, returns = R.history(str(root), str(root / "trials" / name))
        assert len(steps) == 12 and np.all(np.diff(steps) >= 0) and steps[-1] == 1200
        hs, hr = R.history(str(root), str(root / "trials" / healthy))
        np.testing.assert_array_equal(returns[:8], hr[:8])
        assert not np.array_equal(returns[8:], hr[8:])  # its own episodes, under the sensor fault
        assert set(result["evaluation"]) == {"end", "before", "after"}
        # a finished faulty trial keeps only its final checkpoint; the healthy run keeps its fault times'
        assert os.listdir(root / "trials" / name / "checkpoints") == ["final.zip"]
        assert result["evaluation"]["before"]["faults"] == [] and result["evaluation"]["after"]["faults"]
    assert {"step_400.zip", "step_800.zip", "final.zip"} <= set(os.listdir(root / "trials" / healthy / "checkpoints"))
    assert "ETA" in out and "finished mappo 4x2 PAPER_R2 sensor_noise" in out
    import tarfile

    with tarfile.open(root / "archive.tar.gz") as tar:  # rewritten after each trial: all three are in it
        assert {n.split("/")[1] for n in tar.getnames() if n.endswith("trial.json")} == set(results)


def test_rollouts_measure_distance_and_applied_control(sensors_run):
    """Return under PAPER_R2 is 20 × distance + 10 (forward reward x-velocity over dt = 0.05 s,
    healthy reward 0.1 × 100 steps); the applied control cost is 0.5 Σ clip(action)² over the live
    motors, computed here by hand from the policy's actions."""
    import pz_faultyrobots
    from baselines.policies import load_policy

    root, healthy, _, _ = sensors_run
    checkpoint = str(root / "trials" / healthy / "checkpoints" / "final.zip")
    for faults, dead in (([], []), (["dead(leg_1)"], [0])):
        out = E.rollouts(checkpoint, "PAPER_R2", "4x2", faults, episodes=2, seed=5)
        np.testing.assert_allclose(out["returns"], 20 * np.array(out["distances"]) + 10, rtol=1e-4, atol=1e-3)
        policy, _ = load_policy(checkpoint)
        env = pz_faultyrobots.make("faulty_ant-v0", partition="4x2", **{**E_PAPER_R2(), "faults": faults})
        obs, _ = env.reset(seed=5)
        cost = 0.0
        with policy.evaluation(5):
            while env.agents:
                actions, _ = policy.predict(np.stack([obs[a] for a in env.possible_agents]), deterministic=True)
                applied = np.clip(actions, -1, 1)
                applied[dead] = 0.0
                cost += 0.5 * float((applied ** 2).sum())
                obs, _, _, _, _ = env.step({a: actions[i] for i, a in enumerate(env.possible_agents)})
        assert out["ctrl_costs"][0] == pytest.approx(cost, rel=1e-4)
        assert len(out["paths"]) == 1 and len(out["paths"][0]) == 101


def E_PAPER_R2():
    from pz_faultyrobots.faulty_ant_v0 import PAPER_R2

    return dict(PAPER_R2)


def test_the_report_renders(sensors_run):
    root, _, _, out = sensors_run
    report = (root / "sensors" / "report.md").read_text()
    assert "## Sensors" in report and "| mappo | sensor_noise(leg_1) |" in report
    assert "3 of 3 trials done" in report
    assert (root / "sensors" / "curves_mappo.png").stat().st_size > 10_000
    # and again from the command, with a window that fits this tiny run, copied to a docs folder
    proc = _cli("report", str(root / "sensors"), "--window", "4", "--out", str(root / "docs"), cwd=root)
    text, _ = proc.communicate(timeout=200)
    assert proc.returncode == 0 and "wrote" in text and "copied to" in text, text
    report = (root / "sensors" / "report.md").read_text()
    row = next(line for line in report.splitlines() if line.startswith("| mappo | sensor_noise"))
    assert "n/a" not in row.split("|")[3]  # the pre-fault return is measured with 4-episode windows
    assert (root / "docs" / "report.md").read_text() == report
    assert (root / "docs" / "curves_mappo.png").read_bytes() == (root / "sensors" / "curves_mappo.png").read_bytes()
    # the compute section sums the three trials' own wall times
    walls = [json.loads((root / "trials" / d / "trial.json").read_text())["wall_s"]
             for d in os.listdir(root / "trials") if (root / "trials" / d / "trial.json").exists()]
    row = next(line for line in report.splitlines() if line.startswith("| mappo | 3 |")).split("|")
    assert float(row[3]) == pytest.approx(sum(walls) / 3600, abs=0.006)
    assert float(row[4]) == pytest.approx(sum(walls) / 3 / 60, abs=0.06)


def test_cli_errors_are_one_line(tmp_path):
    from baselines.__main__ import main

    assert main(["report", str(tmp_path)]) == 2
    assert main(["experiment", "sensors", "--jobs", "-1", "--root", str(tmp_path)]) == 2
    assert main(["experiment", "malfuction"]) == 2
    assert main(["experiment", "sensors", "--eval-every", "500", "--root", str(tmp_path)]) == 2


def test_a_killed_trial_continues_from_its_newest_checkpoint(sensors_run, tmp_path):
    """A trial directory without ``trial.json`` (its process was killed after the checkpoint at
    env step 400) is kept as ``.part1``; the trial continues from that checkpoint, and its history
    has the episodes of one whole run: those before the checkpoint once, then the continuation's."""
    import shutil

    root, healthy, _, _ = sensors_run
    done = json.loads((root / "trials" / healthy / "trial.json").read_text())
    trial = E.Trial.from_dict(done["trial"])
    killed = tmp_path / "trials" / healthy
    shutil.copytree(root / "trials" / healthy, killed)
    for name in ("trial.json", "summary.txt", "checkpoints/final.zip", "checkpoints/step_800.zip",
                 "checkpoints/step_1200.zip"):
        if (killed / name).exists():
            os.remove(killed / name)
    result = E.train_trial(trial, str(tmp_path))
    assert result["attempts"] == [f"trials/{healthy}.part1"]
    config = json.loads((killed / "config.json").read_text())
    assert config["resumed_from"].endswith(f"{healthy}.part1/checkpoints/step_400.zip")
    steps, returns = R.history(str(tmp_path), str(killed))
    full_steps, full_returns = R.history(str(root), str(root / "trials" / healthy))
    np.testing.assert_array_equal(steps, full_steps)  # the killed attempt's episodes after 400 are dropped
    np.testing.assert_allclose(returns, full_returns, rtol=1e-9)  # and the continuation is exact

    # killed again, after its checkpoint at 800: the new attempt continues that one
    for name in ("trial.json", "summary.txt", "checkpoints/final.zip", "checkpoints/step_1200.zip"):
        if (killed / name).exists():
            os.remove(killed / name)
    result = E.train_trial(trial, str(tmp_path))
    assert result["attempts"] == [f"trials/{healthy}.part2"]
    assert E.trial_start(str(tmp_path), str(killed), trial.id) == 0
    steps, returns = R.history(str(tmp_path), str(killed))
    np.testing.assert_array_equal(steps, full_steps)
    np.testing.assert_allclose(returns, full_returns, rtol=1e-9)

    # its checkpoints at the fault times are in the attempts that wrote them, not in its directory:
    # a continuation from 800 still starts there (and its "before" and "after" rollouts read it)
    parts = tmp_path / "trials"
    assert not (killed / "checkpoints" / "step_800.zip").exists()
    assert E.checkpoint_of(str(tmp_path), trial.id, "step_800") == str(parts / f"{healthy}.part2" / "checkpoints" / "step_800.zip")
    assert E.checkpoint_of(str(tmp_path), trial.id, "step_400") == str(parts / f"{healthy}.part1" / "checkpoints" / "step_400.zip")
    assert E.checkpoint_of(str(tmp_path), trial.id, "final") == str(killed / "checkpoints" / "final.zip")
    assert E.checkpoint_of(str(tmp_path), trial.id, "step_4000") is None
    plan = json.loads((root / "sensors" / "plan.json").read_text())
    child = next(E.Trial.from_dict(t) for t in plan["trials"].values() if t["parent"] == healthy)
    record = E.train_trial(child, str(tmp_path), parent_faults=[])
    config = json.loads((parts / child.id / "config.json").read_text())
    assert config["resumed_from"].endswith(f"{healthy}.part2/checkpoints/step_800.zip") and record["evaluation"]["after"]

    # killed during its evaluation rollouts: the training is whole and is not repeated
    os.remove(killed / "trial.json")
    stamp = os.stat(killed / "checkpoints" / "final.zip").st_mtime_ns
    E.train_trial(trial, str(tmp_path))
    assert os.stat(killed / "checkpoints" / "final.zip").st_mtime_ns == stamp
    assert not (tmp_path / "trials" / f"{healthy}.part3").exists()


def test_an_archive_carries_the_experiment_and_reopens_parents_it_has_no_checkpoint_of(sensors_run, tmp_path):
    """The archive holds the done trials' records (no checkpoints); unpacked elsewhere they are
    done and their histories whole; a trial left to run makes its archived parent train again,
    exactly as before."""
    import tarfile

    root, healthy, _, _ = sensors_run
    archive = str(tmp_path / "sensors.tar.gz")
    assert E.write_archive(str(root), archive) == 3
    with tarfile.open(archive) as tar:
        names = tar.getnames()
    assert "sensors/plan.json" in names and f"trials/{healthy}/trial.json" in names
    assert not any("checkpoints" in n or "tfevents" in n for n in names)

    fresh = tmp_path / "fresh"
    assert E.read_archive(archive, str(fresh)) == 3
    assert E.read_archive(archive, str(fresh)) == 0  # what is there is kept
    trials, _ = E.experiment_plan(["sensors"], E.Budget.scaled(1200, E.BUDGETS["cpu"].eval_episodes), ["mappo"], [0])
    assert all(E.is_done(str(fresh), tid) for tid in trials)
    for tid in trials:
        np.testing.assert_array_equal(R.history(str(fresh), str(fresh / "trials" / tid))[1],
                                      R.history(str(root), str(root / "trials" / tid))[1])
    assert E._reopen_archived_parents(str(fresh), trials) == []  # nothing left to run needs a checkpoint

    child = next(tid for tid in trials if tid != healthy)
    shutil.rmtree(fresh / "trials" / child)  # a continuation still to run, after an archived parent
    assert E._reopen_archived_parents(str(fresh), trials) == [healthy]
    assert not (fresh / "trials" / healthy).exists()
    again = E.train_trial(trials[healthy], str(fresh))
    before = json.loads((root / "trials" / healthy / "trial.json").read_text())
    assert again["evaluation"]["end"]["returns"] == before["evaluation"]["end"]["returns"]
    assert (fresh / "trials" / healthy / "checkpoints" / f"{trials[child].parent_checkpoint}.zip").exists()


def test_plans_keep_the_learners_and_seeds_of_earlier_runs(tmp_path, monkeypatch):
    ran = []
    monkeypatch.setattr(E, "run_trials", lambda trials, *a, **k: ran.append(set(trials)) or {})
    budget = E.Budget.scaled(1200)
    E.run_experiments(["rewards"], budget, ["happo"], [0], str(tmp_path))
    E.run_experiments(["rewards"], budget, ["mqf"], [1], str(tmp_path))
    plan = json.loads((tmp_path / "rewards" / "plan.json").read_text())
    assert plan["algos"] == ["happo", "mqf"] and plan["seeds"] == [0, 1] and len(plan["trials"]) == 2 * 2 * 2
    assert len(ran[1]) == 2 and all(t.startswith("mqf_") and "_s1_" in t for t in ran[1])  # only what was asked
    E.run_experiments(["rewards"], E.Budget.scaled(2400), ["ppo"], [0], str(tmp_path))
    assert json.loads((tmp_path / "rewards" / "plan.json").read_text())["algos"] == ["ppo"]


def test_a_continuation_starts_as_soon_as_its_parent_is_done_and_not_after_a_failed_one(tmp_path):
    """The search algorithm Tune asks for the next trial: the trials in dependency order, a
    continuation only once the trial it continues is done (not when a whole wave is), and a trial
    whose parent failed skipped with its own continuations."""
    import io

    b = E.Budget("t", 1200, (400, 800), 400)
    healthy = E._healthy("happo", 0, b)
    at_400 = E._fault_at(healthy, "dead(leg_1)", 400, b)
    from_start = E._from_start("happo", 0, "dead(leg_1)", b.steps, b)
    transfer = E.Trial("happo", 0, 400, faults=("step=0:dead(leg_4)",), parent=at_400.id, parent_checkpoint="final",
                       repair=True)
    after = E.Trial("happo", 0, 400, faults=("step=0:dead(leg_3)",), parent=transfer.id, parent_checkpoint="final")
    todo = {t.id: t for t in (after, transfer, at_400, from_start, healthy)}
    out, skipped = io.StringIO(), []
    progress = E.Progress(todo, set(), 2, out)
    ready = E._ready_searcher(todo, str(tmp_path), "cpu", skipped, progress, out)
    first, second = ready.suggest("t1")["trial"], ready.suggest("t2")["trial"]
    assert {E.Trial.from_dict(first).id, E.Trial.from_dict(second).id} == {healthy.id, from_start.id}
    assert ready.suggest("t3") is None  # the continuation waits for the healthy run, not for the from-start one
    os.makedirs(E.trial_dir(str(tmp_path), healthy.id))
    open(os.path.join(E.trial_dir(str(tmp_path), healthy.id), "trial.json"), "w").write("{}")
    ready.on_trial_complete("t1" if E.Trial.from_dict(first).id == healthy.id else "t2")
    assert E.Trial.from_dict(ready.suggest("t3")["trial"]).id == at_400.id  # the from-start one still runs
    ready.on_trial_complete("t3", error=True)
    assert ready.suggest("t4") == "FINISHED" and skipped == [transfer.id, after.id]  # and what continues it
    assert f"skipped {transfer.label}: the trial it continues did not finish" in out.getvalue()
    assert {transfer.id, after.id} <= progress.failed
    # a trial that ends without its record (no error raised) counts as failed: its continuations do
    # not wait for it forever
    other = E._healthy("happo", 1, b)
    child = E._fault_at(other, "dead(leg_2)", 800, b)
    ready = E._ready_searcher({child.id: child, other.id: other}, str(tmp_path), "cpu", [], progress, out)
    assert E.Trial.from_dict(ready.suggest("u1")["trial"]).id == other.id and ready.suggest("u2") is None
    ready.on_trial_complete("u1")
    assert ready.suggest("u2") == "FINISHED"
    # a ready continuation goes before a trial from scratch listed before it
    ready = E._ready_searcher({from_start.id: from_start, at_400.id: at_400}, str(tmp_path), "cpu", [], progress, out)
    assert [E.Trial.from_dict(ready.suggest(k)["trial"]).id for k in ("w1", "w2")] == [at_400.id, from_start.id]
    # a continuation of a trial that is neither done nor to run is skipped, not trained
    lone = []
    ready = E._ready_searcher({child.id: child}, str(tmp_path), "cpu", lone, progress, out)
    assert ready.suggest("v1") == "FINISHED" and lone == [child.id]


def test_rewards_scaling_and_sensor_grids():
    rewards = E.plan("rewards", CPU, ["maddpg"], [0, 1, 2])
    arms = sorted((p["arm"], rewards["trials"][p["trial"]].preset) for p in rewards["parts"])
    assert arms == [("PAPER_R1", "PAPER_R1")] * 3 + [("PAPER_R2", "PAPER_R2")] * 3
    scaling = E.plan("scaling", CPU, ["happo"], [0])
    assert sorted(scaling["trials"][p["trial"]].partition for p in scaling["parts"]) == ["2x4", "4x2", "8x1"]
    assert all(t.steps == CPU.steps and not t.faults for t in scaling["trials"].values())
    sensors = E.plan("sensors", CPU, ["happo"], [0])
    faults = sorted(sensors["trials"][p["trial"]].faults for p in sensors["parts"] if p["arm"] != "healthy")
    assert faults == [("step=40000:sensor_dropout(leg_1)",), ("step=40000:sensor_noise(leg_1)",)]
    assert all(sensors["trials"][p["trial"]].parent_checkpoint == "step_40000"
               for p in sensors["parts"] if p["arm"] != "healthy")


# -- matched evaluations (issue 33) -----------------------------------------------------------------
def test_trials_planned_before_matched_evaluations_keep_their_ids():
    """The cpu budget's committed record (benchmarks/archives/experiments_cpu.tar.gz) names its
    healthy HAPPO seed-0 trial so: the new evaluation fields at their defaults leave ids alone."""
    assert E._healthy("happo", 0, CPU).id == "happo_4x2_PAPER_R2_healthy_s0_e613f421"
    graded = E.dataclasses.replace(CPU, eval_every=4000)
    assert E._healthy("happo", 0, graded).id != "happo_4x2_PAPER_R2_healthy_s0_e613f421"


def test_a_budget_with_matched_evaluations_grades_every_trial_at_the_same_steps():
    b = E.Budget("t", 12_000, (4000, 8000), 4000, 20, eval_every=800)
    for name in E.EXPERIMENTS:
        grid = E.plan(name, b, ["happo"], [0, 1])
        for trial in grid["trials"].values():
            assert trial.eval_every == 800 and trial.eval_episodes == 20
            healthy = not trial.faults and not trial.parent
            assert trial.eval_faults == (("dead(leg_1)", "dead(leg_2)", "sensor_noise(leg_1)", "sensor_dropout(leg_1)")
                                         if healthy else ())
    # one healthy 4x2 R2 trial per seed still serves every experiment
    ids = [{p["trial"] for p in E.plan(n, b, ["happo"], [0])["parts"] if p.get("arm") in ("healthy", "PAPER_R2", "4x2")}
           for n in ("malfunction", "rewards", "scaling", "sensors")]
    assert len(set.union(*ids)) == 1
    with pytest.raises(ValueError, match="multiple of 400"):
        E.Budget("t", 12_000, (4000, 8000), 4000, eval_every=500)
    with pytest.raises(ValueError, match="need eval_every"):
        E.Trial("happo", 0, 1200, eval_faults=("dead(leg_1)",))
    with pytest.raises(ValueError, match="evaluation fault"):
        E.Trial("happo", 0, 1200, eval_every=400, eval_faults=("step=3:dead(leg_1)",))


def test_a_fault_run_and_its_healthy_continuation_are_evaluated_at_the_same_steps(tmp_path):
    """A healthy MAPPO run (1,200 env steps, evaluated every 400 under its own conditions and
    with each leg dead) and its continuation from step 800 with the front-left leg dead. The
    healthy run's evaluation at 800 with the leg dead is what the parent's checkpoint at 800 does
    with the leg dead: the same episodes as the trial's own "after" rollouts (another code path,
    the same seeds)."""
    import csv

    b = E.Budget("t", 1200, (800,), 400, 2, eval_every=400)
    healthy = E._healthy("mappo", 0, b)
    broken = E._fault_at(healthy, "dead(leg_1)", 800, b)
    E.train_trial(healthy, str(tmp_path))
    record = E.train_trial(broken, str(tmp_path), parent_faults=[])

    def evaluations_in(run_dir):
        with open(os.path.join(run_dir, "evaluations.csv")) as f:
            return {(int(r["env_step"]), r["condition"]): float(r["mean_return"]) for r in csv.DictReader(f)}

    def evaluations(trial):
        return evaluations_in(E.trial_dir(str(tmp_path), trial.id))

    h, f = evaluations(healthy), evaluations(broken)
    assert {s for s, _ in h} == {400, 800, 1200}
    assert {c for _, c in h} == {"current", "dead(leg_1)", "dead(leg_2)", "sensor_noise(leg_1)", "sensor_dropout(leg_1)"}
    assert {s for s, _ in f} == {1200} and {c for _, c in f} == {"current"}  # matched: the healthy run's last step
    after = record["evaluation"]["after"]
    assert after["faults"] == ["dead(leg_1)"]
    assert h[(800, "dead(leg_1)")] == pytest.approx(np.mean(after["returns"]), rel=1e-6)  # float sums apart
    assert h[(800, "current")] == pytest.approx(np.mean(record["evaluation"]["before"]["returns"]), rel=1e-6)
    assert h[(800, "dead(leg_1)")] != h[(800, "current")]

    # the healthy run killed after its checkpoint at 800 and continued from it: its evaluations at
    # 400 and 800 are in the killed attempt, and the report reads them from there
    import shutil

    from baselines.counterfactual import read_evaluations

    other = tmp_path / "again"
    shutil.copytree(E.trial_dir(str(tmp_path), healthy.id), E.trial_dir(str(other), healthy.id))
    killed = E.trial_dir(str(other), healthy.id)
    for name in ("trial.json", "summary.txt", "checkpoints/final.zip"):
        os.remove(os.path.join(killed, name))
    E.train_trial(healthy, str(other))
    assert {s for s, _ in evaluations_in(killed)} == {1200}  # its own: from 800 on
    whole = read_evaluations(os.path.join(E.trial_dir(str(tmp_path), healthy.id), "evaluations.csv"))
    merged = R.trial_evaluations(str(other), killed, healthy.id)
    import types

    report_view = types.SimpleNamespace(root=str(other), run_dir=lambda tid: killed)  # what Experiment reads
    assert R.Experiment.evaluations(report_view, healthy.id) == merged
    assert set(merged) == set(whole)
    for condition, curve in whole.items():
        assert list(merged[condition]) == list(curve) == [400, 800, 1200]
        np.testing.assert_allclose(list(merged[condition].values()), list(curve.values()), rtol=1e-9)
    from baselines import marl_eval

    exported, uninterrupted = {}, {}
    marl_eval.from_experiment(str(other), exported)  # the marl-eval export reads the same rows
    marl_eval.from_experiment(str(tmp_path), uninterrupted)
    for task, algos in exported["faulty_ant"].items():
        assert algos == uninterrupted["faulty_ant"][task], task
    assert len(exported["faulty_ant"]) == len(whole) and all(
        len(run) == 1 + 4 for algos in exported["faulty_ant"].values() for run in algos["mappo"].values())
    assert R.trial_evaluations(str(tmp_path), E.trial_dir(str(tmp_path), broken.id), broken.id) == \
        read_evaluations(os.path.join(E.trial_dir(str(tmp_path), broken.id), "evaluations.csv"))  # not its parent's


def test_the_command_line_names_a_budget_of_any_shape(tmp_path, monkeypatch):
    """``--steps T --fault-steps N1 N2 --transfer-steps L --eval-every E``: the budget as given
    (not the cpu shape's T/3 and 2T/3); the cpu budget itself unchanged without them."""
    from baselines.__main__ import main

    seen = []

    def run(names, budget, *args, **kwargs):
        seen.append(budget)
        return {"failed": [], "skipped": []}

    monkeypatch.setattr(E, "run_experiments", run)

    def budget(*options):
        assert main(["experiment", "malfunction", "--root", str(tmp_path), "--no-report", *options]) == 0
        return seen[-1]

    b = budget("--steps", "2000000", "--fault-steps", "1200000", "1600000", "--transfer-steps", "400000",
               "--eval-every", "80000")
    assert (b.steps, b.fault_steps, b.transfer_steps, b.eval_every) == (2_000_000, (1_200_000, 1_600_000), 400_000,
                                                                        80_000)
    assert budget() == CPU
    assert budget("--steps", "12000").fault_steps == (4000, 8000)
    assert main(["experiment", "malfunction", "--steps", "12000", "--fault-steps", "12000"]) == 2  # not below T
    assert main(["experiment", "malfunction", "--transfer-steps", "400"]) == 2  # needs --steps
