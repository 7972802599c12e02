"""Benchmark result files and their rendering into the README's marked blocks and docs/results.md."""

import importlib.util
import json
import os

import pytest

BENCHMARKS = os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "benchmarks")


def load(module_name):
    spec = importlib.util.spec_from_file_location(module_name, os.path.join(BENCHMARKS, f"{module_name}.py"))
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


render_results = load("render_results")
results = load("results")


def ratio(median):
    return {"median": median, "min": median - 0.05, "max": median + 0.05}


ENV_RECORD = {
    "benchmark": "env_throughput",
    "date": "2026-12-14T10:00:00+00:00",
    "command": "python benchmarks/env_throughput.py",
    "machine": {"platform": "Linux-x86_64", "cpu": "Test CPU", "cpu_count": 2, "python": "3.11.9",
                "mujoco": "4.0.1", "numpy": "2.4.6"},
    "data": {
        "settings": {"steps": 2000, "rounds": 2, "episode_steps": 500},
        "unit": "env steps/s",
        "limit": "raw mj_step x5 (physical limit)", "peer": "MaMuJoCo Ant 4x2", "ours": "faulty_ant 4x2",
        "targets": {"x_peer": 1.5, "of_limit": 0.7, "fault_cost": 0.1},
        "contenders": {
            "raw mj_step x5 (physical limit)": {"best": 5618.2, "x_peer": ratio(1.96), "of_limit": ratio(1.0)},
            "MaMuJoCo Ant 4x2": {"best": 2861.0, "x_peer": ratio(1.0), "of_limit": ratio(0.509)},
            "faulty_ant 4x2": {"best": 4646.4, "x_peer": ratio(1.62), "of_limit": ratio(0.827)},
            "faulty_ant 4x2 + dead(leg_1)": {"best": 4620.0, "x_peer": ratio(1.61), "of_limit": ratio(0.822)},
        },
        "fault_costs": [{"faulted": "faulty_ant 4x2 + dead(leg_1)", "healthy": "faulty_ant 4x2", "cost": 0.006}],
        "rounds": [{"raw mj_step x5 (physical limit)": 5600.0, "MaMuJoCo Ant 4x2": 2800.0, "faulty_ant 4x2": 4600.0,
                    "faulty_ant 4x2 + dead(leg_1)": 4590.0}] * 2,
    },
}

BEFORE = "# Title\n\nProse before, with 1.23 typed by hand.\n\n"
BETWEEN = "\nSome text between two blocks.\n\n"
AFTER = "\n\nProse after.\n"
README = (BEFORE + "<!-- results:env_throughput -->\nstale table 9999\n<!-- /results:env_throughput -->"
          + BETWEEN + "<!-- results:env_throughput -->\n<!-- /results:env_throughput -->" + AFTER)


@pytest.fixture
def paths(tmp_path):
    results_dir = tmp_path / "results"
    results_dir.mkdir()
    (results_dir / "env_throughput.json").write_text(json.dumps(ENV_RECORD))
    readme = tmp_path / "README.md"
    readme.write_text(README)
    return results_dir, readme, tmp_path / "results.md"


def render(paths):
    results_dir, readme, docs = paths
    render_results.main(["--results", str(results_dir), "--readme", str(readme), "--docs", str(docs)])
    return readme.read_text(), docs.read_text()


def test_marked_blocks_get_the_table_and_the_rest_is_unchanged(paths):
    readme, _ = render(paths)
    opener, closer = "<!-- results:env_throughput -->\n", "<!-- /results:env_throughput -->"
    first, second = readme.split(opener)[1:]
    assert readme.split(opener)[0] == BEFORE
    block, rest = first.split(closer)
    assert rest == BETWEEN
    block2, rest2 = second.split(closer)
    assert rest2 == AFTER
    assert block == block2 and "stale" not in block
    header = "| contender | steps/s (best round) | × MaMuJoCo 4x2 | % of physical limit |\n|---|---:|---:|---:|\n"
    assert header in block
    assert "| raw `mj_step` × 5 (physical limit) | 5618 | 1.96 | 100.0 |" in block
    assert "| **faulty ant 4x2** | **4646** | **1.62** | **82.7** |" in block
    assert "| faulty ant 4x2 + `dead(leg_1)` | 4620 | 1.61 | 82.2 |" in block


