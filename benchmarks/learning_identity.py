"""Does a learner learn exactly as the code before the throughput work did? (issue 32's "learning
unchanged", checked bit for bit before any statistics.)

For each learner, the same training command — ``python -m baselines train --algo A`` on faulty
ant 4x2 ``PAPER_R2``, 4 copies, seed 0, one thread (``training_throughput.py``'s runs, with
``--eval-episodes 3``) — is run in this tree and in ``--base`` (a worktree of the code before the
work), each in a fresh process. The two runs' every episode return (``episodes.csv``, printed to
17 significant digits) and their final deterministic evaluation are compared **exactly**: one
action that differs anywhere after the first update changes a return. A learner whose runs are
identical learns as before by construction, and its learning benchmark needs no re-run; one that
differs is listed with its first differing episode, and its learning benchmark (3 seeds, 200k env
steps) must then land inside the earlier intervals.

A learner that differs on purpose (different arithmetic for the same algorithm) has its learning
benchmark re-run (``learning.py --algos A --seeds 0 1 2 --name learning_A``); ``--relearned
learning_A`` then compares that run's means over seeds, of the last 10% of training returns and of
the final evaluation, with the 95% t-intervals of the earlier ``learning.json`` seeds' means.

Usage: ``python benchmarks/learning_identity.py --base /tmp/base [--algos ...] [--steps 4000]
[--relearned learning_hatrpo]`` (writes ``benchmarks/results/learning_identity.json``).
"""

from __future__ import annotations

import argparse
import csv
import json
import math
import os
import re
import statistics
import sys

from results import REPO, RESULTS_DIR, write_result
from training_throughput import ALGOS, OFF_POLICY, commit_of, run_cli, summary_of, train_args

EVAL = re.compile(r"eval \[current\]: (\S+) ")


def run(tree: str, algo: str, steps: int, python: str) -> dict:
    """One run in ``tree``: its episode returns (as written) and its final evaluation."""
    def read(run_dir: str) -> dict:
        with open(os.path.join(run_dir, "episodes.csv")) as f:
            returns = [row["return"] for row in csv.DictReader(f)]
        found = EVAL.search(summary_of(run_dir))
        return {"returns": returns, "eval": found.group(1) if found else None}

    return run_cli(tree, lambda runs: train_args(algo, steps, runs, eval_episodes=3), read, 1, python, algo)


def compare(now: dict, base: dict) -> dict:
    """Identical or not, and where the two runs first part."""
    first = next((i for i, (a, b) in enumerate(zip(now["returns"], base["returns"])) if a != b), None)
    if first is None and len(now["returns"]) != len(base["returns"]):
        first = min(len(now["returns"]), len(base["returns"]))
    identical = first is None and now["eval"] == base["eval"]
    return {"identical": identical, "episodes": len(now["returns"]), "first_difference": first,
            "eval_now": now["eval"], "eval_base": base["eval"]}


def interval(values) -> list[float]:
    """The 95% t-interval of the mean of ``values`` (one per seed)."""
    from scipy import stats

    values = [float(v) for v in values]
    mean, n = statistics.fmean(values), len(values)
    half = stats.t.ppf(0.975, n - 1) * statistics.stdev(values) / math.sqrt(n) if n > 1 else math.inf
    return [float(mean - half), float(mean + half)]


def relearned(rows: list[dict], names: list[str], earlier: str = "learning") -> dict:
    """For each learner that no longer runs bit for bit as before: its learning benchmark re-run
    (``benchmarks/results/<name>.json`` of ``learning.py --name``) against the earlier one
    (``learning.json``): the new mean over seeds of the last 10% of training returns and of the
    final evaluation, each inside the earlier seeds' 95% interval of the mean or not."""
    def read(name):
        with open(os.path.join(RESULTS_DIR, f"{name}.json")) as f:
            return json.load(f)

    before = read(earlier)["data"]["algos"]
    found = {}
    for name in names:
        for algo, now in read(name)["data"]["algos"].items():
            if algo not in before or not any(r["algo"] == algo and not r["identical"] for r in rows):
                continue
            found[algo] = {"file": name, "seeds": len(now["eval"]), "earlier_seeds": len(before[algo]["eval"]),
                           "earlier_file": earlier}
            for key in ("last10", "eval"):
                lo, hi = interval(before[algo][key])
                mean = statistics.fmean(now[key])
                found[algo][key] = {"mean": mean, "earlier_mean": statistics.fmean(before[algo][key]),
                                    "earlier_interval": [lo, hi], "inside": bool(lo <= mean <= hi)}
    return found


def main(argv=None):
    parser = argparse.ArgumentParser(description="Each learner's run, this tree against a base tree, bit for bit.")
    parser.add_argument("--base", required=True, help="a worktree of the code before the work")
    parser.add_argument("--algos", nargs="+", default=list(ALGOS), choices=ALGOS)
    parser.add_argument("--steps", type=int, default=4_000, help="env steps of an on-policy or PPO run")
    parser.add_argument("--off-policy-steps", type=int, default=2_000, help="env steps of an off-policy run")
    parser.add_argument("--python", default=sys.executable)
    parser.add_argument("--relearned", nargs="*", default=[],
                        help="learning.py result files (names in benchmarks/results/) re-run for the learners that "
                             "differ, compared with learning.json's intervals")
    parser.add_argument("--no-write", action="store_true")
    args = parser.parse_args(argv)
    base = os.path.abspath(args.base)
    rows = []
    for algo in args.algos:
        steps = args.off_policy_steps if algo in OFF_POLICY else args.steps
        row = {"algo": algo, "steps": steps,
               **compare(run(REPO, algo, steps, args.python), run(base, algo, steps, args.python))}
        rows.append(row)
        where = "" if row["identical"] else f" (first differing episode: {row['first_difference']})"
        print(f"{algo:<8} {'identical' if row['identical'] else 'DIFFERS'}: {row['episodes']} episodes, "
              f"eval {row['eval_now']} vs {row['eval_base']}{where}", flush=True)
    again = relearned(rows, args.relearned)
    for algo, found in again.items():
        print(f"{algo:<8} re-run ({found['file']}, {found['seeds']} seeds): " + "; ".join(
            f"{key} {v['mean']:.2f} in [{v['earlier_interval'][0]:.2f}, {v['earlier_interval'][1]:.2f}]: "
            f"{'inside' if v['inside'] else 'OUTSIDE'}" for key in ("last10", "eval") for v in [found[key]]))
    if not args.no_write:
        print("wrote", write_result("learning_identity", {
            "settings": {"steps": args.steps, "off_policy_steps": args.off_policy_steps, "base": base,
                         "base_commit": commit_of(base), "commit": commit_of(REPO)},
            "rows": rows, "relearned": again}))
    return rows


if __name__ == "__main__":
    main()
