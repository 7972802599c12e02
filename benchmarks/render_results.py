"""Render the benchmark result files into the docs: no number there is typed by hand.

Reads every ``benchmarks/results/<name>.json`` (written by ``results.write_result``) and writes

* ``docs/results.md``: a section per benchmark — what it measured, its settings, the date, machine
  and command its file records, and its rates round by round;
* the README's marked blocks: the text between ``<!-- results:<name> -->`` and
  ``<!-- /results:<name> -->`` is replaced by that benchmark's rendering; the rest is untouched.

A benchmark gets a rendering by an entry in :data:`RENDERERS`: a function from its file's record
to Markdown (the table and the sentences that quote its numbers).

Usage: ``python benchmarks/render_results.py [--results DIR] [--readme README.md] [--docs docs/results.md]``
"""

from __future__ import annotations

import argparse
import glob
import json
import os
import re
import textwrap
from typing import Callable

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
MARKED = re.compile(r"(<!-- results:(?P<name>[\w-]+) -->\n).*?(<!-- /results:(?P=name) -->)", re.DOTALL)

#: contender names as the benchmarks print them -> as the docs write them
LABELS = {
    "raw mj_step x5 (physical limit)": "raw `mj_step` × 5 (physical limit)",
    "gymnasium Ant-v5 (1 agent)": "Gymnasium `Ant-v5` (1 agent)",
    "faulty_ant 2x4": "faulty ant 2x4",
    "faulty_ant 4x2": "faulty ant 4x2",
    "faulty_ant 8x1": "faulty ant 8x1",
    "faulty_ant 4x2 + dead(leg_1)": "faulty ant 4x2 + `dead(leg_1)`",
    "faulty_ant 4x2 + noisy(leg_2) + sensor_noise(leg_3)": "faulty ant 4x2 + `noisy(leg_2)` + `sensor_noise(leg_3)`",
    "faulty_ant 8x1 + dead(leg_1)": "faulty ant 8x1 + `dead(leg_1)`",
    "raw mj_step x5 + rays": "raw `mj_step` × 5 + rays",
    "soccer_twos rays": "soccer twos, rays",
    "soccer_twos vector": "soccer twos, vector",
    "soccer_twos rays + shaping": "soccer twos, rays + shaping",
    "soccer_twos rays + faults": "soccer twos, rays + 2 faults",
}


def label(name: str) -> str:
    return LABELS.get(name, name)


def table(header: list[str], rows: list[list], align: str = "") -> str:
    """A Markdown table; ``align`` has one letter per column, ``l`` or ``r`` (default: all ``l``)."""
    rules = "|" + "|".join("---:" if a == "r" else "---" for a in (align or "l" * len(header))) + "|"
    lines = ["| " + " | ".join(str(cell) for cell in line) + " |" for line in (header, *rows)]
    return "\n".join([lines[0], rules, *lines[1:]])


def paragraph(text: str) -> str:
    """``text`` wrapped to the README's 100 columns (never inside a word)."""
    return textwrap.fill(text, 100, break_long_words=False, break_on_hyphens=False)


def machine(record: dict) -> str:
    m = record["machine"]
    cpu = f"{m['cpu_count']} × {m['cpu']}" if m.get("cpu") else f"{m['cpu_count']} CPUs"
    return f"{cpu}, {m['platform']} (Python {m['python']}, MuJoCo {m['mujoco']}, NumPy {m['numpy']})"


def measured(record: dict) -> str:
    """When, where and how a result was measured, in one sentence."""
    return f"Measured on {record['date'][:10]}, on {machine(record)}, by `{record['command']}`"


def met(value: float, target: float, at_most: bool = False) -> str:
    return "met" if (value <= target if at_most else value >= target) else "**not met**"


def spread(ratio: dict, scale: float = 1.0, digits: int = 2) -> str:
    """``min–max`` of a paired ratio over the rounds."""
    return f"{scale * ratio['min']:.{digits}f}–{scale * ratio['max']:.{digits}f}"


def contender_table(data: dict, peer: str, ratio_digits: int) -> str:
    """Best-round rate, and the median ratios to the peer and the physical limit, per contender."""
    rows = []
    for name, row in data["contenders"].items():
        cells = [label(name), f"{row['best']:.0f}", f"{row['x_peer']['median']:.{ratio_digits}f}",
                 f"{100 * row['of_limit']['median']:.1f}"]
        rows.append([f"**{c}**" for c in cells] if name == data["ours"] else cells)
    return table(["contender", "steps/s (best round)", f"× {peer}", "% of physical limit"], rows, "lrrr")


def render_env_throughput(record: dict) -> str:
    data, settings = record["data"], record["data"]["settings"]
    ours, targets = data["contenders"][data["ours"]], data["targets"]
    x_peer, of_limit = ours["x_peer"], ours["of_limit"]
    costs = "; ".join(f"{label(c['faulted'])}: {100 * c['cost']:.1f}%" for c in data["fault_costs"])
    worst = max(c["cost"] for c in data["fault_costs"])
    how = (f"{measured(record)}: {settings['rounds']} rounds of {settings['steps']} steps (episodes of "
           f"{settings['episode_steps']}), every contender once per round, back to back. Steps/s is a "
           "contender's best round; a ratio is the median over rounds of the two rates measured in the same round.")
    verdict = (f"Targets: faulty ant 4x2 ≥ {targets['x_peer']:g}× MaMuJoCo 4x2 "
               f"(measured **{x_peer['median']:.2f}×**, "
               f"{spread(x_peer)} over the rounds: {met(x_peer['median'], targets['x_peer'])}) and "
               f"≥ {100 * targets['of_limit']:.0f}% of the physical limit (**{100 * of_limit['median']:.1f}%**, "
               f"{spread(of_limit, 100, 1)}%: {met(of_limit['median'], targets['of_limit'])}); an active fault "
               f"costs ≤ {100 * targets['fault_cost']:.0f}% of the same partition's rate without it ({costs}; "
               f"{met(worst, targets['fault_cost'], at_most=True)}).")
    return "\n\n".join([paragraph(how), contender_table(data, "MaMuJoCo 4x2", 2), paragraph(verdict)])