def test_prose_numbers_come_from_the_file(paths):
    readme = " ".join(render(paths)[0].split())  # prose is wrapped: compare word by word
    assert "(measured **1.62×**, 1.57–1.67 over the rounds: met)" in readme
    assert "(**82.7%**, 77.7–87.7%: met)" in readme
    assert "faulty ant 4x2 + `dead(leg_1)`: 0.6%; met)" in readme
    assert "Measured on 2026-12-14, on 2 × Test CPU, Linux-x86_64 (Python 3.11.9, MuJoCo 4.0.1, NumPy 2.4.6)" in readme
    assert "2 rounds of 2000 steps" in readme


def test_rendering_twice_changes_nothing(paths):
    once, _ = render(paths)
    twice, _ = render(paths)
    assert once == twice


def test_docs_have_a_section_per_benchmark_with_its_record(paths):
    docs = render(paths)[1]
    assert docs.startswith("# Benchmark results\n")
    assert "\n## env_throughput\n" in docs
    assert "| **faulty ant 4x2** | **4646** | **1.62** | **82.7** |" in docs
    assert "Recorded 2026-12-14T10:00:00+00:00 on 2 × Test CPU, Linux-x86_64" in " ".join(docs.split())
    assert "command: `python benchmarks/env_throughput.py`" in " ".join(docs.split())
    assert "| faulty ant 4x2 | 4600 | 4600 |" in docs  # rates per round


def test_a_marker_without_a_result_file_fails_and_leaves_the_readme(paths):
    _, readme, _ = paths
    text = README + "<!-- results:missing -->\n<!-- /results:missing -->\n"
    readme.write_text(text)
    with pytest.raises(KeyError, match="missing.json"):
        render(paths)
    assert readme.read_text() == text


def test_write_result_records_data_and_machine(tmp_path):
    path = results.write_result("demo", {"rate": 1.5}, results_dir=str(tmp_path))
    assert path == str(tmp_path / "demo.json")
    record = json.loads((tmp_path / "demo.json").read_text())
    assert record["benchmark"] == "demo" and record["data"] == {"rate": 1.5}
    assert record["command"].startswith("python ")
    assert {"platform", "cpu", "cpu_count", "python", "mujoco", "numpy"} <= set(record["machine"])
    assert record["date"][:4].isdigit()


def record(name, data):
    return {**{k: v for k, v in ENV_RECORD.items() if k != "data"}, "benchmark": name,
            "command": f"python benchmarks/{name}.py", "data": data}


def offpolicy_width(scale):
    names = [f"{n} {p}" for n in ("maddpg state", "mqf") for p in ("2x4", "4x2", "8x1")] + ["SB3 TD3 Ant-v5"]
    costs = dict(zip(names, [4.43, 5.49, 7.12, 3.15, 3.30, 4.52, 4.07]))
    return {"contenders": {n: {"ms_per_update": scale * c, "env_steps_per_s": None if "TD3" in n else 900.0}
                           for n, c in costs.items()},
            "scaling_8_over_2": {"maddpg state": ratio(1.6 * scale), "mqf": ratio(1.37)},
            "maddpg_4x2_over_td3": {"maddpg state": ratio(1.2 * scale)}}


OFFPOLICY_RECORD = record("offpolicy_throughput", {
    "settings": {"updates": 100, "rounds": 1, "batch": 256, "hidden": ["64,64", "256,256"], "copies": 4,
                 "fill": 1000, "act_steps": 300, "critic_input": ["state"]},
    "unit": "ms per update", "round_digits": 2, "targets": {"scaling_8_over_2": 2.5, "maddpg_4x2_over_td3": 2.0},
    "widths": {"64,64": offpolicy_width(1.0), "256,256": offpolicy_width(2.0)},
    "rounds": [{"64,64: maddpg state 2x4": 4.431, "256,256: maddpg state 2x4": 8.862}],
})


