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

Usage: ``python benchmarks/learning_identity.py --base /tmp/base [--algos ...] [--steps 4000]``
(writes ``benchmarks/results/learning_identity.json``).
"""

from __future__ import annotations

import argparse
import csv
import os
import re
import sys

from results import REPO, write_result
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


def main(argv=None):
    parser = argparse.ArgumentParser(description="Each learner's run, this tree against a base tree, bit for bit.")
    parser.add_argument("--base", required=True, help="a worktree of the code before the work")
    parser.add_argument("--algos", nargs="+", default=list(ALGOS), choices=ALGOS)
    parser.add_argument("--steps", type=int, default=4_000, help="env steps of an on-policy or PPO run")
    parser.add_argument("--off-policy-steps", type=int, default=2_000, help="env steps of an off-policy run")
    parser.add_argument("--python", default=sys.executable)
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
    if not args.no_write:
        print("wrote", write_result("learning_identity", {
            "settings": {"steps": args.steps, "off_policy_steps": args.off_policy_steps, "base": base,
                         "base_commit": commit_of(base), "commit": commit_of(REPO)},
            "rows": rows}))
    return rows


if __name__ == "__main__":
    main()
