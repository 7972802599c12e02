"""The training profile and the bit-for-bit learning check (issue 32): their arithmetic on made-up
child results, and their renderings."""

import importlib.util
import os
import sys

import pytest

BENCHMARKS = os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "benchmarks")


def load(module_name):
    if BENCHMARKS not in sys.path:  # the benchmarks import one another (results, training_throughput)
        sys.path.insert(0, BENCHMARKS)
    spec = importlib.util.spec_from_file_location(module_name, os.path.join(BENCHMARKS, f"{module_name}.py"))
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


profile = load("training_profile")
identity = load("learning_identity")
render_results = load("render_results")

TIMED = {"rate": 2000.0, "wall": 8.0, "updates": 20,
         "seconds": {"physics": 2.5, "env arithmetic": 0.5, "act": 1.0, "observe": 0.1, "update": 3.5,
                     "driver": 0.1, "loop": 0.3}}
#: per update: 60 ms of matrix products and 15 ms of layer norms under the profiler (its wall: 250 ms)
KERNELS = {"matrix": 0.06, "norms": 0.015, "wall": 0.25}


@pytest.fixture
def stubbed(monkeypatch):
    calls = []

    def run_child(tree, mode, algo, *numbers):
        calls.append((mode, algo, numbers))
        return dict(TIMED) if mode == "timed" else dict(KERNELS)

    monkeypatch.setattr(profile, "run_child", run_child)
    return calls


def test_the_update_is_split_by_the_kernels_seconds_and_the_floor_is_physics_plus_kernels(stubbed):
    row = profile.profile("happo", 16_000)
    seconds = row["seconds"]
    # 20 updates x 60 ms and x 15 ms: 1.2 s and 0.3 s of the run's 3.5 s of updates (not the profiled shares)
    assert seconds["update: matrix products"] == pytest.approx(1.2)
    assert seconds["update: layer norms"] == pytest.approx(0.3)
    assert seconds["update: the rest"] == pytest.approx(2.0)
    assert "update" not in seconds and sum(seconds.values()) == pytest.approx(8.0)
    assert row["floor_seconds"] == pytest.approx(2.5 + 1.2 + 0.3)
    assert row["floor_rate"] == pytest.approx(16_000 / 4.0)
    assert row["shares"]["physics"] == pytest.approx(2.5 / 8.0)
    assert row["seconds_per_update"] == pytest.approx(3.5 / 20)
    # two cores: 4 s outside the floor stay, the floor's 4 s halve: 8 / (4 + 2)
    assert row["two_cores_bound"] == pytest.approx(8.0 / 6.0)
    # the short run profiles on-policy updates 2 and 3 of its 3 (2,400 env steps of 4 copies)
    assert stubbed == [("timed", "happo", (16_000,)), ("kernels", "happo", (2_400, 2, 2))]


def test_kernel_seconds_never_exceed_the_update(stubbed, monkeypatch):
    monkeypatch.setitem(KERNELS, "matrix", 1.0)  # a profiler that over-counts: capped at the update's time
    row = profile.profile("maddpg", 4_000)
    assert row["seconds"]["update: matrix products"] == pytest.approx(3.5)
    assert row["seconds"]["update: layer norms"] == 0.0 and row["seconds"]["update: the rest"] == 0.0
    assert stubbed[1] == ("kernels", "maddpg", (2_000, 100, 20))


def test_main_pairs_the_base_rate_within_rounds(stubbed, monkeypatch):
    rates = iter([1000.0, 2500.0])
    monkeypatch.setattr(profile, "run_once", lambda *args: next(rates))
    (row,) = profile.main(["--algos", "happo", "--rounds", "2", "--base", "/tmp/nowhere", "--no-write"])
    assert row["target"] == 2.0
    # rounds: now 2000 over base 1000 and 2500 -> 2.0 and 0.8, median 1.4; the floor 4000 -> 4.0 and 1.6
    assert row["now_over_base"] == pytest.approx(1.4)
    assert row["floor_over_base"] == pytest.approx(2.8)
    assert [r["base_rate"] for r in row["rounds"]] == [1000.0, 2500.0]


def test_identity_finds_the_first_differing_episode_and_a_differing_evaluation():
    same = {"returns": ["1.5", "2.25", "3.0"], "eval": "10.802"}
    assert identity.compare(same, dict(same)) == {"identical": True, "episodes": 3, "first_difference": None,
                                                   "eval_now": "10.802", "eval_base": "10.802"}
    later = identity.compare(same, {"returns": ["1.5", "2.2500000000000004", "3.0"], "eval": "10.802"})
    assert not later["identical"] and later["first_difference"] == 1
    assert not identity.compare(same, {**same, "eval": "10.803"})["identical"]
    shorter = identity.compare(same, {"returns": ["1.5", "2.25"], "eval": "10.802"})
    assert not shorter["identical"] and shorter["first_difference"] == 2