def test_offpolicy_throughput_renders_costs_ratios_and_targets():
    text = render_results.render("offpolicy_throughput", OFFPOLICY_RECORD)
    assert "| 64, 64 | MADDPG, state critics | 4.43 | 5.49 | 7.12 | 1.60× (1.55–1.65) | 1.20× (1.15–1.25), TD3 4.07 ms |" in text
    assert "| 256, 256 | MQF | 6.30 | 6.60 | 9.04 | 1.37× (1.32–1.42) |  |" in text
    prose = " ".join(text.split())
    assert "MADDPG, state critics at 64-64: met and met" in prose
    assert "MADDPG, state critics at 256-256: **not met** and **not met**" in prose
    assert "1 rounds, each timing every contender for 100 updates" in prose
    docs = render_results.render_docs({"offpolicy_throughput": OFFPOLICY_RECORD})
    assert "| 256,256: maddpg state 2x4 | 8.86 |" in docs  # costs per round keep their digits


SELFPLAY_CONTENDERS = {  # name: (copies, learner slots, agents per slot, median, × reference)
    "every agent a slot": (4, 16, 1.0, 1135.3, 1.0), "self-play, batched": (8, 16, 2.0, 692.9, 0.61),
    "self-play, per agent": (8, 16, 2.0, 251.7, 0.25), "self-play, random opponents": (8, 16, 2.0, 715.3, 0.63),
    "self-play, batched, 4 copies": (4, 8, 2.0, 725.2, 0.81),
}
SELFPLAY_RECORD = record("selfplay_throughput", {
    "settings": {"ppo": {"n_steps": 256, "batch_size": 256, "n_epochs": 10, "seed": 0},
                 "slot_steps_per_round": 8192, "rounds": 5},
    "load_average_1min_before_after": [3.46, 4.31],
    "unit": "learner slot steps/s", "reference": "every agent a slot", "ours": "self-play, batched",
    "contenders": {n: {"copies": c, "learner_slots": s, "agents_per_slot": a, "median": m, "best": m,
                       "x_reference": ratio(x)} for n, (c, s, a, m, x) in SELFPLAY_CONTENDERS.items()},
    "ratios": {"batched / every agent a slot": ratio(0.61), "batched / per agent": ratio(2.44),
               "per agent / every agent a slot": ratio(0.25), "batched / random opponents": ratio(0.92),
               "random opponents / every agent a slot": ratio(0.63),
               "batched 4 copies / every agent a slot": ratio(0.81)},
    "targets": {"batched / every agent a slot": 0.8},
    "rounds": [{n: m for n, (_, _, _, m, _) in SELFPLAY_CONTENDERS.items()}],
})


def test_selfplay_throughput_renders_the_ratios_and_the_diagnostics():
    text = render_results.render("selfplay_throughput", SELFPLAY_RECORD)
    assert "| **self-play, batched** | **8** | **16** | **693** | **1386** | **0.61** |" in text
    assert "| self-play, batched, 4 copies | 4 | 8 | 725 | 1450 | 0.81 |" in text
    prose = " ".join(text.split())
    assert "as many learner slots (8 copies against 4; measured **0.61× (0.56–0.66)**: **not met**)" in prose
    assert "NumPy 2.4.6), 1-minute load average 3.5 before and 4.3 after, by `python" in prose
    assert "run 2.44× (2.39–2.49) the rate of the per-agent path" in prose
    assert "self-play runs 0.63× (0.58–0.68) every agent a slot" in prose
    assert ("with as many copies as the reference (half its learner slots, so twice the physics and rollout "
            "forwards per learner sample) it runs 0.81× (0.76–0.86)") in prose


def learning_algo(last10, evals, rate):
    return {"last10": last10, "eval": evals, "env_steps_per_s": rate,
            "last10_mean": sum(last10) / len(last10), "eval_mean": sum(evals) / len(evals)}


LEARNING_RECORD = record("learning", {
    "settings": {"env": "faulty_ant-v0", "partition": "4x2", "preset": "PAPER_R2", "agents": 4,
                 "env_steps": 200000, "seeds": [0, 1], "n_envs": 4, "eval_episodes": 20, "maddpg_critic": "state",
                 "configs": {"ppo": {"n_steps": 256, "batch_size": 512, "n_epochs": 10, "net_arch": "64,64"},
                             "mqf": {"batch_size": 256, "hidden": "64,64", "updates_per_step": 1,
                                     "learning_starts": 1000, "n_samples": 1000, "target_sample_sets": 8,
                                     "coefficient_scaling": 2.0}}},
    "algos": {"ppo": learning_algo([60.0, 40.0], [50.0, 30.0], 1500.0),
              "mqf": learning_algo([97.0, 99.0], [110.0, 120.0], 750.0)},
    "random": {"mean": 11.3, "std": 33.0, "episodes": 40},
})


