"""Every committed learning and experiment result, also in marl-eval's raw-data JSON.

Writes ``benchmarks/results/marl_eval/<name>.json`` for each source in :data:`SOURCES` (the
benchmarks' results files and the committed archives) through :func:`baselines.marl_eval.export`,
which checks each against marl-eval's documented structure. ``tests/test_marl_eval.py`` checks that
the committed exports are what this script writes from the committed sources, so a result that
changes without its export fails the suite.

Usage: ``python benchmarks/marl_eval_exports.py`` (about 10 s).
"""

from __future__ import annotations

import os
import sys

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
OUT_DIR = os.path.join(REPO, "benchmarks", "results", "marl_eval")

#: export name -> source (relative to the repository)
SOURCES = {
    "learning": "benchmarks/results/learning.json",
    "learning_8x1": "benchmarks/results/learning_8x1.json",
    "learning_8x1_runs": "benchmarks/archives/learning_8x1.tar.gz",
    "learning_maddpg_obs": "benchmarks/results/learning_maddpg_obs.json",
    "healthy_curves": "benchmarks/results/healthy_curves.json",
    "healthy_curves_2m": "benchmarks/results/healthy_curves_2m.json",
    "healthy_curves_4m": "benchmarks/results/healthy_curves_4m.json",
    "anchor_curves": "benchmarks/results/anchor_curves.json",
    "robustness_study": "benchmarks/results/robustness_study.json",
    "experiments_cpu": "benchmarks/archives/experiments_cpu.tar.gz",
    "experiments_maddpg_600k": "benchmarks/archives/experiments_maddpg_600k.tar.gz",
    "experiments_plateau_happo": "benchmarks/archives/experiments_plateau_happo.tar.gz",
}


def export_all(out_dir: str = OUT_DIR) -> dict[str, str]:
    """Export every source into ``out_dir``; ``{name: path written}``."""
    sys.path.insert(0, REPO)
    from baselines.marl_eval import export

    os.makedirs(out_dir, exist_ok=True)
    written = {}
    for name, source in SOURCES.items():
        path = os.path.join(out_dir, f"{name}.json")
        export([os.path.join(REPO, source)], path)
        written[name] = path
    return written


def main() -> None:
    for name, path in export_all().items():
        print(f"{SOURCES[name]} -> {os.path.relpath(path, REPO)} ({os.path.getsize(path) / 1024:.0f} KB)")


if __name__ == "__main__":
    main()
