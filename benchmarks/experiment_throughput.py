"""Experiment throughput on Ray Tune: ``--trials`` trials one at a time, then two at once.

Each trial is an experiment trial as ``python -m baselines experiment`` runs it
(:func:`baselines.experiment.run_trials`): a healthy faulty ant 4x2 ``PAPER_R2`` run of
``--steps`` env steps of ``--algo`` (distinct seeds), then its evaluation rollouts, in a Ray
worker with one CPU and one torch thread. Measured in one invocation, on one local Ray started
once (its start-up time is reported apart):

* the trial throughput (trials per hour) with one trial at a time and with two at once, and their
  ratio (target: two at once ≥ 1.8× one at a time on 2 cores);
* Ray's overhead per trial: the wall time per trial with one at a time minus the time the trial
  spent inside :func:`baselines.experiment.train_trial` (training plus rollouts);
* the peer: the same trials in plain worker processes (``concurrent.futures``, spawned, one
  torch thread), one and two at once — what the machine itself gives two processes at once, so
  that Ray's share of a shortfall is visible.

Writes ``benchmarks/results/experiment_throughput.json``. Usage:
``python benchmarks/experiment_throughput.py [--trials 4] [--steps 20000] [--algo mappo]``
"""

from __future__ import annotations

import argparse
import concurrent.futures
import io
import multiprocessing
import json
import os
import shutil
import tempfile
import time

from results import write_result

from baselines import experiment as E


def _one_thread() -> None:
    os.environ["OMP_NUM_THREADS"] = "1"
    import torch

    torch.set_num_threads(1)


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--trials", type=int, default=4)
    parser.add_argument("--steps", type=int, default=20_000)
    parser.add_argument("--algo", default="mappo", choices=E.ALGOS)
    parser.add_argument("--results-dir", default=None)
    parser.add_argument("--compare", default=None,
                        help="experiment_throughput.json of the code before (run from a worktree of it just before, "
                             "with --results-dir elsewhere): its trials per hour go beside this run's")
    args = parser.parse_args(argv)
    before = None
    if args.compare:
        with open(args.compare) as f:
            before = json.load(f)
    import ray

    load_before = os.getloadavg()[0]
    start = time.time()
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False, configure_logging=False)
    ray_start = time.time() - start
    rows, plain = {}, {}
    for jobs, seed0 in ((1, 300), (2, 400)):  # the peer: plain processes, no Ray
        trials = [E.Trial(args.algo, seed0 + k, args.steps, eval_episodes=5) for k in range(args.trials)]
        root = tempfile.mkdtemp(prefix=f"exp_plain_{jobs}_")
        t0 = time.time()
        with concurrent.futures.ProcessPoolExecutor(jobs, mp_context=multiprocessing.get_context("spawn"),
                                                    initializer=_one_thread) as pool:
            inside = [r["wall_s"] for r in pool.map(E.train_trial, trials, [root] * len(trials))]
        wall = time.time() - t0
        plain[jobs] = {"wall_s": wall, "trials_per_hour": args.trials / wall * 3600, "trial_wall_s": inside}
        print(f"plain processes, {jobs} at once: {args.trials} trials in {wall:.1f} s; inside the trial "
              f"{sum(inside) / args.trials:.1f} s each", flush=True)
        shutil.rmtree(root)
    for jobs, seed0 in ((1, 100), (2, 200)):
        trials = {t.id: t for t in (E.Trial(args.algo, seed0 + k, args.steps, eval_episodes=5)
                                    for k in range(args.trials))}
        root = tempfile.mkdtemp(prefix=f"exp_throughput_{jobs}_")
        log = io.StringIO()
        t0 = time.time()
        result = E.run_trials(trials, root, jobs=jobs, out=log)
        wall = time.time() - t0
        if result["failed"]:
            raise RuntimeError(f"trials failed: {result['failed']}\n{log.getvalue()}")
        inside = [json.load(open(os.path.join(root, "trials", tid, "trial.json")))["wall_s"] for tid in trials]
        rows[jobs] = {"wall_s": wall, "trials_per_hour": args.trials / wall * 3600, "trial_wall_s": inside,
                      "overhead_per_trial_s": wall / args.trials * jobs - sum(inside) / args.trials}
        print(f"{jobs} at once: {args.trials} trials in {wall:.1f} s ({rows[jobs]['trials_per_hour']:.1f}/h); "
              f"inside the trial {sum(inside) / args.trials:.1f} s each", flush=True)
        shutil.rmtree(root)
    ray.shutdown()
    ratio = rows[2]["trials_per_hour"] / rows[1]["trials_per_hour"]
    plain_ratio = plain[2]["trials_per_hour"] / plain[1]["trials_per_hour"]
    overhead = rows[1]["overhead_per_trial_s"]
    print(f"two at once / one at a time: {ratio:.2f}x on Ray (target 1.8), {plain_ratio:.2f}x in plain processes; "
          f"Ray's overhead per trial {overhead:.1f} s; ray.init {ray_start:.1f} s")
    compared = None
    if before is not None:
        then = before["data"]["rows"]["2"]["trials_per_hour"]
        compared = {"date": before["date"], "command": before["command"], "rows": before["data"]["rows"],
                    "trials_per_hour_2": then, "x_before": rows[2]["trials_per_hour"] / then}
        print(f"two at once: {rows[2]['trials_per_hour']:.1f} trials/h, before {then:.1f}: "
              f"{compared['x_before']:.2f}x")
    kwargs = {} if args.results_dir is None else {"results_dir": args.results_dir}
    path = write_result("experiment_throughput", {
        "before": compared,
        "settings": {"trials": args.trials, "steps": args.steps, "algo": args.algo, "partition": "4x2",
                     "preset": "PAPER_R2", "n_envs": E.N_ENVS, "eval_episodes": 5},
        "ray_init_s": ray_start, "rows": {str(k): v for k, v in rows.items()}, "ratio": ratio, "target": 1.8,
        "plain": {str(k): v for k, v in plain.items()}, "plain_ratio": plain_ratio,
        "overhead_per_trial_s": overhead,
        "load_average_1min_before_after": [load_before, os.getloadavg()[0]],
    }, **kwargs)
    print(f"wrote {path}")


if __name__ == "__main__":
    main()