def test_learning_renders_the_table_settings_and_ranking():
    text = render_results.render("learning", LEARNING_RECORD)
    lines = text.splitlines()
    mqf, ppo = lines.index(next(x for x in lines if x.startswith("| MQF"))), lines.index(
        next(x for x in lines if x.startswith("| PPO")))
    assert mqf < ppo  # off-policy rows first, as in the README
    # 95% intervals by hand: t(1 dof) = 12.706 times the sample std over sqrt(2) seeds
    assert "| MQF, VDN (seeds: 97.0, 99.0) | **98.0 ± 1.0** [85.3, 110.7] | **115.0 ± 5.0** [51.5, 178.5] | 750 |" in text
    assert "| PPO, shared (seeds: 60.0, 40.0) | **50.0 ± 10.0** [-77.1, 177.1] | **40.0 ± 10.0** [-87.1, 167.1] | 1,500 |" \
        in text
    assert "| random actions | — | 11.3 ± 33.0 |  |" in text
    prose = " ".join(text.split())
    assert "200000 env steps (800000 agent-slot steps) per seed in 4 copies, seeds 0, 1" in prose
    assert "1000 sampled actions per bootstrap target in 8 sets" in prose
    assert "ranked by the return of the last 10% of training: MQF, PPO; by deterministic evaluation: MQF, PPO" in prose
    assert "PPO trains at the highest rate (2.0× MQF's env steps/s)" in prose


SOCCER_RECORD = record("soccer_offpolicy", {
    "settings": {"env_steps": 500000, "games": 30, "seed": 0, "reward_scale": 1000.0, "copies": 4,
                 "max_cycles_games": 500},
    "teams": {
        "maddpg": {"wins": 0, "draws": 30, "losses": 0, "goals_for": 0, "goals_against": 0, "facing_ball": 0.108,
                   "train": {"episodes": 2000, "return_first10": 0.1, "return_last10": 0.5,
                             "env_steps_per_s": 561.0, "wall_s": 900.0}},
        "random": {"wins": 0, "draws": 30, "losses": 0, "goals_for": 0, "goals_against": 0, "facing_ball": 0.016},
        "scripted": {"wins": 20, "draws": 10, "losses": 0, "goals_for": 20, "goals_against": 0, "facing_ball": 0.377},
    },
})


def test_soccer_offpolicy_renders_the_games():
    text = render_results.render("soccer_offpolicy", SOCCER_RECORD)
    assert "| MADDPG, discrete (critics on the state) | 0–30–0 | 0:0 | 10.8% | 561 |" in text
    assert "| scripted striker + goalkeeper | 20–10–0 | 20:0 | 37.7% |  |" in text
    prose = " ".join(text.split())
    assert "500000 env steps of training per learner in 4 copies, vector observations, seed 0, reward scale 1000" in prose
    assert "MADDPG: 0.100 → 0.500 over 2000 episodes" in prose


def test_soak_renders_its_counts_and_memory():
    row = {"steps": 1000, "episodes": 9, "schedule_changes": 10, "refused": 2, "refused_but_changed": 0,
           "exceptions": 0, "non_finite": 0, "physics_unstable": 1}
    text = render_results.render("soak", record("soak", {
        "settings": {"steps": 1000, "change_every": 100, "seed": 0, "warmup_steps": 50},
        "rows": {"faulty ant 2x4": row, "soccer rays, discrete": {**row, "exceptions": 3}},
        "rss_mb": {"start": 70.0, "end": 70.6, "growth": 0.6}, "max_rss_growth_mb": 50.0}))
    assert "| faulty ant 2x4 | 1000 | 9 | 10 | 2 | 0 | 0 | 1 |" in text
    assert "| soccer rays, discrete | 1000 | 9 | 10 | 2 | 3 | 0 | 1 |" in text
    prose = " ".join(text.split())
    assert "2000 env steps in all: 3 exceptions, non-finite values or refused schedules" in prose
    assert "70.0 MB after the warm-up and 70.6 MB at the end (+0.6 MB; the soak fails above 50 MB)" in prose


