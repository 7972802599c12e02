"""An experiment whose trials continue one another, at ``--jobs 2``: this tree against a base tree
(issue 32's experiment throughput).

One seed of ``experiment malfunction`` (MAPPO, faulty ant 4x2 ``PAPER_R2``, ``T`` env steps, the
fault at ``N``): the healthy run, the leg dead from the start for each leg (independent trials of
``T`` steps) and the two continuations of the healthy run's checkpoint at ``N``. Handed out a wave
at a time (the base: ``baselines.experiment`` before its ready-first search algorithm), the
continuations wait for the slowest trial of the first wave; handed out as soon as the healthy run
is done (this tree), one of them runs beside the last from-start trial. Each round runs the whole
command (Ray's start included) from each tree in turn, in a fresh root; the ratio is the base's
wall time over this tree's, paired within rounds (``results.paired_ratio`` over rates).

Usage: ``python benchmarks/experiment_scheduling.py --base /tmp/base [--steps 24000 --fault-step
16000] [--rounds 2]`` (``--base``: a worktree of the commit to compare with; writes
``benchmarks/results/experiment_scheduling.json``).
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time

from results import REPO, paired_ratio, write_result
from training_throughput import commit_of


def run_once(tree: str, steps: int, fault: int) -> float:
    """Wall seconds of the whole command from ``tree`` (its own working directory and path)."""
    with tempfile.TemporaryDirectory(prefix="sched_") as root:
        command = [sys.executable, "-m", "baselines", "experiment", "malfunction", "--algos", "mappo", "--seeds", "0",
                   "--steps", str(steps), "--fault-steps", str(fault), "--transfer-steps", str(steps - fault),
                   "--jobs", "2", "--root", root, "--no-report"]
        env = {**os.environ, "PYTHONPATH": tree, "OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}
        start = time.perf_counter()
        done = subprocess.run(command, cwd=tree, env=env, capture_output=True, text=True)
        wall = time.perf_counter() - start
        if done.returncode != 0 or done.stdout.count("finished") != 5:
            raise RuntimeError(f"{tree}: {(done.stdout + done.stderr).strip().splitlines()[-1:]}")
    return wall


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--base", required=True, help="a worktree of the commit to compare with")
    parser.add_argument("--steps", type=int, default=24_000)
    parser.add_argument("--fault-step", type=int, default=16_000)
    parser.add_argument("--rounds", type=int, default=2)
    parser.add_argument("--no-write", action="store_true")
    args = parser.parse_args(argv)
    rounds = []
    for k in range(args.rounds):
        row = {}
        for name, tree in (("base", os.path.abspath(args.base)), ("now", REPO)):
            row[name] = run_once(tree, args.steps, args.fault_step)
            print(f"round {k + 1}, {name}: {row[name]:.1f} s", flush=True)
        rounds.append(row)
    rates = [{name: 1.0 / wall for name, wall in row.items()} for row in rounds]
    ratio = paired_ratio(rates, "now", "base")
    print(f"the experiment's wall time, base over now: {ratio['median']:.2f}x [{ratio['min']:.2f}, {ratio['max']:.2f}]")
    data = {"settings": {"experiment": "malfunction", "algo": "mappo", "seeds": [0], "steps": args.steps,
                         "fault_step": args.fault_step, "jobs": 2, "rounds": args.rounds, "base": args.base,
                         "base_commit": commit_of(os.path.abspath(args.base)), "commit": commit_of(REPO)},
            "unit": "wall seconds of the whole command", "rounds": rounds, "speedup": ratio}
    if not args.no_write:
        print("wrote", write_result("experiment_scheduling", data))
    return data


if __name__ == "__main__":
    main()
