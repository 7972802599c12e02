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
