"""Training throughput through the CLI, this tree against another (today's code), in one session.

Each contender is one ``python -m baselines train`` run of faulty ant 4x2 ``PAPER_R2`` (4 copies,
``--total-timesteps`` env steps, one evaluation episode) in a fresh process, pinned to one core
(``taskset -c 0``, one torch and OpenMP thread: what one experiment trial gets) unless it is a
two-core contender. Its rate is the ``env steps/s`` the run's ``summary.txt`` reports (env steps
over the training loop's wall time, updates included). Every round runs every contender once,
the trees alternating; a ratio is the median over rounds of the two rates of one round
(``results.paired_ratio``).

``--base DIR`` is a checkout of the code to compare with (``git worktree add /tmp/base <commit>``:
the last commit before the change, so that "today" is measured, not remembered); it runs with its
own CLI options, this tree with ``--extra`` options added (e.g. ``--env-threads 2``).

Targets (issue 32), this tree over the base on one core: HAPPO and MAPPO >= 2x; HATRPO, MADDPG,
MQF and MAAC >= 1.5x; SB3 PPO (shared) >= 1.3x; one run on two cores >= 1.6x its one-core rate.

Usage: ``python benchmarks/training_throughput.py --base /tmp/base [--algos happo mappo ...]
[--steps 16000] [--rounds 2]`` (writes ``benchmarks/results/training_throughput.json``).
"""

from __future__ import annotations

import argparse
import os
import re
import shutil
import subprocess
import sys
import tempfile

from results import REPO, paired_ratio, write_result

ALGOS = ("happo", "mappo", "hatrpo", "maddpg", "mqf", "maac", "ppo")
TARGETS = {"happo": 2.0, "mappo": 2.0, "hatrpo": 1.5, "maddpg": 1.5, "mqf": 1.5, "maac": 1.5, "ppo": 1.3}
#: off-policy learners train far slower per env step: fewer steps keep a round short
OFF_POLICY = ("maddpg", "mqf", "maac")
#: ... and they learn from the 100th step of each copy (their default waits 10k-25k steps of random play)
OFF_POLICY_OPTIONS = ("--algo-learning-starts", "100")
RATE = re.compile(r"env steps/s: ([0-9.]+)")


def train_args(algo: str, steps: int, runs: str, eval_episodes: int = 1, threads: int = 1) -> list[str]:
    """The CLI arguments of one run of the training benchmarks: ``train --algo A`` on faulty ant
    4x2 ``PAPER_R2``, 4 copies, seed 0, into ``runs``/``run`` (off-policy learners learning from
    their 100th step)."""
    return ["train", "--algo", algo, "--env-id", "faulty_ant-v0", "--preset", "PAPER_R2", "--env-kwargs",
            '{"partition": "4x2"}', "--n-envs", "4", "--total-timesteps", str(steps), "--eval-episodes",
            str(eval_episodes), "--runs-dir", runs, "--run-name", "run", "--seed", "0", "--no-progress",
            "--torch-threads", str(threads), *(OFF_POLICY_OPTIONS if algo in OFF_POLICY else ())]


def run_cli(tree: str, arguments, read, cores: int = 1, python: str = sys.executable, what: str = ""):
    """``python -m baselines`` with ``arguments(runs)`` (the arguments, given a fresh runs
    directory) in ``tree``, in a fresh process with ``cores`` torch and OpenMP threads (one core:
    pinned to core 0, as one experiment trial); returns ``read(run_dir)``."""
    runs = tempfile.mkdtemp(prefix="benchmark_run_")
    command = [python, "-m", "baselines", *arguments(runs)]
    if cores == 1 and shutil.which("taskset"):
        command = ["taskset", "-c", "0", *command]
    env = {**os.environ, "OMP_NUM_THREADS": str(cores), "PYTHONPATH": tree, "MKL_NUM_THREADS": str(cores)}
    try:
        done = subprocess.run(command, cwd=tree, env=env, capture_output=True, text=True, timeout=3600)
        if done.returncode != 0:
            raise RuntimeError(f"{what or arguments(runs)[:3]} in {tree} failed: {done.stderr.strip().splitlines()[-1:]}")
        return read(os.path.join(runs, "run"))
    finally:
        shutil.rmtree(runs, ignore_errors=True)


