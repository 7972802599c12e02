"""Healthy learning curves of report 001's learners, to choose a fault time past the plateau (issue 33).

Each run is one ``python -m baselines train`` of faulty ant 4x2 ``PAPER_R2`` (4 copies, the
experiments' setting) for ``--steps`` env steps, evaluated every ``--eval-every`` env steps on
``--eval-episodes`` deterministic episodes (the run driver's evaluation, ``evaluations.csv``),
one torch thread, ``--jobs`` runs at a time. Per learner and evaluation step: the IQM over seeds
of the mean evaluation return with its 95% stratified-bootstrap interval (rliable, through
:func:`baselines.report.iqm_ci`).

**Plateau** (:func:`plateau`): ``final`` is the mean IQM of the last fifth of the evaluation points;
the curve is *flat* when that mean is within ``tolerance`` (5%) of ``final`` of the fifth before
it, and its plateau step is then the first evaluation step whose IQM reaches 90% of ``final``.
A curve still rising at the end has no plateau ("not flat by T"): a longer run is needed.

``--task mamujoco`` is the external anchor instead (issue 33): the same learners on 4x2 with
Ant-v5's default reward and 1,000-step episodes (MaMuJoCo's standard task; no preset), written to
``benchmarks/results/anchor_curves.json`` beside :data:`HARL_2M`, the returns HARL's README
figure shows for MaMuJoCo Ant 4x2 at 2M env steps (Zhong et al. 2024, "Heterogeneous-Agent
Reinforcement Learning", JMLR; the values as issue 33 reads them off the figure). HARL ran
Ant-v2, whose reward differs from v5's in two ways that matter here: under MuJoCo 2.x
(mujoco-py) v2's contact forces were all zero (openai/gym#1541), so its contact cost and the
contact-force part of its observation were 0, where v5 charges ``5e-4 · Σ clip(cfrc_ext)²``; and
v2 paid the healthy reward on every step, which v5 pays only while healthy (Gymnasium PR #572's
changelog). Forward, control and healthy weights agree (1, 0.5, 1), so v5's returns should sit
near, and somewhat below, v2's for the same gait.

Runs already in the results file (same learner, seed, steps and evaluation grid) are kept and not
run again, so the study can be spread over sittings; the file is rewritten after every run.

Usage: ``python benchmarks/healthy_curves.py --algos happo maddpg --seeds 0 1 2 --steps 1000000
[--eval-every 40000] [--eval-episodes 20] [--jobs 2]`` (writes
``benchmarks/results/healthy_curves.json``).
"""

from __future__ import annotations

import argparse
import csv
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time

from results import REPO, RESULTS_DIR, write_result

ALGOS = ("happo", "hatrpo", "mappo", "maddpg", "mqf", "maac")
#: task -> (results name, train CLI env options)
TASKS = {
    "paper_r2": ("healthy_curves", ["--preset", "PAPER_R2", "--env-kwargs", '{"partition": "4x2"}']),
    "mamujoco": ("anchor_curves", ["--env-kwargs", '{"partition": "4x2", "max_cycles": 1000}']),
}
#: HARL's MaMuJoCo Ant 4x2 returns at 2M env steps (its README's figure, as issue 33 reads it)
HARL_2M = {"happo": 3000, "mappo": 2300, "hatrpo": 2200, "maddpg": 1500}


def train_once(algo: str, seed: int, steps: int, eval_every: int, episodes: int, task: str = "paper_r2") -> dict:
    """One healthy run; its evaluation curve ``{"steps": [...], "returns": [...]}`` and wall time."""
    runs = tempfile.mkdtemp(prefix="curve_")
    command = [sys.executable, "-m", "baselines", "train", "--algo", algo, "--env-id", "faulty_ant-v0",
               *TASKS[task][1], "--n-envs", "4",
               "--total-timesteps", str(steps), "--eval-every", str(eval_every), "--eval-episodes", str(episodes),
               "--runs-dir", runs, "--run-name", "run", "--seed", str(seed), "--no-progress", "--torch-threads", "1"]
    env = {**os.environ, "OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1", "PYTHONPATH": REPO}
    start = time.perf_counter()
    try:
        done = subprocess.run(command, cwd=REPO, env=env, capture_output=True, text=True)
        if done.returncode != 0:
            raise RuntimeError(f"{algo} seed {seed} failed: {done.stderr.strip().splitlines()[-1:]}")
        with open(os.path.join(runs, "run", "evaluations.csv")) as f:
            rows = [r for r in csv.DictReader(f) if r["condition"] == "current"]
    finally:
        shutil.rmtree(runs, ignore_errors=True)
    curve = {}
    for r in rows:  # the final evaluation repeats the last periodic one: keep one per step
        curve[int(r["env_step"])] = float(r["mean_return"])
    return {"steps": sorted(curve), "returns": [curve[s] for s in sorted(curve)],
            "seconds": round(time.perf_counter() - start, 1)}