def test_maac_throughput_renders_costs_and_both_targets():
    rows = {"maac 2x4": (2, 60.0), "maac 4x2": (4, 90.0), "maac 8x1": (8, 210.0), "maddpg 4x2": (4, 40.0)}
    text = render_results.render("maac_throughput", record("maac_throughput", {
        "settings": {"batch": 1024, "width": 128, "updates": 30, "rounds": 5, "attend_heads": 4},
        "contenders": {n: {"agents": a, "ms_per_update": c} for n, (a, c) in rows.items()},
        "ratios": {"maac 4x2 / maddpg 4x2": ratio(2.25), "maac 8x1 / maac 2x4": ratio(2.9),
                   "maac 4x2 / maac 2x4": ratio(1.5)},
        "targets": {"maac 4x2 / maddpg 4x2": 1.5, "maac 8x1 / maac 2x4": 3.0}, "rounds": []}))
    assert "| maac 8x1 | 8 | 210.0 |" in text and "| maddpg 4x2 | 4 | 40.0 |" in text
    prose = " ".join(text.split())
    assert "MAAC 4x2 ≤ 1.5× MADDPG 4x2 (measured **2.25× (2.20–2.30)**: **not met**)" in prose
    assert "MAAC 8x1 ≤ 3× MAAC 2x4 (**2.90× (2.85–2.95)**: met)" in prose


def test_maac_throughput_renders_the_work_and_says_which_target_is_below_it():
    rows = {"maac 2x4": (2, 60.0, 2.7), "maac 4x2": (4, 90.0, 5.2), "maac 8x1": (8, 210.0, 10.2),
            "maddpg 4x2": (4, 40.0, 2.1)}
    text = render_results.render("maac_throughput", record("maac_throughput", {
        "settings": {"batch": 1024, "width": 128, "updates": 30, "rounds": 5, "attend_heads": 4},
        "contenders": {n: {"agents": a, "ms_per_update": c, "gflop_per_update": g} for n, (a, c, g) in rows.items()},
        "ratios": {"maac 4x2 / maddpg 4x2": ratio(2.25), "maac 8x1 / maac 2x4": ratio(2.9),
                   "maac 4x2 / maac 2x4": ratio(1.5)},
        "work_ratios": {"maac 4x2 / maddpg 4x2": 2.48, "maac 8x1 / maac 2x4": 2.5, "maac 4x2 / maac 2x4": 1.9},
        "targets": {"maac 4x2 / maddpg 4x2": 1.5, "maac 8x1 / maac 2x4": 3.0}, "rounds": []}))
    assert "| maac 8x1 | 8 | 210.0 | 10.20 |" in text
    prose = " ".join(text.split())
    assert "is 2.48× and 2.50× respectively" in prose
    assert "The target maac 4x2 / maddpg 4x2 ≤ 1.5× asks for less time than that work ratio" in prose
    assert "maac 8x1 / maac 2x4 ≤ 3× asks" not in prose


def test_onpolicy_throughput_renders_rates_ratios_and_targets():
    text = render_results.render("onpolicy_throughput", record("onpolicy_throughput", {
        "settings": {"partition": "4x2", "preset": "PAPER_R2", "copies": 4, "steps": 16000, "rounds": 3,
                     "ppo": {"n_steps": 256, "batch_size": 512, "n_epochs": 10},
                     "configs": {"happo": {"n_steps": 200, "hidden": "128,128,128"}}},
        "rates": {"SB3 PPO shared": 1000.0, "mappo": 900.0, "happo": 500.0, "hatrpo": 450.0},
        "ratios": {"mappo": ratio(0.9), "happo": ratio(0.5), "hatrpo": ratio(0.45)},
        "reference": "SB3 PPO shared", "targets": {"happo": 0.6, "mappo": 0.8}, "rounds": []}))
    assert "| HAPPO | 500 | 0.50× (0.45–0.55) |" in text and "| SB3 PPO shared | 1000 | 1 |" in text
    prose = " ".join(text.split())
    assert "HAPPO ≥ 0.6× SB3 PPO shared (**0.50× (0.45–0.55)**: **not met**)" in prose
    assert "MAPPO ≥ 0.8× SB3 PPO shared (**0.90× (0.85–0.95)**: met)" in prose
    assert "networks 128-128-128" in prose