def render_soccer_throughput(record: dict) -> str:
    data, settings = record["data"], record["data"]["settings"]
    ours, targets, cost = data["contenders"][data["ours"]], data["targets"], data["step_cost_us"]
    x_peer, of_limit = ours["x_peer"], ours["of_limit"]
    how = (f"{measured(record)}: {settings['rounds']} rounds, each timing every contender once, back to back "
           f"({settings['steps']} steps each; dm_control {settings['peer_steps']}). Steps/s is a contender's "
           "best round; a ratio is the median over rounds of the two rates measured in the same round.")
    verdict = (f"Targets: soccer twos (rays) ≥ {targets['x_peer']:g}× dm_control soccer (measured "
               f"**{x_peer['median']:.1f}×**, {spread(x_peer, digits=1)} over the rounds: "
               f"{met(x_peer['median'], targets['x_peer'])}) and ≥ {100 * targets['of_limit']:.0f}% of the physical "
               f"limit (**{100 * of_limit['median']:.1f}%**, {spread(of_limit, 100, 1)}%: "
               f"{met(of_limit['median'], targets['of_limit'])}).")
    split = (f"A step of soccer twos (rays) takes {cost['step']:.0f} µs (medians over the rounds): "
             f"{cost['physics']:.0f} µs of physics (5 steps of 0.02 s), {cost['rays']:.0f} µs of rays "
             f"(`physics.rays()`: the four `mj_multiRay` calls and their tagging) and {cost['rest']:.0f} µs of "
             "the rest (Python and NumPy: actions, rules, rewards, observations).")
    return "\n\n".join([paragraph(how), contender_table(data, "dm_control soccer", 1), paragraph(verdict),
                        paragraph(split)])


#: benchmark name -> its rendering (for the README block and the docs section)
RENDERERS: dict[str, Callable[[dict], str]] = {
    "env_throughput": render_env_throughput,
    "soccer_throughput": render_soccer_throughput,
}


def read_results(results_dir: str) -> dict[str, dict]:
    """Every result file in ``results_dir``, by benchmark name."""
    records = {}
    for path in sorted(glob.glob(os.path.join(results_dir, "*.json"))):
        with open(path) as f:
            records[os.path.splitext(os.path.basename(path))[0]] = json.load(f)
    return records


def render(name: str, record: dict) -> str:
    if name not in RENDERERS:
        raise KeyError(f"no renderer for benchmark {name!r}; add one to RENDERERS (have: {', '.join(RENDERERS)})")
    return RENDERERS[name](record)


def rounds_table(data: dict) -> str:
    rounds = data["rounds"]
    header = ["contender", *(f"round {i + 1}" for i in range(len(rounds)))]
    return table(header, [[label(name), *(f"{r[name]:.0f}" for r in rounds)] for name in rounds[0]],
                 "l" + "r" * len(rounds))


def render_docs(records: dict[str, dict]) -> str:
    """``docs/results.md``: a section per benchmark that has a renderer."""
    parts = ["# Benchmark results", "",
             paragraph("Rendered by `python benchmarks/render_results.py` from `benchmarks/results/*.json`, "
                       "which each benchmark writes when it runs: edit neither by hand, rerun the benchmark.")]
    for name, record in records.items():
        if name not in RENDERERS:
            continue
        settings = record["data"].get("settings", {})
        parts += ["", f"## {name}", "", render(name, record), "",
                  paragraph("Settings: " + ", ".join(f"`{key}` = {value}" for key, value in settings.items()) + "."),
                  "", paragraph(f"Recorded {record['date']} on {machine(record)}; command: `{record['command']}`.")]
        if record["data"].get("rounds"):
            parts += ["", f"Rates per round ({record['data'].get('unit', 'per second')}):", "",
                      rounds_table(record["data"])]
    return "\n".join(parts) + "\n"


def render_markers(text: str, records: dict[str, dict]) -> str:
    """``text`` with every marked block replaced by its benchmark's rendering."""
    def replace(match):
        name = match["name"]
        if name not in records:
            raise KeyError(f"marker results:{name} has no result file {name}.json")
        return f"{match[1]}{render(name, records[name])}\n{match[3]}"

    return MARKED.sub(replace, text)


def main(argv=None):
    parser = argparse.ArgumentParser(description="Render benchmarks/results/*.json into the docs.")
    parser.add_argument("--results", default=os.path.join(REPO, "benchmarks", "results"))
    parser.add_argument("--readme", default=os.path.join(REPO, "README.md"))
    parser.add_argument("--docs", default=os.path.join(REPO, "docs", "results.md"))
    args = parser.parse_args(argv)
    records = read_results(args.results)
    with open(args.readme) as f:
        readme = render_markers(f.read(), records)  # rendered in full before a file is touched
    docs = render_docs(records)
    with open(args.docs, "w") as f:
        f.write(docs)
    with open(args.readme, "w") as f:
        f.write(readme)
    print(f"rendered {', '.join(records)} into {args.docs} and {args.readme}")


if __name__ == "__main__":
    main()