def record(name, data):
    return {"benchmark": name, "date": "2026-12-25T10:00:00+00:00", "command": f"python benchmarks/{name}.py",
            "machine": {"platform": "Linux-x86_64", "cpu": "Test CPU", "cpu_count": 2, "python": "3.11.9",
                        "mujoco": "4.2.0", "numpy": "2.4.6"}, "data": data}


def test_the_profile_renders_every_part_the_floor_and_the_ratios(stubbed, monkeypatch):
    monkeypatch.setattr(profile, "run_once", lambda *args: 1000.0)
    rows = profile.main(["--algos", "happo", "--rounds", "1", "--base", "/tmp/base", "--no-write"])
    text = render_results.render("training_profile", record("training_profile", {
        "settings": {"steps": 16000, "off_policy_steps": 4000, "rounds": 1, "base": "/tmp/base",
                     "base_commit": "4ebf83d", "commit": "abc1234", "copies": 4, "cores": 1}, "rows": rows}))
    assert "| physics | 2.50 s (31%) |" in text and "| update: the rest | 2.00 s (25%) |" in text
    assert "| **the run** (env steps/s) | 8.00 s (2000) |" in text
    assert "(env steps/s) | 4.00 s (4000) |" in text
    prose = " ".join(text.split())
    assert "HAPPO runs at 50% of its floor" in prose and "2.00× faster" in prose
    assert "(`4ebf83d`, measured in the same rounds) it trains **2.00×**, and its floor is **4.00×**" in prose
    # HAPPO's target 2x of 1000 env steps/s is 8 s of run: 4 s of the floor's and 4 s of the 4 s outside it
    assert "Its target, ≥ 2× the code before, would take removing 0% of the time" in prose
    assert "at most **1.33×** its one-core rate (target for one run on two cores: ≥ 1.6×: **beyond the bound**)" in prose
    rows[0]["base_rate"] = 2500.0  # at 2x of 2500 the run would take 3.2 s, under the floor's 4 s
    text = render_results.render("training_profile", record("training_profile", {
        "settings": {"steps": 16000, "off_policy_steps": 4000, "rounds": 1, "base": "/tmp/base",
                     "base_commit": "4ebf83d", "commit": "abc1234", "copies": 4, "cores": 1}, "rows": rows}))
    assert "is beyond that floor: no rewrite keeping this arithmetic reaches it" in " ".join(text.split())
    rows[0]["base_rate"] = 1600.0  # 2x: 5 s of run, 1 s outside the floor of the 4 s there now: 75% to remove
    text = render_results.render("training_profile", record("training_profile", {
        "settings": {"steps": 16000, "off_policy_steps": 4000, "rounds": 1, "base": "/tmp/base",
                     "base_commit": "4ebf83d", "commit": "abc1234", "copies": 4, "cores": 1}, "rows": rows}))
    assert "would take removing 75% of the time the run spends outside its floor" in " ".join(text.split())


def test_identity_renders_each_learner_and_the_verdict():
    rows = [{"algo": "happo", "steps": 4000, "episodes": 40, "first_difference": None, "identical": True,
             "eval_now": "10.802", "eval_base": "10.802"},
            {"algo": "maddpg", "steps": 2000, "episodes": 20, "first_difference": 7, "identical": False,
             "eval_now": "17.3", "eval_base": "17.1"}]
    data = {"settings": {"steps": 4000, "off_policy_steps": 2000, "base": "/tmp/base", "base_commit": "4ebf83d"},
            "rows": rows}
    text = render_results.render("learning_identity", record("learning_identity", data))
    assert "| HAPPO | 4000 | 40 | 10.802 | 10.802 | **identical** |" in text
    assert "| MADDPG | 2000 | 20 | 17.3 | 17.1 | differs from episode 7 |" in text
    assert ("Identical: HAPPO: their learning benchmarks stand unchanged. MADDPG differs and its learning "
            "benchmark is still to re-run.") in " ".join(text.split())
    data["relearned"] = {"maddpg": {
        "file": "learning_maddpg", "seeds": 3, "earlier_seeds": 5, "earlier_file": "learning",
        "last10": {"mean": 5.0, "earlier_mean": 3.0, "earlier_interval": [1.0368, 4.9632], "inside": False},
        "eval": {"mean": 3.0, "earlier_mean": 3.0, "earlier_interval": [1.0368, 4.9632], "inside": True}}}
    text = render_results.render("learning_identity", record("learning_identity", data))
    assert "MADDPG differs (its arithmetic changed) and its learning benchmark was re-run below." in " ".join(
        text.split())
    assert ("| MADDPG | `learning_maddpg.json`, 3 seeds | last 10% of training returns | 5.00 | 3.00 [1.04, 4.96] "
            "(5 seeds) | outside |") in text
    assert "| MADDPG | `learning_maddpg.json`, 3 seeds | final evaluation | 3.00 | 3.00 [1.04, 4.96] (5 seeds) | " \
           "**inside** |" in text
    data["rows"], data["relearned"] = rows[:1], {}
    text = render_results.render("learning_identity", record("learning_identity", data))
    assert "All 1 learners learn exactly as before" in text


