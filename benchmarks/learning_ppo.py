"""Learning benchmark: PPO (shared policy) on faulty ant 4x2 ``PAPER_R2`` vs a random policy.

For each seed, trains ``python -m baselines``' PPO for ``--env-steps`` env steps (steps of one
env copy; SB3 counts ``4 ×`` as many, one per agent slot), then reports, over seeds, mean ±
spread (standard deviation) of

* the training return of the last 10% of episodes,
* the deterministic evaluation return (``--eval-episodes`` episodes),

next to a uniformly random policy's return on the same env and seeds, the training steps/s, and
writes the learning curve of all seeds (``learning_curve.png`` in ``--out``).

Usage: ``python benchmarks/learning_ppo.py [--env-steps 200000] [--seeds 0 1 2]``
"""

from __future__ import annotations

import argparse
import json
import os
import re
import time

import numpy as np

import pz_faultyrobots
from baselines import ppo
from baselines.common.config import EnvConfig, RunConfig
from baselines.common.plots import learning_curve
from baselines.common.run import read_csv
from pz_faultyrobots.faulty_ant_v0 import PAPER_R2


def random_returns(seeds, episodes: int) -> list[float]:
    """Mean-over-agents return of uniformly random actions, ``episodes`` per seed."""
    returns = []
    for seed in seeds:
        env = pz_faultyrobots.make("faulty_ant-v0", partition="4x2", **PAPER_R2)
        rng = np.random.default_rng(seed)
        env.reset(seed=seed)
        for _ in range(episodes):
            total = 0.0
            while env.agents:
                actions = {a: rng.uniform(-1, 1, 2) for a in env.agents}
                _, rewards, _, _, _ = env.step(actions)
                total += float(np.mean(list(rewards.values())))
            returns.append(total)
            env.reset()
    return returns


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--env-steps", type=int, default=200_000)
    parser.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    parser.add_argument("--n-envs", type=int, default=4)
    parser.add_argument("--eval-episodes", type=int, default=20)
    parser.add_argument("--out", default="runs/bench_learning_ppo")
    args = parser.parse_args(argv)
    os.makedirs(args.out, exist_ok=True)
    agents = 4
    config = ppo.PPOConfig(n_steps=256, batch_size=512, n_epochs=10)
    run_dirs, final, evals, rates = [], [], [], []
    for seed in args.seeds:
        env = EnvConfig(env_id="faulty_ant-v0", preset="PAPER_R2", env_kwargs={"partition": "4x2"}, n_envs=args.n_envs)
        run = RunConfig(total_timesteps=args.env_steps * agents, seed=seed, runs_dir=args.out, progress=False,
                        eval_episodes=args.eval_episodes)
        start = time.time()
        run_dir = ppo.train(config, env, run)
        elapsed = time.time() - start
        rows = read_csv(os.path.join(run_dir, "episodes.csv"))
        returns = np.array([float(r["return"]) for r in rows])
        tail = returns[-max(1, len(returns) // 10):]
        final.append(float(tail.mean()))
        evals.append(float(read_csv(os.path.join(run_dir, "evaluations.csv"))[-1]["mean_return"]))
        summary = open(os.path.join(run_dir, "summary.txt")).read()
        rates.append(float(re.search(r"steps/s: (\d+)", summary).group(1)))
        run_dirs.append(run_dir)
        print(f"seed {seed}: last-10% return {final[-1]:.2f}, eval {evals[-1]:.2f}, "
              f"{rates[-1]:.0f} slot-steps/s, {elapsed:.0f} s ({run_dir})", flush=True)
    random = random_returns(args.seeds, args.eval_episodes)
    curve = learning_curve(run_dirs, os.path.join(args.out, "learning_curve.png"),
                           title=f"PPO shared, faulty ant 4x2 PAPER_R2, {len(args.seeds)} seeds")
    result = {
        "env_steps": args.env_steps, "seeds": args.seeds,
        "ppo_last10_mean": float(np.mean(final)), "ppo_last10_std": float(np.std(final)),
        "ppo_eval_mean": float(np.mean(evals)), "ppo_eval_std": float(np.std(evals)),
        "random_mean": float(np.mean(random)), "random_std": float(np.std(random)),
        "slot_steps_per_s": float(np.mean(rates)), "env_steps_per_s": float(np.mean(rates)) / agents,
        "curve": curve, "runs": run_dirs,
    }
    with open(os.path.join(args.out, "result.json"), "w") as f:
        json.dump(result, f, indent=2)
    print(f"PPO last-10% return {result['ppo_last10_mean']:.2f} ± {result['ppo_last10_std']:.2f}, "
          f"eval {result['ppo_eval_mean']:.2f} ± {result['ppo_eval_std']:.2f}; "
          f"random {result['random_mean']:.2f} ± {result['random_std']:.2f}; "
          f"{result['env_steps_per_s']:.0f} env steps/s ({result['slot_steps_per_s']:.0f} slot steps/s)")
    print(f"wrote {curve}")
    return result


if __name__ == "__main__":
    main()