def summary_of(run_dir: str) -> str:
    """The text of a run's ``summary.txt``."""
    with open(os.path.join(run_dir, "summary.txt")) as f:
        return f.read()


def run_once(tree: str, algo: str, steps: int, cores: int, extra: list[str], python: str) -> float:
    """One training run in ``tree``; its env steps/s from ``summary.txt``."""
    return run_cli(tree, lambda runs: [*train_args(algo, steps, runs, threads=cores), *extra],
                   lambda run: float(RATE.search(summary_of(run)).group(1)), cores, python, algo)


def commit_of(tree: str) -> str:
    """The commit checked out in ``tree`` (short hash, ``+`` when it has changes), or ``""``."""
    try:
        head = subprocess.run(["git", "-C", tree, "rev-parse", "--short", "HEAD"], capture_output=True, text=True,
                              check=True).stdout.strip()
        dirty = subprocess.run(["git", "-C", tree, "status", "--porcelain", "--untracked-files=no"],
                               capture_output=True, text=True, check=True).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return ""
    return head + ("+" if dirty else "")


def main(argv=None):
    parser = argparse.ArgumentParser(description="Training throughput through the CLI, this tree against a base tree.")
    parser.add_argument("--base", required=True, help="checkout of the code to compare with (a git worktree)")
    parser.add_argument("--algos", nargs="+", default=list(ALGOS), choices=ALGOS)
    parser.add_argument("--steps", type=int, default=16_000, help="env steps of an on-policy or PPO run")
    parser.add_argument("--off-policy-steps", type=int, default=4_000, help="env steps of an off-policy run")
    parser.add_argument("--rounds", type=int, default=2)
    parser.add_argument("--extra", default="", help="options added to this tree's runs (e.g. '--env-threads 1')")
    parser.add_argument("--two-cores", default="--env-threads 2",
                        help="options of this tree's two-core runs (HAPPO; '' to skip them)")
    parser.add_argument("--python", default=sys.executable)
    parser.add_argument("--no-write", action="store_true")
    args = parser.parse_args(argv)
    base = os.path.abspath(args.base)
    extra = args.extra.split()
    contenders = {}
    for algo in args.algos:
        steps = args.off_policy_steps if algo in OFF_POLICY else args.steps
        contenders[f"{algo} today"] = (base, algo, steps, 1, [])
        contenders[f"{algo} now"] = (REPO, algo, steps, 1, extra)
    if args.two_cores and "happo" in args.algos:
        contenders["happo now, 2 cores"] = (REPO, "happo", args.steps, 2, extra + args.two_cores.split())
    rounds = []
    for r in range(args.rounds):
        rates = {}
        for name, (tree, algo, steps, cores, options) in contenders.items():
            rates[name] = run_once(tree, algo, steps, cores, options, args.python)
            print(f"round {r + 1}: {name:<24} {rates[name]:8.0f} env steps/s", flush=True)
        rounds.append(rates)
    rows = []
    for algo in args.algos:
        ratio = paired_ratio(rounds, f"{algo} now", f"{algo} today")
        rows.append({"algo": algo, "today": max(r[f"{algo} today"] for r in rounds),
                     "now": max(r[f"{algo} now"] for r in rounds), "ratio": ratio, "target": TARGETS[algo]})
        print(f"{algo:<8} now / today = {ratio['median']:.2f}x  [{ratio['min']:.2f}, {ratio['max']:.2f}]  "
              f"(target >= {TARGETS[algo]}x)")
    two = None
    if "happo now, 2 cores" in contenders:
        two = paired_ratio(rounds, "happo now, 2 cores", "happo now")
        print(f"happo 2 cores / 1 core = {two['median']:.2f}x  (target >= 1.6x)")
    if not args.no_write:
        path = write_result("training_throughput", {
            "settings": {"steps": args.steps, "off_policy_steps": args.off_policy_steps, "rounds": args.rounds,
                         "base": base, "base_commit": commit_of(base), "commit": commit_of(REPO), "extra": args.extra,
                         "two_cores": args.two_cores},
            "unit": "env steps/s (summary.txt of the run)",
            "rows": rows, "two_cores": two, "rounds": rounds,
        })
        print(f"wrote {path}")


if __name__ == "__main__":
    main()