def plateau(steps, values, tolerance: float = 0.05, reach: float = 0.9) -> dict:
    """The module docstring's rule on one curve (``steps`` increasing, ``values`` its IQMs)."""
    if len(steps) != len(values) or len(steps) < 10:
        raise ValueError(f"a curve needs at least 10 evaluation points, got {len(steps)}")
    fifth = max(1, len(values) // 5)
    final = sum(values[-fifth:]) / fifth
    before = sum(values[-2 * fifth:-fifth]) / fifth
    flat = abs(final - before) <= tolerance * abs(final)
    step = next((s for s, v in zip(steps, values) if v >= reach * final), None) if flat else None
    return {"final": final, "previous_fifth": before, "flat": bool(flat), "plateau_step": step}


def summarise(runs: list[dict]) -> dict:
    """Per learner: the IQM curve over seeds with intervals, and its plateau."""
    sys.path.insert(0, REPO)
    from baselines.report import iqm_ci

    out = {}
    # one curve per learner and length of run: "happo" for the longest, "happo@1000000" for others
    lengths = {}
    for r in runs:
        lengths.setdefault(r["algo"], set()).add(r["grid"]["total_steps"])
    for algo, total in sorted((a, t) for a, ts in lengths.items() for t in ts):
        mine = [r for r in runs if r["algo"] == algo and r["grid"]["total_steps"] == total]
        algo = algo if total == max(lengths[algo]) else f"{algo}@{total}"
        steps = sorted(set.intersection(*(set(r["steps"]) for r in mine)))
        points = []
        for s in steps:
            values = [r["returns"][r["steps"].index(s)] for r in mine]
            point, low, high = iqm_ci(values) if len(values) > 1 else (values[0], None, None)
            points.append({"step": s, "iqm": point, "low": low, "high": high})
        entry = {"seeds": sorted(r["seed"] for r in mine), "curve": points}
        if len(points) >= 10:
            entry["plateau"] = plateau([p["step"] for p in points], [p["iqm"] for p in points])
        out[algo] = entry
    return out


def versions() -> dict:
    import importlib.metadata as md

    return {name: md.version(name) for name in ("torch", "mujoco", "numpy", "gymnasium", "pettingzoo",
                                                "stable_baselines3", "pz_faultyrobots")}


def main(argv=None):
    parser = argparse.ArgumentParser(description="Healthy learning curves of the learners (issue 33).")
    parser.add_argument("--algos", nargs="+", default=["happo", "maddpg"], choices=ALGOS)
    parser.add_argument("--seeds", nargs="+", type=int, default=[0, 1, 2])
    parser.add_argument("--steps", type=int, default=1_000_000)
    parser.add_argument("--eval-every", type=int, default=40_000)
    parser.add_argument("--eval-episodes", type=int, default=20)
    parser.add_argument("--jobs", type=int, default=1)
    parser.add_argument("--task", default="paper_r2", choices=sorted(TASKS),
                        help="paper_r2 (default): the experiments' task; mamujoco: the external anchor")
    parser.add_argument("--results", default="", help="the results file's name (default: the task's, "
                                                       "healthy_curves or anchor_curves)")
    args = parser.parse_args(argv)
    name = args.results or TASKS[args.task][0]
    if args.steps < 10 * args.eval_every or args.eval_every <= 0:
        parser.error("--steps must hold at least 10 evaluations of --eval-every > 0 env steps")
    path = os.path.join(RESULTS_DIR, f"{name}.json")
    runs = []
    if os.path.exists(path):
        with open(path) as f:
            runs = json.load(f)["data"]["runs"]
    grid = {"total_steps": args.steps, "eval_every": args.eval_every, "eval_episodes": args.eval_episodes}
    have = {(r["algo"], r["seed"]) for r in runs if r["grid"] == grid}
    tasks = [(a, s) for a in args.algos for s in args.seeds if (a, s) not in have]

    def save():
        env = ("faulty_ant-v0 4x2 PAPER_R2, 4 copies" if args.task == "paper_r2" else
               "faulty_ant-v0 4x2, Ant-v5's default reward, 1,000-step episodes, 4 copies")
        data = {"settings": {"env": env, "task": args.task, **grid}, "versions": versions(), "runs": runs,
                "learners": summarise(runs)}
        if args.task == "mamujoco":
            data["harl_2m"] = HARL_2M
        write_result(name, data)

    import concurrent.futures

    with concurrent.futures.ProcessPoolExecutor(max_workers=args.jobs) as pool:
        futures = {pool.submit(train_once, a, s, args.steps, args.eval_every, args.eval_episodes, args.task): (a, s)
                   for a, s in tasks}
        for future in concurrent.futures.as_completed(futures):
            algo, seed = futures[future]
            runs.append({"algo": algo, "seed": seed, "grid": grid, **future.result()})
            print(f"{algo} seed {seed}: {runs[-1]['seconds']:.0f} s, last eval {runs[-1]['returns'][-1]:.1f}",
                  flush=True)
            save()
    if not tasks:
        save()
    for algo, entry in summarise(runs).items():
        print(algo, entry.get("plateau"))


if __name__ == "__main__":
    main()
