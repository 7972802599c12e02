"""The robustness benchmark's baseline: fault-aware training against healthy training.

For each learner and seed, two runs of the same budget on faulty ant 4x2 ``PAPER_R2``: healthy,
and fault-aware (``--fault-pool standard:train``: every episode one condition of the suite's
``train`` split). Every final policy, and the package's pretrained faulty-ant policies, is then
scored on the held-out ``test`` split (``python -m baselines robustness``); per learner, the
robustness scores of the two arms are compared paired by seed (the exact sign-flip test of
:mod:`baselines.stats`, Holm-corrected across the learners), and the healthy returns too (what
fault-aware training costs when nothing breaks). ``--leaderboard-learners`` adds other learners,
trained healthy at the same budget and only scored (the leaderboard's other rows).

Runs are skipped when their final checkpoint exists (a sitting continues the last); the results
go to ``benchmarks/results/robustness_study.json`` and the page ``docs/results/robustness.md``
(``--render`` alone re-renders it from the results file).

Usage::

    python benchmarks/robustness_study.py [--learners mappo happo] [--seeds 0 1 2 3 4] [--steps 200000]
        [--root runs/robustness_study] [--episodes 10] [--jobs 1]
"""

from __future__ import annotations

import argparse
import concurrent.futures
import dataclasses
import json
import os
import subprocess
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
sys.path.insert(0, HERE)
sys.path.insert(0, ROOT)
from results import RESULTS_DIR, write_result  # noqa: E402

ARMS = {"healthy": [], "fault-aware": ["--fault-pool", "standard:train"]}
PRETRAINED = ("pretrained:mappo-ant-4x2", "pretrained:mappo-ant-4x2-leg1-dead")
PAGE = os.path.join(ROOT, "docs", "results", "robustness.md")


def run_dir(root: str, algo: str, arm: str, seed: int) -> str:
    return os.path.join(root, f"{algo}__{arm}__s{seed}")


def train(root: str, algo: str, arm: str, seed: int, steps: int) -> str:
    """Train one run unless its final checkpoint exists; its final checkpoint's path."""
    final = os.path.join(run_dir(root, algo, arm, seed), "checkpoints", "final.zip")
    if os.path.isfile(final):
        return final
    command = [sys.executable, "-m", "baselines", "train", "--algo", algo, "--preset", "PAPER_R2", "--env-kwargs",
               '{"partition": "4x2"}', "--total-timesteps", str(steps), "--seed", str(seed), "--runs-dir", root,
               "--run-name", os.path.basename(run_dir(root, algo, arm, seed)), "--no-progress", "--torch-threads", "1",
               *ARMS[arm]]
    subprocess.run(command, check=True, cwd=ROOT, stdout=subprocess.DEVNULL, env={**os.environ, "OMP_NUM_THREADS": "1"})
    return final


def compare(policies: list[dict], learners, seeds) -> dict:
    """Per learner: fault-aware minus healthy, paired by seed, on the robustness score and on the
    healthy return; Holm over the learners' score comparisons."""
    from baselines import stats

    by = {(p["learner"], p["seed"]): p for p in policies if "seed" in p}
    tests, out = {}, {}
    for algo in learners:
        pairs = [(by.get((f"{algo} (fault-aware)", s)), by.get((f"{algo} (healthy)", s))) for s in seeds]
        pairs = [(a, h) for a, h in pairs if a and h and a["score"] is not None and h["score"] is not None]
        if len(pairs) < 2:
            continue
        score = stats.paired([a["score"] for a, _ in pairs], [h["score"] for _, h in pairs])
        healthy = stats.paired([a["healthy"]["mean_return"] for a, _ in pairs], [h["healthy"]["mean_return"] for _, h in pairs])
        tests[algo] = score
        out[algo] = {"seeds": len(pairs), "score": dataclasses.asdict(score), "healthy_return": dataclasses.asdict(healthy)}
    verdicts = stats.decide(tests, alpha=0.05) if tests else {}
    for algo, verdict in verdicts.items():
        out[algo]["verdict"] = verdict.verdict
        out[algo]["adjusted_p"] = verdict.adjusted_p
    return out


