"""Soccer self-play through the CLI at equal learner slots (issue 32's target: ≥ 0.9× the same
training with every agent a slot).

Two ``python -m baselines train --algo ppo --env-id soccer_twos-v0`` runs, each in a fresh
process pinned to one core with one torch thread, alternating round by round:

* **every agent a slot**: ``--n-envs 4``, all four players of each copy learner slots (16);
* **self-play**: ``--n-envs 8 --self-play``, the blue players learner slots (16) and purple played
  by the pool of the learner's snapshots (one batched forward per step).

Both train the same PPO (``--algo-n-steps 256 --algo-batch-size 256``, SB3's other defaults) on
16 slots, so their rollouts and updates are the same size; self-play simulates twice the copies
and plays the opponents besides. A rate is the run's learner slot steps over its training wall
time (``summary.txt``); the ratio is self-play's over the reference's, paired within rounds.
Both runs train the same number of learner slot steps (``--slot-steps``).

Usage: ``python benchmarks/selfplay_cli.py [--obs-type rays] [--slot-steps 65536] [--rounds 3]``
(writes ``benchmarks/results/selfplay_cli.json``).
"""

from __future__ import annotations

import argparse
import re
import sys

from results import REPO, paired_ratio, write_result
from training_throughput import commit_of, run_cli, summary_of

SUMMARY = re.compile(r"slot steps: (\d+);.*wall time: ([0-9.]+) s")
CONTENDERS = {"every agent a slot": ("--n-envs", "4"), "self-play": ("--n-envs", "8", "--self-play")}
#: learner slots in each copy
SLOTS_PER_COPY = {"every agent a slot": 4, "self-play": 2}
TARGET = 0.9


def run_once(options: tuple[str, ...], env_steps: int, obs_type: str, python: str) -> dict:
    """One CLI run: its learner slot steps, wall time and their rate."""
    def arguments(runs: str) -> list[str]:
        return ["train", "--algo", "ppo", "--env-id", "soccer_twos-v0", "--env-kwargs", f'{{"obs_type": "{obs_type}"}}',
                *options, "--total-timesteps", str(env_steps), "--algo-n-steps", "256", "--algo-batch-size", "256",
                "--eval-episodes", "1", "--runs-dir", runs, "--run-name", "run", "--seed", "0", "--no-progress",
                "--torch-threads", "1"]

    def read(run_dir: str) -> dict:
        found = SUMMARY.search(summary_of(run_dir))
        slots, wall = int(found.group(1)), float(found.group(2))
        return {"slot_steps": slots, "wall": wall, "rate": slots / wall}

    return run_cli(REPO, arguments, read, 1, python, " ".join(options))


def main(argv=None):
    parser = argparse.ArgumentParser(description="Soccer self-play through the CLI against every agent a slot.")
    parser.add_argument("--obs-type", default="rays", choices=("rays", "vector"))
    parser.add_argument("--slot-steps", type=int, default=65_536, help="learner slot steps of each run")
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--python", default=sys.executable)
    parser.add_argument("--no-write", action="store_true")
    args = parser.parse_args(argv)
    rounds = []
    for r in range(args.rounds):
        row = {}
        for name, options in CONTENDERS.items():
            # --total-timesteps counts each copy's steps: a step of a copy is 4 or 2 learner slot steps
            found = run_once(options, args.slot_steps // SLOTS_PER_COPY[name], args.obs_type, args.python)
            row[name] = found
            print(f"round {r + 1}: {name:<20} {found['rate']:8.0f} learner slot steps/s "
                  f"({found['slot_steps']} in {found['wall']:.1f} s)", flush=True)
        rounds.append(row)
    rates = [{name: found["rate"] for name, found in row.items()} for row in rounds]
    ratio = paired_ratio(rates, "self-play", "every agent a slot")
    print(f"self-play / every agent a slot = {ratio['median']:.2f}x [{ratio['min']:.2f}, {ratio['max']:.2f}] "
          f"(target >= {TARGET}x)")
    data = {"settings": {"obs_type": args.obs_type, "slot_steps": args.slot_steps, "rounds": args.rounds,
                         "ppo": {"n_steps": 256, "batch_size": 256}, "cores": 1, "commit": commit_of(REPO)},
            "unit": "learner slot steps/s", "contenders": {k: " ".join(v) for k, v in CONTENDERS.items()},
            "rounds": rounds, "ratio": ratio, "target": TARGET}
    if not args.no_write:
        print("wrote", write_result("selfplay_cli", data))
    return data


if __name__ == "__main__":
    main()