def test_learning_names_the_mixers_and_the_on_policy_learners():
    import copy

    rec = copy.deepcopy(LEARNING_RECORD)
    mqf = rec["data"]["settings"]["configs"]["mqf"]
    rec["data"]["settings"]["configs"].update({"mqf_qmix": {**mqf, "mixer": "qmix"},
                                               "happo": {"n_steps": 200, "hidden": "128,128,128"},
                                               "hatrpo": {"n_steps": 200, "hidden": "128,128,128", "kl_threshold": 0.005}})
    rec["data"]["algos"].update({"mqf_qmix": learning_algo([90.0, 92.0], [95.0, 99.0], 700.0),
                                 "happo": learning_algo([80.0, 70.0], [75.0, 65.0], 900.0),
                                 "hatrpo": learning_algo([85.0, 75.0], [70.0, 60.0], 600.0)})
    text = render_results.render("learning", rec)
    assert "| MQF, QMIX (seeds: 90.0, 92.0) |" in text and "| HAPPO (seeds: 80.0, 70.0) |" in text
    prose = " ".join(text.split())
    assert "ranked by the return of the last 10% of training: MQF (VDN), MQF (QMIX), HATRPO, HAPPO, PPO" in prose
    assert "HAPPO, HATRPO at HARL's MaMuJoCo defaults: rollouts of 200 steps of each copy, networks 128-128-128, " \
           "HATRPO's KL bound 0.005" in prose


def test_learning_says_which_runs_were_reused():
    import copy

    rec = copy.deepcopy(LEARNING_RECORD)
    for algo, runs in (("ppo", ["out/faulty_ant-v0__ppo__0__20261214-231543", "out/faulty_ant-v0__ppo__1__20261215-020349"]),
                       ("mqf", ["out/faulty_ant-v0__mqf__0__20261215-001159", "out/faulty_ant-v0__mqf__1__20261215-030000"])):
        rec["data"]["algos"][algo]["runs"] = runs
    rec["data"]["settings"]["reused_runs"] = ["out/faulty_ant-v0__ppo__0__20261214-231543",
                                              "out/faulty_ant-v0__mqf__0__20261215-001159",
                                              "out/faulty_ant-v0__ppo__1__20261215-020349"]
    prose = " ".join(render_results.render("learning", rec).split())
    assert ("3 of the 4 runs were trained by earlier invocations with the same configuration and taken as they were "
            "(`--reuse`), started between 2026-12-14 23:15 and 2026-12-15 02:03") in prose


def test_mutation_renders_counts_per_learner_totals_survivors_and_reasons():
    mutants = [
        {"id": "happo-no-factor", "learner": "happo", "file": "baselines/happo.py", "line": 70, "status": "killed"},
        {"id": "happo-own-ratio", "learner": "happo", "file": "baselines/happo.py", "line": 71, "status": "survived"},
        {"id": "qmix-x", "learner": "qmix", "file": "baselines/mqf.py", "line": 9, "status": "equivalent",
         "reason": "the two orders sum the same terms"},
        {"id": "new-row", "learner": "zeta", "file": "baselines/z.py", "line": 1, "status": "killed"},
    ]
    summary = {"happo": {"killed": 1, "survived": 1, "equivalent": 0, "total": 2},
               "qmix": {"killed": 0, "survived": 0, "equivalent": 1, "total": 1},
               "zeta": {"killed": 1, "survived": 0, "equivalent": 0, "total": 1}}
    text = render_results.render_mutation({"data": {"settings": {"jobs": 2}, "seconds": 90.0, "summary": summary,
                                                    "mutants": mutants}})
    lines = text.splitlines()
    assert "| MQF, QMIX | 1 | 0 | 1 | 0 |" in lines and "| HAPPO | 2 | 1 | 0 | 1 |" in lines
    assert lines.index("| MQF, QMIX | 1 | 0 | 1 | 0 |") < lines.index("| HAPPO | 2 | 1 | 0 | 1 |") \
        < lines.index("| zeta | 1 | 1 | 0 | 0 |")  # the docs' order, unknown rows last
    assert "| **all** | **4** | **2** | **1** | **1** |" in lines
    assert "applied 3 declared one-line bugs" in " ".join(lines) and "1.5 minutes with 2 workers" in " ".join(lines)
    assert "* `happo-own-ratio` — `baselines/happo.py:71`" in lines
    assert "* `qmix-x` — the two orders sum the same terms" in lines
    assert "happo-no-factor" not in text  # a killed mutant is counted, not listed