def render(record: dict, page: str = PAGE) -> str:
    from baselines.robustness_render import render as render_page

    data = record["data"]
    out = os.path.dirname(page)
    os.makedirs(out, exist_ok=True)
    policies = [{**p, "policy": p["policy"] if "seed" not in p else f"{p['learner'].split(' ')[0]}-"
                 f"{'fault-aware' if 'fault-aware' in p['learner'] else 'healthy'}-s{p['seed']}"}
                for p in data["robustness"]["policies"]]  # short names, not the machine's paths
    result = {**data["robustness"], "policies": policies}
    path = render_page(result, out)  # writes robustness.md there; the study section is added below
    if os.path.basename(page) != "robustness.md":
        os.replace(path, page)
        path = page
    lines = open(path).read().split("\n")
    s = data["settings"]
    study = ["## Fault-aware training against healthy training", "",
             f"Each learner trained {s['steps']:,} env steps per run on faulty ant 4x2 `PAPER_R2`, seeds "
             f"{', '.join(map(str, s['seeds']))}: healthy, and fault-aware (`--fault-pool standard:train`: each "
             "episode one condition of the suite's train split); every final policy scored on the held-out test split. "
             "Fault-aware minus healthy, paired by seed (exact sign-flip test, 95% bootstrap interval; Holm across "
             "the learners):", "",
             "| learner | seeds | robustness score: difference [95% interval] | p (Holm) | verdict | healthy return: "
             "difference [95% interval] |", "|---|---|---|---|---|---|"]
    for algo, c in data["comparison"].items():
        sc, hr = c["score"], c["healthy_return"]
        adjusted = "—" if c.get("adjusted_p") is None else f"{c['adjusted_p']:.3f}"
        study.append(f"| {algo} | {c['seeds']} | {sc['effect']:+.3f} [{sc['low']:+.3f}, {sc['high']:+.3f}] | "
                     f"{adjusted} | {c.get('verdict', '—')} | {hr['effect']:+.1f} [{hr['low']:+.1f}, {hr['high']:+.1f}] |")
    study += ["", f"Compute: {data['compute']['train_seconds'] / 3600:.2f} h of training, "
              f"{data['compute']['score_seconds'] / 60:.1f} min of scoring ({record['machine'].get('cpu', '')}, "
              f"{s['jobs']} at once). Written by `{record['command']}`.", ""]
    at = lines.index("## Return against severity") if "## Return against severity" in lines else len(lines)
    with open(path, "w") as f:
        f.write("\n".join(lines[:at] + study + lines[at:]))
    return path


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--learners", nargs="+", default=["mappo", "happo"])
    parser.add_argument("--seeds", nargs="+", type=int, default=[0, 1, 2, 3, 4])
    parser.add_argument("--steps", type=int, default=200_000)
    parser.add_argument("--root", default=os.path.join(ROOT, "runs", "robustness_study"))
    parser.add_argument("--leaderboard-learners", nargs="*", default=[],
                        help="more learners, trained healthy only, for the leaderboard (not compared)")
    parser.add_argument("--leaderboard-seeds", nargs="+", type=int, default=[0])
    parser.add_argument("--episodes", type=int, default=10)
    parser.add_argument("--jobs", type=int, default=1)
    parser.add_argument("--render", action="store_true", help="only re-render the page from the results file")
    parser.add_argument("--results-dir", default=RESULTS_DIR)
    parser.add_argument("--page", default=PAGE, help="the page's path (its figures go beside it)")
    args = parser.parse_args(argv)
    if args.render:
        with open(os.path.join(args.results_dir, "robustness_study.json")) as f:
            print(f"wrote {render(json.load(f), args.page)}")
        return 0
    import time

    jobs = [(a, arm, s) for s in args.seeds for a in args.learners for arm in ARMS]
    jobs += [(a, "healthy", s) for s in args.leaderboard_seeds for a in args.leaderboard_learners
             if (a, "healthy", s) not in jobs]
    started = time.perf_counter()
    with concurrent.futures.ThreadPoolExecutor(args.jobs) as pool:
        finals = dict(zip(jobs, pool.map(lambda j: train(args.root, j[0], j[1], j[2], args.steps), jobs)))
    train_seconds = time.perf_counter() - started
    from baselines import robustness

    started = time.perf_counter()
    specs = [*PRETRAINED, *(finals[j] for j in jobs)]
    labels = ["mappo (pretrained)", "mappo (pretrained, trained with leg_1 dead)",
              *(f"{a} ({arm})" for a, arm, _ in jobs)]
    names = [*PRETRAINED, *(f"{a}-{arm}-s{s}" for a, arm, s in jobs)]
    result = robustness.run(specs, split="test", episodes=args.episodes, seed=0, out=os.path.join(args.root, "score"),
                            labels=labels, names=names)
    for record, job in zip(result["policies"][len(PRETRAINED):], jobs):
        record["seed"] = job[2]
    score_seconds = time.perf_counter() - started
    data = {"settings": {"learners": args.learners, "seeds": args.seeds, "steps": args.steps, "episodes": args.episodes,
                         "leaderboard_learners": args.leaderboard_learners, "leaderboard_seeds": args.leaderboard_seeds,
                         "jobs": args.jobs, "task": "faulty_ant-v0 4x2 PAPER_R2"},
            "robustness": result, "comparison": compare(result["policies"], args.learners, args.seeds),
            "compute": {"train_seconds": round(train_seconds, 1), "score_seconds": round(score_seconds, 1)}}
    path = write_result("robustness_study", data, args.results_dir)
    with open(path) as f:
        print(f"wrote {path} and {render(json.load(f), args.page)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