def test_relearned_learners_are_held_to_the_earlier_seeds_t_interval(tmp_path, monkeypatch):
    """A differing learner's re-run against the earlier benchmark's 95% t-interval of the mean,
    by hand: seeds 1..5 give mean 3 and half-width t(0.975, 4) · sd / √5 = 2.7764 · 1.5811 / 2.2361
    = 1.9632; a re-run of mean 5 is outside it, one of mean 3 inside. An identical learner's file
    is not compared."""
    import json

    def write(name, algos):
        (tmp_path / f"{name}.json").write_text(json.dumps({"data": {"algos": algos}}))

    write("learning", {"hatrpo": {"last10": [1, 2, 3, 4, 5], "eval": [1, 2, 3, 4, 5]},
                       "happo": {"last10": [1, 2, 3, 4, 5], "eval": [1, 2, 3, 4, 5]}})
    write("learning_hatrpo", {"hatrpo": {"last10": [4, 5, 6], "eval": [2, 3, 4]},
                              "happo": {"last10": [9, 9, 9], "eval": [9, 9, 9]}})
    monkeypatch.setattr(identity, "RESULTS_DIR", str(tmp_path))
    rows = [{"algo": "hatrpo", "identical": False}, {"algo": "happo", "identical": True}]
    found = identity.relearned(rows, ["learning_hatrpo"])
    assert set(found) == {"hatrpo"}
    assert found["hatrpo"]["seeds"] == 3 and found["hatrpo"]["earlier_seeds"] == 5
    lo, hi = found["hatrpo"]["last10"]["earlier_interval"]
    assert lo == pytest.approx(3 - 1.9632, abs=1e-4) and hi == pytest.approx(3 + 1.9632, abs=1e-4)
    assert found["hatrpo"]["last10"]["mean"] == 5 and not found["hatrpo"]["last10"]["inside"]
    assert found["hatrpo"]["eval"]["mean"] == 3 and found["hatrpo"]["eval"]["inside"]


def test_a_real_short_run_is_timed_part_by_part_and_its_updates_profiled():
    """The child modes on a real run (HAPPO, 2 updates of 4 copies x 200 steps), in fresh processes:
    the parts add up to the run's wall time, and the profiled updates hold matrix products and layer
    norms that take part of their time."""
    run = profile.run_child(profile.REPO, "timed", "happo", 1_600)
    seconds = run["seconds"]
    assert run["updates"] == 2 and run["rate"] > 0
    assert sum(seconds.values()) == pytest.approx(run["wall"], rel=1e-6)
    assert all(seconds[k] > 0 for k in ("physics", "env arithmetic", "act", "observe", "update", "driver"))
    # the loop's own time, what the timers left: about zero on a run this short (the timers also see
    # the first reset and steps, before the driver's clock starts)
    assert seconds["loop"] > -0.25 * run["wall"]
    kernels = profile.run_child(profile.REPO, "kernels", "happo", 2_400, 2, 2)
    assert 0 < kernels["norms"] < kernels["matrix"] < kernels["wall"]
    assert kernels["matrix"] + kernels["norms"] < kernels["wall"]


def test_selfplay_cli_trains_equal_learner_slot_steps_and_renders_the_paired_ratio(monkeypatch):
    selfplay = load("selfplay_cli")
    calls = []

    def run_once(options, env_steps, obs_type, python):
        calls.append((options, env_steps))
        copies = int(options[1])
        slots = env_steps * (2 if "--self-play" in options else 4)  # learner slot steps of the run
        wall = {4: 10.0, 8: 12.5}[copies]
        return {"slot_steps": slots, "wall": wall, "rate": slots / wall}

    monkeypatch.setattr(selfplay, "run_once", run_once)
    data = selfplay.main(["--rounds", "1", "--slot-steps", "65536", "--no-write"])
    # the same learner slot steps either way: 16,384 steps of 4 copies x 4 slots, 32,768 of 8 x 2
    assert calls == [(("--n-envs", "4"), 16_384), (("--n-envs", "8", "--self-play"), 32_768)]
    assert data["ratio"]["median"] == pytest.approx(0.8)
    text = render_results.render("selfplay_cli", record("selfplay_cli", data))
    assert "| 1 | 6554 (10.0 s) | 5243 (12.5 s) |" in text
    assert "**0.80×**" in text and "target ≥ 0.9×: **not met**" in " ".join(text.split())
    # the results page's per-round table reads each run's rate from its record
    page = render_results.render_docs({"selfplay_cli": record("selfplay_cli", data)})
    assert "| every agent a slot | 6554 |" in page and "| self-play | 5243 |" in page
